"""Calibration records: one TOML file per calibrated item, read by the rig at run time.

A record has a [record] table saying what it is (kind, id, date, rig, component, method,
source run) and a [values] table of numbers whose names carry their units. The shipped
records of the simulated rig live in calibration/sim/ and are installed with the package.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

RECORD_FIELDS = ("kind", "id", "date", "rig", "component", "method")
REQUIRED_VALUES = {
    "pressure-sensor": ("offset_fraction", "sensitivity_per_kpa"),
    "deflection": ("sensitivity_nm_per_v",),
}


class CalibrationError(Exception):
    """A record is missing, unreadable or incomplete; the message names the file and field."""


@dataclass(frozen=True)
class CalibrationRecord:
    path: str
    text: str
    record: dict[str, Any]
    values: dict[str, float]

    @property
    def kind(self) -> str:
        return self.record["kind"]


def shipped_dir() -> Path:
    return Path(str(resources.files("calibration").joinpath("sim")))


def read_record(path: Path) -> CalibrationRecord:
    try:
        text = path.read_text(encoding="utf-8")
        raw = tomllib.loads(text)
    except OSError as exc:
        raise CalibrationError(f"calibration record {path}: cannot read ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise CalibrationError(f"calibration record {path}: not valid TOML ({exc})") from None
    record, values = raw.get("record"), raw.get("values")
    if not isinstance(record, dict):
        raise CalibrationError(f"calibration record {path}: missing [record] table")
    if not isinstance(values, dict):
        raise CalibrationError(f"calibration record {path}: missing [values] table")
    for name in RECORD_FIELDS:
        if not isinstance(record.get(name), str) or not record[name]:
            raise CalibrationError(f"calibration record {path}: missing field [record] {name}")
    for name in REQUIRED_VALUES.get(record["kind"], ()):
        value = values.get(name)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise CalibrationError(f"calibration record {path}: missing number [values] {name}")
    return CalibrationRecord(str(path), text, record, {k: v for k, v in values.items()})


def load_current(directory: Path | None = None) -> dict[str, CalibrationRecord]:
    """The record of each kind in `directory` (default: the shipped simulated-rig records).

    Where several records of one kind exist, the newest by date is current.
    """
    directory = directory or shipped_dir()
    if not directory.is_dir():
        raise CalibrationError(f"calibration folder {directory} does not exist")
    current: dict[str, CalibrationRecord] = {}
    for path in sorted(directory.glob("*.toml")):
        record = read_record(path)
        held = current.get(record.kind)
        if held is None or record.record["date"] > held.record["date"]:
            current[record.kind] = record
    return current


def require(records: dict[str, CalibrationRecord], kind: str) -> CalibrationRecord:
    try:
        return records[kind]
    except KeyError:
        raise CalibrationError(f"no {kind} calibration record found") from None
