"""`rig calibrate ...`: calibration procedures and the records they leave.

Each procedure is a run (it writes a run file like any other) that ends in a new record
in the store it read its own records from (`--calibration-dir`, or the config's, else
`./calibration-records`, which on the simulated rig starts from the shipped records). A
new record supersedes the current one of its slot and names the records its run used
(`built_on`); nothing is overwritten.
"""

from __future__ import annotations

import json
import sys
from datetime import UTC, datetime
from pathlib import Path

from calibration.records import KINDS, CalibrationError, CalibrationRecord
from rig.calibration_check import calibration_directory, run_store
from rig.commands.sweep import _progress, add_common_run_options, run_options
from rig.config import load_config
from rig.errors import RunFailed, UsageError
from rig.parameters import QuantityParameter, add_options, parse_all
from rig.protocols import pressure_sweep
from rig.provenance import software_version

DURATION = QuantityParameter("duration", "s", "2s", "averaging time", 0.05, 600.0)
AERO_PARAMETERS = (
    *pressure_sweep.PARAMETERS[:3],
    QuantityParameter("dwell", "s", "1s", "time held and averaged after settling", 0.0, 3600.0),
)


DEFLECTION_PARAMETERS = (
    QuantityParameter(
        "indent", "um", "0.2um", "how far Z pushes the sample into the tip", 0.01, 2.0
    ),
    QuantityParameter("speed", "um/s", "2um/s", "Z speed of the force curve", 0.01, 100.0),
)
STAGE_PARAMETERS = (
    QuantityParameter("pitch", "um", "2um", "the grating's certified pitch", 0.1, 50.0),
    QuantityParameter("pitch_uncertainty", "um", "0um", "its certified uncertainty", 0.0, 1.0),
    QuantityParameter("length", "um", "20um", "line length along X", 1.0, 50.0),
    QuantityParameter("speed", "um/s", "112um/s", "scan speed", 1.0, 10_000.0),
)


def register(subparsers) -> None:
    parser = subparsers.add_parser("calibrate", help="calibration procedures and records")
    procedures = parser.add_subparsers(dest="procedure", required=True, metavar="PROCEDURE")

    zero = procedures.add_parser("pressure-zero", help="pressure sensor offset, pump off")
    add_options(zero, (DURATION,))
    add_common_run_options(zero)
    zero.add_argument("--json", action="store_true", help="print the new record as JSON")
    zero.set_defaults(func=run_pressure_zero_command)

    aero = procedures.add_parser("aero", help="air-stream map: slope and lift-off (Fig. 7)")
    add_options(aero, AERO_PARAMETERS)
    aero.add_argument(
        "--cantilever",
        choices=("stiff", "soft"),
        default="stiff",
        help="Table 1 lever, for the effective-pressure factor [stiff]",
    )
    add_common_run_options(aero)
    aero.add_argument("--json", action="store_true", help="print the new record as JSON")
    aero.set_defaults(func=run_aero_command)

    deflection = procedures.add_parser(
        "deflection", help="nm per volt from a force curve on a hard sample"
    )
    add_options(deflection, DEFLECTION_PARAMETERS)
    add_common_run_options(deflection)
    deflection.add_argument("--json", action="store_true", help="print the new record as JSON")
    deflection.set_defaults(func=run_deflection_command)

    stage = procedures.add_parser("stage", help="stage X coefficient from a grating's pitch")
    add_options(stage, STAGE_PARAMETERS)
    add_common_run_options(stage)
    stage.add_argument("--json", action="store_true", help="print the new record as JSON")
    stage.set_defaults(func=run_stage_command)

    show = procedures.add_parser("show", help="the current records, their age and origin")
    show.add_argument("--config", default=None, help="rig config TOML [shipped simulated rig]")
    show.add_argument("--calibration-dir", default=None, type=Path)
    show.add_argument("--history", action="store_true", help="every record, oldest first")
    show.add_argument("--json", action="store_true")
    show.set_defaults(func=run_show)


def _backend(args, config) -> str:
    return args.backend or config["rig"]["backend"]


def _writable_store(args, config, *, starts_from: tuple[str, ...] = ()):
    """The store the procedure will write to, checked before anything moves; on a real
    rig's empty store, nominal records of `starts_from` are written first."""
    from rig.calibrations.nominal import write_missing

    store = run_store(config, args.calibration_dir, _backend(args, config))
    if store.read_only:
        raise UsageError(f"calibration folder {store.directory} is read-only")
    try:
        write_missing(store, config, starts_from)
    except (CalibrationError, OSError) as exc:
        raise UsageError(f"calibration store {store.directory}: {exc}") from None
    return store


def _records_used(run_path: Path) -> list[str]:
    """The ids of the calibration records the procedure's run used, from its run file."""
    import h5py

    with h5py.File(run_path, "r") as f:
        embedded = json.loads(f.attrs["calibration_json"])
    return sorted(entry["record"]["id"] for entry in embedded.values())


def _store_new_record(args, config, kind, values, outcome, *, method, tables=None, sensitivity=""):
    directory = calibration_directory(config, args.calibration_dir)
    store = _writable_store(args, config)
    try:
        record = store.write(
            kind,
            values,
            rig=config["rig"]["name"],
            components=config["components"],
            method=method,
            sensitivity=sensitivity,
            built_on=_records_used(outcome.path),
            source_run=str(Path(outcome.path).resolve()),
            source_run_uid=outcome.run_uid,
            software_version=software_version(),
            tables=tables,
        )
    except (CalibrationError, OSError) as exc:
        raise RunFailed(f"the calibration ran but its record could not be stored: {exc}") from exc
    if directory is None:
        print(
            f"rig: note: no calibration folder configured; the record went to the working "
            f"store {store.directory}/, which the next run and procedure here read",
            file=sys.stderr,
        )
    return record


def _report(args, record: CalibrationRecord, outcome) -> int:
    if args.json:
        print(
            json.dumps(
                {
                    "record": record.record,
                    "values": record.values,
                    "path": record.path,
                    "run_file": str(outcome.path),
                },
                indent=2,
            )
        )
    else:
        print(record.text, end="")
        print(f"record:   {record.path}", file=sys.stderr)
    print(f"run file: {outcome.path} ({outcome.status})", file=sys.stderr)
    return 0


def _require_complete(outcome) -> None:
    if outcome.status != "complete":
        where = f"data in {outcome.path}" if outcome.path.exists() else "no run file written"
        raise RunFailed(f"{outcome.error} (status {outcome.status}; no record stored; {where})")


def run_pressure_zero_command(args) -> int:
    from rig.calibrations.pressure_zero import run_pressure_zero

    duration_s = DURATION.parse(args.duration)
    config = load_config(args.config)
    _writable_store(args, config, starts_from=("pressure-sensor",))
    outcome = run_pressure_zero(
        config,
        duration_s,
        args.out,
        **run_options(args),
    )
    _require_complete(outcome)
    previous = _current_records(args, config, ("pressure-sensor",))["pressure-sensor"].values
    values = {
        **outcome.result,
        "sensitivity_per_kpa": previous["sensitivity_per_kpa"],
        "span_uncertainty_fraction": previous.get("span_uncertainty_fraction", 0.025),
    }
    record = _store_new_record(
        args,
        config,
        "pressure-sensor",
        values,
        outcome,
        method=f"zero: pump off, line vented, Vout/Vs averaged {values['duration_s']:g} s; "
        "sensitivity carried over from the previous record",
    )
    return _report(args, record, outcome)


def _current_records(args, config, kinds: tuple[str, ...]) -> dict:
    """The records a new one builds on (their values are carried over or combined)."""
    from rig.calibration_check import select_records

    return select_records(
        config,
        kinds,
        backend=_backend(args, config),
        calibration_dir=args.calibration_dir,
        accept_calibration=True,
    ).records


def run_aero_command(args) -> int:
    from rig.calibrations.aero import aero_values, run_aero

    values = parse_all(AERO_PARAMETERS, {p.name: getattr(args, p.name) for p in AERO_PARAMETERS})
    config = load_config(args.config)
    _writable_store(args, config)
    outcome = run_aero(
        config,
        values,
        args.out,
        cantilever=args.cantilever,
        **run_options(args),
        progress=_progress,
    )
    _require_complete(outcome)
    records = _current_records(args, config, ("pressure-sensor", "deflection"))
    record_values, fit = aero_values(outcome.result, records, args.cantilever)
    steps = outcome.result
    record = _store_new_record(
        args,
        config,
        "aero",
        record_values,
        outcome,
        method=f"pressure sweep {values['start']:g}..{values['stop']:g} kPa by "
        f"{values['step']:g} kPa, dwell {values['dwell']:g} s; smooth-hinge fit of "
        "displacement vs line pressure",
        tables={
            "fit": {
                "pressure_kpa": [s["mean_pressure_kpa"] for s in steps],
                "displacement_um": [s["mean_displacement_um"] for s in steps],
                "residual_um": [float(r) for r in fit.residuals],
            }
        },
    )
    return _report(args, record, outcome)


def run_deflection_command(args) -> int:
    from rig.calibrations.deflection import run_deflection

    values = parse_all(
        DEFLECTION_PARAMETERS, {p.name: getattr(args, p.name) for p in DEFLECTION_PARAMETERS}
    )
    config = load_config(args.config)
    _writable_store(args, config, starts_from=("pressure-sensor",))
    outcome = run_deflection(
        config,
        args.out,
        indent_um=values["indent"],
        speed_um_s=values["speed"],
        **run_options(args),
    )
    _require_complete(outcome)
    record = _store_new_record(
        args,
        config,
        "deflection",
        outcome.result,
        outcome,
        method=f"force curve on a hard sample: Z pushed {values['indent']:g} µm and back at "
        f"{values['speed']:g} µm/s in contact; slope of pickup volts vs Z monitor",
        sensitivity="in-contact",
    )
    return _report(args, record, outcome)


def run_stage_command(args) -> int:
    from rig.calibrations.stage import run_stage_calibration, stage_values
    from rig.protocols import grating_scan

    values = parse_all(STAGE_PARAMETERS, {p.name: getattr(args, p.name) for p in STAGE_PARAMETERS})
    config = load_config(args.config)
    _writable_store(args, config, starts_from=("pressure-sensor", "stage"))
    scan_values = parse_all(
        grating_scan.PARAMETERS,
        {"length": f"{values['length']}um", "speed": f"{values['speed']}um/s"},
    )
    outcome = run_stage_calibration(
        config,
        scan_values,
        args.out,
        **run_options(args),
    )
    _require_complete(outcome)
    previous = _current_records(args, config, ("stage",))["stage"].values
    record_values = stage_values(outcome, values["pitch"], values["pitch_uncertainty"], previous)
    record = _store_new_record(
        args,
        config,
        "stage",
        record_values,
        outcome,
        method=f"grating line scan, {values['length']:g} µm at {values['speed']:g} µm/s, pitch "
        f"in sensor units against the certified {values['pitch']:g} µm; Y carried over",
    )
    return _report(args, record, outcome)


def run_show(args) -> int:
    config = load_config(args.config)
    store = run_store(config, args.calibration_dir, config["rig"]["backend"])
    try:
        records = store.records() if args.history else list(store.current().values())
    except CalibrationError as exc:
        raise UsageError(str(exc)) from None
    now = datetime.now(UTC)
    rows = [_row(r, config, now) for r in records]
    if args.json:
        print(json.dumps({"folder": str(store.reading_directory), "records": rows}, indent=2))
        return 0
    print(f"calibration store: {store.describe()}")
    for row in rows:
        flag = "" if row["matches_config"] else "  [made with other components than the config]"
        print(f"\n{row['slot']}: {row['id']}  ({row['age_days']:.1f} days old){flag}")
        print(f"  file:       {row['path']}")
        print(f"  made with:  {', '.join(f'{k} {v}' for k, v in row['components'].items())}")
        print(f"  method:     {row['method']}")
        if row["sensitivity"]:
            print(f"  kind:       {row['sensitivity']} sensitivity")
        if row["source_run"]:
            print(f"  from run:   {row['source_run']}")
        if row["supersedes"]:
            print(f"  supersedes: {row['supersedes']}")
        if row["built_on"]:
            print(f"  built on:   {', '.join(row['built_on'])}")
        for name, value in row["values"].items():
            print(f"  {name} = {value:g}" if isinstance(value, float) else f"  {name} = {value}")
    if args.history:
        print("\nchain of the current records (each built on the records below it):")
        by_id = {r.id: r for r in records}
        for record in store.current().values():
            for line in _chain(record, by_id):
                print(line)
    return 0


def _row(r: CalibrationRecord, config, now: datetime) -> dict:
    mismatched = {
        role: (r.components.get(role), config["components"][role])
        for role in KINDS[r.kind].components
        if r.components.get(role) != config["components"][role]
    }
    return {
        "kind": r.kind,
        "slot": r.slot,
        "sensitivity": r.record.get("sensitivity", ""),
        "id": r.id,
        "path": r.path,
        "date": r.record["date"],
        "age_days": r.age_s(now) / 86400,
        "method": r.record["method"],
        "components": r.components,
        "matches_config": not mismatched,
        "source_run": r.record.get("source_run", ""),
        "supersedes": r.record.get("supersedes", ""),
        "built_on": r.built_on,
        "values": r.values,
    }


def _chain(record: CalibrationRecord, by_id: dict, depth: int = 0, seen=None) -> list[str]:
    """The record and, indented under it, the records it was built on, recursively."""
    seen = set() if seen is None else seen
    lines = [f"{'  ' * (depth + 1)}{record.slot}: {record.id} ({record.record['date']})"]
    if record.id in seen:  # ids are unique and dated, so a loop means a hand-edited file
        return lines
    seen.add(record.id)
    for other in record.built_on:
        if other in by_id:
            lines += _chain(by_id[other], by_id, depth + 1, seen)
    return lines
