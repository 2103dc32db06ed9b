"""Calibration records: one TOML file per calibration, never overwritten.

A record has a [record] table saying what it is and where it came from (kind, id, date,
rig, the components it was made with, method, the run file it came from, the record it
supersedes) and a [values] table of numbers whose names carry their units. Extra tables
(e.g. [fit] residuals) are kept as they are. A folder of records is the calibration
history of a rig: for each kind, the newest record is current and every older one stays.

The shipped records of the simulated rig live in calibration/sim/ and are installed with
the package; they are read-only (writes go to a folder of the user's, see `store_for`).
"""

from __future__ import annotations

import math
import shutil
import tomllib
from dataclasses import dataclass, field
from datetime import UTC, datetime
from importlib import resources
from pathlib import Path
from typing import Any

import tomli_w

RECORD_FIELDS = ("kind", "id", "date", "rig", "method")
HEADER = "# written by a rig calibration procedure; do not edit: a new record supersedes it\n"


@dataclass(frozen=True)
class KindSpec:
    """What a record of one kind must hold."""

    components: tuple[str, ...]
    """The [components] of the rig config the record is only valid for."""
    values: tuple[str, ...]
    """Required numbers in [values]; names carry units."""
    procedure: str
    description: str


KINDS: dict[str, KindSpec] = {
    "pressure-sensor": KindSpec(
        ("pressure_sensor",),
        ("offset_fraction", "sensitivity_per_kpa", "offset_uncertainty_fraction"),
        "rig calibrate pressure-zero",
        "MPXV5050GP offset (Vout/Vs at 0 kPa) and sensitivity (Vout/Vs per kPa)",
    ),
    "deflection": KindSpec(
        ("cantilever",),
        ("sensitivity_nm_per_v", "uncertainty_nm_per_v"),
        "rig calibrate deflection",
        "optical-pickup deflection sensitivity (nm of tip travel per volt)",
    ),
    "aero": KindSpec(
        ("cantilever", "holder"),
        (
            "rise_slope_um_per_kpa",
            "rise_slope_uncertainty_um_per_kpa",
            "lift_off_pressure_kpa",
            "lift_off_uncertainty_kpa",
            "effective_pressure_factor",
        ),
        "rig calibrate aero",
        "air-stream map: displacement per kPa of line pressure, lift-off pressure",
    ),
    "stage": KindSpec(
        ("stage",),
        ("x_scale", "x_scale_uncertainty", "y_scale", "y_scale_uncertainty"),
        "rig calibrate stage",
        "stage linear coefficient per axis (true travel / commanded travel)",
    ),
}


class CalibrationError(Exception):
    """A record is missing, unreadable or incomplete; the message names the file and field."""


@dataclass(frozen=True)
class CalibrationRecord:
    path: str
    text: str
    record: dict[str, Any]
    values: dict[str, float]
    tables: dict[str, Any] = field(default_factory=dict)

    @property
    def kind(self) -> str:
        return self.record["kind"]

    @property
    def id(self) -> str:
        return self.record["id"]

    @property
    def date(self) -> datetime:
        return _parse_date(self.record["date"], self.path)

    @property
    def components(self) -> dict[str, str]:
        return dict(self.record.get("components", {}))

    def age_s(self, now: datetime | None = None) -> float:
        return ((now or datetime.now(UTC)) - self.date).total_seconds()

    def embedded(self) -> dict[str, Any]:
        """What a run file stores of the record: all of it, and the text as written."""
        return {"path": self.path, "record": self.record, "values": self.values, "toml": self.text}


def _parse_date(text: str, path: str) -> datetime:
    try:
        date = datetime.fromisoformat(text.replace("Z", "+00:00"))
    except (TypeError, ValueError):
        raise CalibrationError(
            f"calibration record {path}: [record] date {text!r} is not an ISO 8601 time"
        ) from None
    if date.tzinfo is None:
        raise CalibrationError(
            f"calibration record {path}: [record] date {text!r} has no time zone (use Z)"
        )
    return date


def shipped_dir() -> Path:
    return Path(str(resources.files("calibration").joinpath("sim")))


def read_record(path: Path) -> CalibrationRecord:
    where = f"calibration record {path}"
    try:
        text = path.read_text(encoding="utf-8")
        raw = tomllib.loads(text)
    except OSError as exc:
        raise CalibrationError(f"{where}: cannot read ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise CalibrationError(f"{where}: not valid TOML ({exc})") from None
    record, values = raw.get("record"), raw.get("values")
    if not isinstance(record, dict):
        raise CalibrationError(f"{where}: missing [record] table")
    if not isinstance(values, dict):
        raise CalibrationError(f"{where}: missing [values] table")
    for name in RECORD_FIELDS:
        if not isinstance(record.get(name), str) or not record[name]:
            raise CalibrationError(f"{where}: missing field [record] {name}")
    spec = KINDS.get(record["kind"])
    if spec is None:
        raise CalibrationError(
            f"{where}: [record] kind {record['kind']!r} is not one of {', '.join(KINDS)}"
        )
    components = record.get("components")
    if not isinstance(components, dict):
        raise CalibrationError(f"{where}: missing table [record.components]")
    for role in spec.components:
        if not isinstance(components.get(role), str) or not components[role]:
            raise CalibrationError(f"{where}: missing field [record.components] {role}")
    for name in spec.values:
        value = values.get(name)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise CalibrationError(f"{where}: missing number [values] {name}")
        if not math.isfinite(value):
            raise CalibrationError(f"{where}: [values] {name} is not finite")
    _parse_date(record["date"], str(path))
    tables = {k: v for k, v in raw.items() if k not in ("record", "values")}
    return CalibrationRecord(str(path), text, record, dict(values), tables)


class CalibrationStore:
    """The records in one folder: current record per kind, history, and new records."""

    def __init__(self, directory: Path, *, read_only: bool = False) -> None:
        self.directory = Path(directory)
        self.read_only = read_only

    def records(self, kind: str | None = None) -> list[CalibrationRecord]:
        """All records (of one kind), oldest first. An unreadable one is an error."""
        if not self.directory.is_dir():
            raise CalibrationError(f"calibration folder {self.directory} does not exist")
        found = [read_record(p) for p in sorted(self.directory.glob("*.toml"))]
        if kind is not None:
            found = [r for r in found if r.kind == kind]
        ids: dict[str, str] = {}
        for r in found:
            if r.id in ids:
                raise CalibrationError(
                    f"calibration records {ids[r.id]} and {r.path} have the same id {r.id}"
                )
            ids[r.id] = r.path
        return sorted(found, key=lambda r: (r.date, r.id))

    def current(self) -> dict[str, CalibrationRecord]:
        """The newest record of each kind."""
        current: dict[str, CalibrationRecord] = {}
        for r in self.records():
            current[r.kind] = r  # sorted oldest first: the last one wins
        return current

    def history(self, kind: str) -> list[CalibrationRecord]:
        return self.records(kind)

    def write(
        self,
        kind: str,
        values: dict[str, float],
        *,
        rig: str,
        components: dict[str, str],
        method: str,
        source_run: str = "",
        source_run_uid: str = "",
        software_version: str = "",
        tables: dict[str, dict[str, Any]] | None = None,
        now: datetime | None = None,
    ) -> CalibrationRecord:
        """A new record that supersedes the current one of its kind; never overwrites."""
        if self.read_only:
            raise CalibrationError(
                f"calibration folder {self.directory} is read-only (the shipped records)"
            )
        if kind not in KINDS:
            raise CalibrationError(f"unknown calibration kind {kind!r}")
        self.directory.mkdir(parents=True, exist_ok=True)
        previous = self.current().get(kind) if any(self.directory.glob("*.toml")) else None
        now = now or datetime.now(UTC)
        stamp = now.strftime("%Y%m%dT%H%M%S%fZ")
        record_id = f"{kind}-{stamp}"
        record = {
            "kind": kind,
            "id": record_id,
            "date": now.isoformat(timespec="microseconds").replace("+00:00", "Z"),
            "rig": rig,
            "method": method,
            "source_run": source_run,
            "source_run_uid": source_run_uid,
            "supersedes": previous.id if previous else "",
            "software_version": software_version,
            "components": {role: components[role] for role in KINDS[kind].components},
        }
        text = HEADER + tomli_w.dumps({"record": record, "values": values, **(tables or {})})
        path = self.directory / f"{record_id}.toml"
        with open(path, "x", encoding="utf-8") as f:  # "x": a record is never overwritten
            f.write(text)
        written = read_record(path)  # what was written must read back as a valid record
        return written


def store_for(directory: Path | None, *, for_writing: bool = False) -> CalibrationStore:
    """The store a command uses.

    With a folder: that folder. Without: the shipped simulated-rig records, read-only.
    A procedure that must write without a folder gets `./calibration-records`, started
    as a copy of the shipped records so the history continues from them.
    """
    if directory is not None:
        return CalibrationStore(directory)
    if not for_writing:
        return CalibrationStore(shipped_dir(), read_only=True)
    working = Path("calibration-records")
    if not working.exists():
        working.mkdir(parents=True)
        for path in shipped_dir().glob("*.toml"):
            shutil.copy2(path, working / path.name)
    return CalibrationStore(working)
