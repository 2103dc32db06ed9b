"""The study file (HDF5/NeXus): model runs kept as they arrive, the results at the end.

While the study runs, every finished model run is appended as one row of the columns in
`/entry/model_runs` and the row count (`@rows`) is written after the row, then the file is
closed again: a study killed at any moment leaves a file whose first `@rows` rows are whole,
and `--resume` continues from them. When the study completes, the rows are put in a fixed
order (lever, preset, pressure, speed) and the maps and curves are written, so a resumed
study ends with the same content as an uninterrupted one (timestamps aside).

Layout (docs/envelope.md):

    /                         NXroot; format, format_version, run_uid, status, started_at,
                              finished_at, software_version, git_commit, study_json
    /entry                    NXentry; @default -> the first lever's v_c(P) curve
    /entry/study              NXparameters: the study's parameters, one attribute each
    /entry/model_runs         NXcollection: one row per model run (columns below)
    /entry/sensitivity_samples  NXcollection: one row per sensitivity sample (with --sensitivity)
    /entry/map_<lever>        NXdata: rms height error, bounce, time out of contact and the
                              verdict over pressure x speed
    /entry/critical_speed_<lever>  NXdata: v_c(P) and the speed-up v_c(P)/v_c(0)
    /entry/comparison         NXcollection: the table against the paper's claims (JSON, text)
"""

from __future__ import annotations

import contextlib
import json
import uuid
from pathlib import Path

import h5py
import numpy as np

from rig.envelope.model_run import RunFigures
from rig.envelope.sensitivity import SensitivityResult
from rig.envelope.spec import StudySpec
from rig.errors import RunFailed, UsageError
from rig.runfile import utc_now_iso
from rig.runfile.provenance import git_commit, software_version
from rig.runfile.reserve import free_bytes

FORMAT = "afm-rig-envelope"
FORMAT_VERSION = "2.0"

# column name, dtype, unit (of RunFigures fields, plus the run's role in the study)
COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("key", "str", ""),
    ("role", "str", ""),
    ("cantilever", "str", ""),
    ("preset", "str", ""),
    ("pressure_pa", "f8", "Pa"),
    ("speed_m_per_s", "f8", "m/s"),
    ("bounce_m", "f8", "m"),
    ("rms_height_error_m", "f8", "m"),
    ("flights", "i4", ""),
    ("longest_flight_s", "f8", "s"),
    ("time_out_of_contact_fraction", "f8", ""),
    ("allowed", "i1", ""),
    ("samples", "i8", ""),
    ("setpoint", "str", ""),
    ("clamping_force_n", "f8", "N"),
    ("rise_above_no_air_m", "f8", "m"),
    ("rms_against_no_air_m", "f8", "m"),
    ("deviation_m", "f8", "m"),
    ("allowed_offset_aware", "i1", ""),
    ("allowed_contact_time", "i1", ""),
)
_RUNS = "entry/model_runs"
SAMPLE_COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("key", "str", ""),
    ("cantilever", "str", ""),
    ("sample", "i4", ""),
    ("model_runs", "i8", ""),
    ("result_json", "str", ""),
)
_SAMPLES = "entry/sensitivity_samples"
_BOOLEAN = {"allowed", "allowed_offset_aware", "allowed_contact_time"}


ROOM_BYTES = 16_000_000
"""Free space a write to the study file needs before it is tried: HDF5 that runs out of
room half-way through a write can leave the file's metadata unwritten and the file
unreadable, so a study stops while its file can still be written whole."""


class StudyFileError(RunFailed):
    """The study file cannot be written (a full disk): the study ends, what it stored is kept."""


@contextlib.contextmanager
def writing(path: Path):
    """Every write to the study file: tried only with ROOM_BYTES free; an HDF5 or OS error
    while writing is one line that says what is kept (h5py reports a write that fails at
    its close as OSError or RuntimeError, e.g. "Can't destroy cache")."""
    folder = path.parent if path.parent.is_dir() else Path(".")
    free = free_bytes(folder)
    if free is not None and free < ROOM_BYTES:
        raise StudyFileError(
            f"the disk holding {path} has only {free / 1e6:.1f} MB free (a study file needs "
            f"{ROOM_BYTES / 1e6:.0f} MB to write safely): the study stopped, the runs it "
            "stored are kept; `--resume` continues it once there is room"
        )
    try:
        yield
    except (OSError, RuntimeError) as exc:
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise StudyFileError(
            f"the study file {path} could not be written ({first}): the runs stored before "
            "are kept; `--resume` continues it once the cause is gone"
        ) from None


def _dtype(kind: str):
    return h5py.string_dtype() if kind == "str" else kind


def create_study_file(path: Path, spec: StudySpec) -> str:
    """A new, empty study file; returns its run id. Never overwrites."""
    if path.exists() and path.stat().st_size > 0:
        raise UsageError(f"{path} already exists; files are never overwritten (--resume?)")
    path.parent.mkdir(parents=True, exist_ok=True)
    run_uid = uuid.uuid4().hex
    if path.exists():  # the empty claim output_path made on the name: ours to replace
        path.unlink()
    with writing(path), h5py.File(path, "x") as f:
        f.attrs.update(
            {
                "NX_class": "NXroot",
                "default": "entry",
                "format": FORMAT,
                "format_version": FORMAT_VERSION,
                "run_uid": run_uid,
                "protocol": "envelope",
                "status": "running",
                "started_at": utc_now_iso(),
                "software_version": software_version(),
                "git_commit": git_commit(),
                "study_json": spec.as_json(),
            }
        )
        entry = f.create_group("entry")
        entry.attrs["NX_class"] = "NXentry"
        entry.create_dataset("title", data="operating envelope: critical scan speed vs pressure")
        program = entry.create_dataset("program_name", data="rig envelope")
        program.attrs["version"] = software_version()
        study = entry.create_group("study")
        study.attrs["NX_class"] = "NXparameters"
        _write_study_parameters(study, spec)
        _create_table(entry.create_group("model_runs"), COLUMNS)
        if spec.sensitivity is not None:
            _create_table(entry.create_group("sensitivity_samples"), SAMPLE_COLUMNS)
    return run_uid


def _create_table(group: h5py.Group, columns) -> None:
    group.attrs["NX_class"] = "NXcollection"
    group.attrs["rows"] = 0
    for name, kind, unit in columns:
        d = group.create_dataset(name, shape=(0,), maxshape=(None,), dtype=_dtype(kind))
        if unit:
            d.attrs["units"] = unit


def _write_study_parameters(group: h5py.Group, spec: StudySpec) -> None:
    data = spec.as_dict()
    settings = data.pop("settings")
    for nested in ("rig_levers", "sensitivity"):  # whole in study_json; here as text
        value = data.pop(nested)
        group.attrs[f"{nested}_json"] = json.dumps(value, sort_keys=True)
    for key, value in {**data, **settings}.items():
        if isinstance(value, list) and value and isinstance(value[0], str):
            group.attrs[key] = ", ".join(value)
        else:
            group.attrs[key] = np.array(value) if isinstance(value, list) else value
    group.attrs["speed_ladder_m_per_s"] = spec.ladder_m_per_s()
    # the calibration records the rig preset was built from, by id
    group.attrs["calibration_records"] = ", ".join(
        record for lever in spec.rig_levers for record in lever.records
    )


def open_for_resume(path: Path, spec: StudySpec | None) -> tuple[StudySpec, str, str]:
    """The stored study (checked against `spec` if given), its run id and status."""
    if not path.exists():
        raise UsageError(f"--resume: {path} does not exist")
    try:
        with h5py.File(path, "r") as f:
            if f.attrs.get("format") != FORMAT:
                raise UsageError(f"--resume: {path} is not an envelope study file")
            version = str(f.attrs.get("format_version", ""))
            if version.split(".")[0] != FORMAT_VERSION.split(".")[0]:
                raise UsageError(
                    f"--resume: {path} is a study of format {version}; this version writes "
                    f"{FORMAT_VERSION} (more figures per run): start the study afresh"
                )
            try:
                stored = StudySpec.from_json(f.attrs["study_json"])
            except (ValueError, KeyError) as exc:
                raise UsageError(
                    f"--resume: {path} cannot be continued by this version ({exc})"
                ) from None
            run_uid = str(f.attrs["run_uid"])
            status = str(f.attrs["status"])
    except OSError as exc:
        raise UsageError(f"--resume: cannot read {path} ({exc})") from None
    if spec is not None and spec.as_json() != stored.as_json():
        raise UsageError(
            f"--resume: {path} holds a different study; resume it with the same options "
            f"({_differences(stored, spec)})"
        )
    return stored, run_uid, status


def _differences(stored: StudySpec, asked: StudySpec) -> str:
    """What differs, by name: the file's value against the one asked (a whole study's
    JSON is a screenful, and the one option that differs is what the user needs)."""
    return "; ".join(
        f"{name}: the file has {_short(was)}, asked {_short(now)}"
        for name, was, now in _differing(json.loads(stored.as_json()), json.loads(asked.as_json()))
    )


def _differing(old: dict, new: dict, prefix: str = ""):
    """(dotted name, old, new) of every leaf that differs; a table present on one side
    only is named whole (a study with a sensitivity part against one without)."""
    for name in sorted(old.keys() | new.keys()):
        was, now = old.get(name), new.get(name)
        if was == now:
            continue
        if isinstance(was, dict) and isinstance(now, dict):
            yield from _differing(was, now, f"{prefix}{name}.")
        else:
            yield f"{prefix}{name}", was, now


def _short(value) -> str:
    if value is None:
        return "none"
    if isinstance(value, dict) and "samples" in value:  # the sensitivity part
        return f"one of {value['samples']} samples"
    text = json.dumps(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _read_table(path: Path, name: str, columns) -> list[dict]:
    with h5py.File(path, "r") as f:
        if name not in f:
            return []
        group = f[name]
        n = int(group.attrs["rows"])
        data = {column: group[column][:n] for column, _, _ in columns}
    rows = []
    for i in range(n):
        row = {column: data[column][i] for column, _, _ in columns}
        for column, kind, _ in columns:
            if kind == "str":
                value = row[column]
                row[column] = value.decode() if isinstance(value, bytes) else str(value)
            elif column in _BOOLEAN:
                row[column] = bool(row[column])
            elif kind.startswith("i"):
                row[column] = int(row[column])
            else:
                row[column] = float(row[column])
        rows.append(row)
    return rows


def _write_rows(group: h5py.Group, columns, values: list[dict], start: int) -> None:
    for column, _, _ in columns:
        d = group[column]
        d.resize((start + len(values),))
        d[start:] = [v[column] for v in values]


def read_runs(path: Path) -> list[tuple[str, RunFigures]]:
    """(role, figures) of every whole row in the file."""
    out = []
    for row in _read_table(path, _RUNS, COLUMNS):
        role = row.pop("role")
        out.append((role, RunFigures(**row)))
    return out


def append_runs(path: Path, rows: list[tuple[str, RunFigures]]) -> None:
    """Append finished runs; the row count is written last, then the file is closed."""
    if not rows:
        return
    with writing(path), h5py.File(path, "r+") as f:
        group = f[_RUNS]
        n = int(group.attrs["rows"])
        _write_rows(group, COLUMNS, [{**fig.as_dict(), "role": role} for role, fig in rows], n)
        f.flush()
        group.attrs["rows"] = n + len(rows)


def sort_runs(path: Path) -> None:
    """Rows in the fixed order of the study (lever, preset, pressure, set point, speed)."""
    rows = read_runs(path)
    rows.sort(
        key=lambda r: (
            r[1].cantilever, r[1].preset, r[1].pressure_pa, r[1].setpoint, r[1].speed_m_per_s,
            r[1].key,
        )
    )  # fmt: skip
    with writing(path), h5py.File(path, "r+") as f:
        group = f[_RUNS]
        _write_rows(group, COLUMNS, [{**fig.as_dict(), "role": role} for role, fig in rows], 0)
        group.attrs["rows"] = len(rows)
    samples = read_samples(path)
    if samples:
        samples.sort(key=lambda r: (r.cantilever, r.index))
        with writing(path), h5py.File(path, "r+") as f:
            _write_rows(f[_SAMPLES], SAMPLE_COLUMNS, [_sample_row(r) for r in samples], 0)


def _sample_row(result: SensitivityResult) -> dict:
    return {
        "key": result.key,
        "cantilever": result.cantilever,
        "sample": result.index,
        "model_runs": result.model_runs,
        "result_json": json.dumps(result.as_dict(), sort_keys=True),
    }


def read_samples(path: Path) -> list[SensitivityResult]:
    """The sensitivity samples stored so far (none in a study without --sensitivity)."""
    rows = _read_table(path, _SAMPLES, SAMPLE_COLUMNS)
    return [SensitivityResult.from_dict(json.loads(r["result_json"])) for r in rows]


def append_samples(path: Path, results: list[SensitivityResult]) -> None:
    """Append finished sensitivity samples; the row count last, as for the runs."""
    if not results:
        return
    with writing(path), h5py.File(path, "r+") as f:
        group = f[_SAMPLES]
        n = int(group.attrs["rows"])
        _write_rows(group, SAMPLE_COLUMNS, [_sample_row(r) for r in results], n)
        f.flush()
        group.attrs["rows"] = n + len(results)


def write_json_attr(group: h5py.Group, name: str, value) -> None:
    group.attrs[name] = json.dumps(value, sort_keys=True)
