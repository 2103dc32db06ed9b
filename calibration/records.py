"""Calibration records: one TOML file per calibration, never overwritten.

A record has a [record] table saying what it is and where it came from (kind, id, date,
rig, the components it was made with, method, the run file it came from, the record it
supersedes, the records it was built on) and a [values] table of numbers whose names
carry their units. Extra tables (e.g. [fit] residuals) are kept as they are. A folder of
records is the calibration history of a rig: for each slot (a kind, and for deflection
records also which sensitivity: free lever or in contact), the newest record made with
the installed components is current (the newest of the slot where none is), and every
older one stays.

One store serves reading and writing (`store_for`): the next procedure and the next run
read the records the last procedure wrote. The shipped records of the simulated rig live
in calibration/sim/, are installed with the package and are never written.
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

from calibration.bands import out_of_band
from calibration.standing import (
    REJECTED,
    Standing,
    StandingError,
    StoreAction,
    read_actions,
    record_status_problem,
    standing_of,
    usable,
    write_action,
)
from calibration.text_files import FileTooLarge, NotARegularFile, read_small_text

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
    variants: tuple[str, ...] = ()
    """Allowed values of [record] sensitivity (deflection only): each is its own slot."""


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
        variants=("free-lever", "in-contact"),
    ),
    "aero": KindSpec(
        ("cantilever", "holder"),
        # no lift-off numbers required: a sweep on the soft lever's linear rise has none
        # (the record says lift_off_not_reached_below_kpa instead)
        (
            "rise_slope_um_per_kpa",
            "rise_slope_uncertainty_um_per_kpa",
            "effective_pressure_factor",
        ),
        "rig calibrate aero",
        "air-stream map: displacement per kPa of line pressure, lift-off pressure",
    ),
    "thermal": KindSpec(
        ("cantilever",),
        (
            "resonance_hz",
            "resonance_uncertainty_hz",
            "quality_factor",
            "quality_factor_uncertainty",
            "spring_constant_n_per_m",
            "spring_constant_uncertainty_n_per_m",
            "temperature_k",
            "psd_fit_residual",
        ),
        "rig calibrate thermal",
        "free lever's thermal tune: first-mode resonance, quality factor, spring constant",
    ),
    "stage": KindSpec(
        ("stage",),
        ("x_scale", "x_scale_uncertainty", "y_scale", "y_scale_uncertainty"),
        "rig calibrate stage",
        "stage linear coefficient per axis (true travel / commanded travel)",
    ),
}


FREE_LEVER = "deflection"
"""The slot of the free-lever pickup gain: what sweeps need (the lever moves freely)."""
IN_CONTACT = "deflection:in-contact"
"""The slot of the force-curve sensitivity: what scans need (heights of a surface)."""
SLOT_PROCEDURES = {
    IN_CONTACT: "run `rig calibrate deflection --reference grating` (a force curve on the "
    "sample a scan images) first",
    FREE_LEVER: "run `rig calibrate deflection` (a force curve on the hard reference sample) first",
}


def slot_name(kind: str, sensitivity: str = "") -> str:
    """'deflection' for the free-lever gain, 'deflection:in-contact', else the kind."""
    if kind == "deflection" and sensitivity == "in-contact":
        return IN_CONTACT
    return kind


def slot_kind(slot: str) -> str:
    return slot.split(":", 1)[0]


def slot_procedure(slot: str) -> str:
    """What to do when a slot has no record, as a phrase."""
    return SLOT_PROCEDURES.get(slot) or f"run `{KINDS[slot_kind(slot)].procedure}` first"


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
    def slot(self) -> str:
        return slot_name(self.kind, self.record.get("sensitivity", ""))

    @property
    def built_on(self) -> list[str]:
        return list(self.record.get("built_on", []))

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


def made_with(record: CalibrationRecord, components: dict[str, str]) -> bool:
    """Whether the record was made with these components (every role its kind names)."""
    return all(
        record.components.get(role) == components.get(role)
        for role in KINDS[record.kind].components
    )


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


MAX_RECORD_BYTES = 1_000_000
"""A record is a few kB of TOML; anything much larger is not one."""


def _read_regular_file(path: Path, where: str) -> str:
    """The record's text: a regular file of at most MAX_RECORD_BYTES (text_files.py)."""
    try:
        return read_small_text(path, MAX_RECORD_BYTES)
    except NotARegularFile:
        raise CalibrationError(f"{where}: not a regular file") from None
    except FileTooLarge as exc:
        raise CalibrationError(f"{where}: too large for a record ({exc})") from None


def read_record(path: Path, *, now: datetime | None = None) -> CalibrationRecord:
    """One record, checked: fields, kind, components, numbers in their bands, date not
    in the future (`now`, default the clock). Any problem is a CalibrationError naming
    the file and the field."""
    where = f"calibration record {path}"
    try:
        text = _read_regular_file(path, where)
        raw = tomllib.loads(text)
    except OSError as exc:
        raise CalibrationError(f"{where}: cannot read ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise CalibrationError(f"{where}: not UTF-8 text") from None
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
    if spec.variants and record.get("sensitivity") not in spec.variants:
        raise CalibrationError(
            f"{where}: [record] sensitivity must be one of {', '.join(spec.variants)}, "
            f"not {record.get('sensitivity')!r}"
        )
    built_on = record.get("built_on", [])
    if not isinstance(built_on, list) or not all(isinstance(i, str) for i in built_on):
        raise CalibrationError(f"{where}: [record] built_on must be a list of record ids")
    # a rejected record (its procedure's checks failed) is kept for the history only and
    # is never used, so a value outside its band is what it may well hold
    rejected = record.get("status", "") == REJECTED
    problem = record_status_problem(record) or (
        None if rejected else out_of_band(record["kind"], values)
    )
    if problem:
        raise CalibrationError(f"{where}: {problem}")
    date = _parse_date(record["date"], str(path))
    now = now or datetime.now(UTC)
    if date > now:
        # a record from the future would shadow every real one made until then
        raise CalibrationError(
            f"{where}: [record] date {record['date']} is in the future "
            f"(now {now.isoformat(timespec='seconds')}); fix the clock or remove the file"
        )
    tables = {k: v for k, v in raw.items() if k not in ("record", "values")}
    return CalibrationRecord(str(path), text, record, dict(values), tables)


class CalibrationStore:
    """The records in one folder: current record per slot, history, and new records.

    `seed`: a folder of records the store starts from. Until the first record is written
    the store reads the seed's records; the first write copies them in, so the history
    continues from them (the simulated rig's working store starts from the shipped
    records this way).
    """

    def __init__(
        self, directory: Path, *, read_only: bool = False, seed: Path | None = None
    ) -> None:
        self.directory = Path(directory)
        self.read_only = read_only
        self.seed = Path(seed) if seed is not None else None

    @property
    def reading_directory(self) -> Path:
        """Where records are read from now: the folder, or its seed until it exists."""
        if self.seed is not None and not self.directory.is_dir():
            return self.seed
        return self.directory

    def describe(self) -> str:
        """Which store this is, in words, for `rig calibrate show`."""
        if self.read_only:
            return f"{self.directory} (the shipped records, read-only)"
        if self.seed is not None and not self.directory.is_dir():
            return (
                f"{self.directory} (the simulated rig's store; not written yet, so it reads "
                f"the shipped records in {self.seed})"
            )
        if self.seed is not None:
            return f"{self.directory} (the simulated rig's store, started from the shipped records)"
        return str(self.directory)

    def records(
        self, kind: str | None = None, *, now: datetime | None = None
    ) -> list[CalibrationRecord]:
        """All records (of one kind), oldest first. An unreadable one is an error,
        and so is a record that supersedes or was built on an id the store does not hold."""
        folder = self.reading_directory
        if not folder.is_dir():
            raise CalibrationError(f"calibration folder {folder} does not exist")
        found = [read_record(p, now=now) for p in sorted(folder.glob("*.toml"))]
        ids: dict[str, str] = {}
        for r in found:
            if r.id in ids:
                raise CalibrationError(
                    f"calibration records {ids[r.id]} and {r.path} have the same id {r.id}"
                )
            ids[r.id] = r.path
        for r in found:
            named = [("supersedes", r.record.get("supersedes", ""))]
            named += [("built_on", i) for i in r.built_on]
            for field_name, other in named:
                if other and other not in ids:
                    raise CalibrationError(
                        f"calibration record {r.path}: [record] {field_name} names "
                        f"{other!r}, which is not a record in {folder}"
                    )
        if kind is not None:
            found = [r for r in found if r.kind == kind]
        return sorted(found, key=lambda r: (r.date, r.id))

    def current(
        self, *, now: datetime | None = None, components: dict[str, str] | None = None
    ) -> dict[str, CalibrationRecord]:
        """The newest record of each slot (see `slot_name`).

        With `components` (the installed ones, by role): per slot the newest record made
        with them (every role its kind names), and only where the slot has none, the
        newest record of the slot (the caller's staleness rules then judge the mismatch).
        """
        current: dict[str, CalibrationRecord] = {}
        matching: dict[str, CalibrationRecord] = {}
        for r in self.usable_records(now=now):
            current[r.slot] = r  # sorted oldest first: the last one wins
            if components is not None and made_with(r, components):
                matching[r.slot] = r
        return {**current, **matching}

    def current_per_components(self, *, now: datetime | None = None) -> list[CalibrationRecord]:
        """Per slot, the newest record of each set of components it was made with (the
        stiff and the soft lever's aero records side by side), in slot order."""
        newest: dict[tuple, CalibrationRecord] = {}
        for r in self.usable_records(now=now):
            roles = KINDS[r.kind].components
            newest[(r.slot, tuple(r.components.get(role, "") for role in roles))] = r
        order = {slot: i for i, slot in enumerate(dict.fromkeys(k[0] for k in newest))}
        return sorted(newest.values(), key=lambda r: order[r.slot])

    def actions(self, *, now: datetime | None = None) -> list[StoreAction]:
        """The store's reject, pin and unpin actions, oldest first (calibration/standing.py)."""
        return self._actions_on(self.records(now=now))

    def _actions_on(self, records: list[CalibrationRecord]) -> list[StoreAction]:
        try:
            return read_actions(self.reading_directory, {r.id for r in records})
        except StandingError as exc:
            raise CalibrationError(str(exc)) from None

    def standing(self, *, now: datetime | None = None) -> Standing:
        """Which records are rejected (never used) and which are pinned."""
        records = self.records(now=now)
        return standing_of(records, self._actions_on(records))

    def usable_records(self, *, now: datetime | None = None) -> list[CalibrationRecord]:
        """The records a run may use, in the order "the newest of a slot" reads them: the
        rejected left out, each pinned one after the others (calibration/standing.py)."""
        records = self.records(now=now)
        return usable(records, standing_of(records, self._actions_on(records)))

    def act(self, action: str, record_id: str, reason: str) -> StoreAction:
        """Reject, pin or unpin a record of this store: a new action file, nothing else
        changes (the simulated rig's store is started from its seed first)."""
        if self.read_only:
            raise CalibrationError(
                f"calibration folder {self.directory} is read-only (the shipped records)"
            )
        records = self.records()  # read once: the id and its standing come from it
        if record_id not in {r.id for r in records}:
            raise CalibrationError(
                f"no record {record_id!r} in {self.reading_directory} "
                "(`rig calibrate show --history` lists every id)"
            )
        standing = standing_of(records, self._actions_on(records))
        if record_id in standing.rejected:  # for good: the action would change nothing
            raise CalibrationError(
                f"{record_id} is rejected ({standing.rejected[record_id] or 'no reason given'})"
                f" and stays so: a rejected record is never used again; make a new one with "
                f"its procedure"
            )
        if action == "unpin" and record_id not in standing.pinned:
            raise CalibrationError(f"{record_id} is not pinned")
        self._start_from_seed()
        try:
            return write_action(self.directory, action, record_id, reason)
        except (StandingError, OSError) as exc:
            raise CalibrationError(f"calibration store {self.directory}: {exc}") from None

    def history(self, slot: str) -> list[CalibrationRecord]:
        """The records of one slot ('deflection' is the free-lever gain), oldest first."""
        return [r for r in self.records(slot_kind(slot)) if r.slot == slot]

    def by_id(self) -> dict[str, CalibrationRecord]:
        return {r.id: r for r in self.records()}

    def write(
        self,
        kind: str,
        values: dict[str, float],
        *,
        rig: str,
        components: dict[str, str],
        method: str,
        sensitivity: str = "",
        built_on: list[str] | tuple[str, ...] = (),
        source_run: str = "",
        source_run_uid: str = "",
        software_version: str = "",
        tables: dict[str, dict[str, Any]] | None = None,
        now: datetime | None = None,
        rejected_reason: str = "",
    ) -> CalibrationRecord:
        """A new record that supersedes the current one of its slot; never overwrites.

        `sensitivity` (deflection records): "free-lever" or "in-contact". `built_on`: the
        ids of the records the procedure's run used. With a `rejected_reason` the record
        is stored as rejected (its procedure's own checks failed): it supersedes nothing
        and is never current."""
        if self.read_only:
            raise CalibrationError(
                f"calibration folder {self.directory} is read-only (the shipped records)"
            )
        if kind not in KINDS:
            raise CalibrationError(f"unknown calibration kind {kind!r}")
        variants = KINDS[kind].variants
        if variants and sensitivity not in variants:
            raise CalibrationError(
                f"a {kind} record needs sensitivity = one of {', '.join(variants)}"
            )
        self._start_from_seed()
        self.directory.mkdir(parents=True, exist_ok=True)
        now = now or datetime.now(UTC)
        slot = slot_name(kind, sensitivity)
        # the record it supersedes: the newest of its slot made with the same components
        # (another lever's record stays current for that lever: it is superseded by nothing)
        previous = (
            self.current(now=now, components=components).get(slot)
            if any(self.directory.glob("*.toml"))
            else None
        )
        if previous is not None and not made_with(previous, components):
            previous = None
        stamp = now.strftime("%Y%m%dT%H%M%S%fZ")
        record_id = f"{kind}-{stamp}"
        record: dict[str, Any] = {
            "kind": kind,
            "id": record_id,
            "date": now.isoformat(timespec="microseconds").replace("+00:00", "Z"),
            "rig": rig,
            "method": method,
            "source_run": source_run,
            "source_run_uid": source_run_uid,
            "supersedes": previous.id if previous and not rejected_reason else "",
            "built_on": list(built_on),
            "software_version": software_version,
            "components": {role: components[role] for role in KINDS[kind].components},
        }
        if variants:
            record["sensitivity"] = sensitivity
        if rejected_reason:
            record["status"] = REJECTED
            record["rejected_reason"] = rejected_reason
        text = HEADER + tomli_w.dumps({"record": record, "values": values, **(tables or {})})
        path = self.directory / f"{record_id}.toml"
        with open(path, "x", encoding="utf-8") as f:  # "x": a record is never overwritten
            f.write(text)
        try:
            return read_record(path, now=now)  # what was written must read back as valid
        except CalibrationError:
            path.unlink()  # an implausible record must not stay to be read by the next run
            raise

    def _start_from_seed(self) -> None:
        if self.seed is None or self.directory.exists():
            return
        self.directory.mkdir(parents=True)
        for path in self.seed.glob("*.toml"):
            shutil.copy2(path, self.directory / path.name)


WORKING_STORE = Path("calibration-records")
"""Where a rig without a configured calibration folder keeps its records (per working
directory, like the runs/ folder)."""


def is_shipped(directory: Path) -> bool:
    """Whether `directory` is the installed shipped records (by resolved path)."""
    try:
        return Path(directory).resolve() == shipped_dir().resolve()
    except OSError:
        return False


def store_for(directory: Path | None, *, simulated: bool = True) -> CalibrationStore:
    """The one store a command reads from and writes to.

    With a folder (`--calibration-dir` or the config's): that folder; the installed
    shipped records are refused (they are never written, and are already the simulated
    rig's starting point). Without: `./calibration-records`. On a simulated rig it starts
    from the shipped records (read from there until the first write copies them in); on
    a real rig it starts empty, so every record it holds was made by its procedures.
    """
    if directory is not None:
        if is_shipped(directory):
            raise CalibrationError(
                f"--calibration-dir {directory} is the installed shipped records, which are "
                "never written: give another folder, or none to use ./calibration-records"
            )
        return CalibrationStore(directory)
    return CalibrationStore(WORKING_STORE, seed=shipped_dir() if simulated else None)
