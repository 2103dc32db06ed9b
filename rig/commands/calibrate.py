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
from rig.calibration_check import run_store
from rig.calibrations import procedures
from rig.calibrations.procedures import (  # the declarations live with the procedures
    AERO_PARAMETERS,
    DEFLECTION_PARAMETERS,
    DURATION,
    STAGE_PARAMETERS,
)
from rig.commands.sweep import _progress, add_common_run_options
from rig.config import load_config
from rig.errors import RunFailed, UsageError
from rig.parameters import add_options, parse_all


def register(subparsers) -> None:
    parser = subparsers.add_parser("calibrate", help="calibration procedures and records")
    kinds = parser.add_subparsers(dest="procedure", required=True, metavar="PROCEDURE")

    zero = kinds.add_parser("pressure-zero", help="pressure sensor offset, pump off")
    add_options(zero, (DURATION,))
    add_common_run_options(zero)
    zero.add_argument("--json", action="store_true", help="print the new record as JSON")
    zero.set_defaults(func=run_pressure_zero_command)

    aero = kinds.add_parser("aero", help="air-stream map: slope and lift-off (Fig. 7)")
    add_options(aero, AERO_PARAMETERS)
    aero.add_argument(
        "--cantilever",
        choices=("stiff", "soft"),
        default="stiff",
        help="Table 1 lever: its spring constant and plan area give the effective-pressure "
        "factor; on the simulated rig the world holds it and the record is labelled with it "
        "(the soft lever needs a low range: --stop 0.08kPa --step 0.005kPa) [stiff]",
    )
    add_common_run_options(aero)
    aero.add_argument("--json", action="store_true", help="print the new record as JSON")
    aero.set_defaults(func=run_aero_command)

    deflection = kinds.add_parser(
        "deflection", help="nm per volt from a force curve on a hard sample"
    )
    add_options(deflection, DEFLECTION_PARAMETERS)
    add_common_run_options(deflection)
    deflection.add_argument("--json", action="store_true", help="print the new record as JSON")
    deflection.set_defaults(func=run_deflection_command)

    stage = kinds.add_parser("stage", help="stage X coefficient from a grating's pitch")
    add_options(stage, STAGE_PARAMETERS)
    add_common_run_options(stage)
    stage.add_argument("--json", action="store_true", help="print the new record as JSON")
    stage.set_defaults(func=run_stage_command)

    show = kinds.add_parser("show", help="the current records, their age and origin")
    show.add_argument("--config", default=None, help="rig config TOML [shipped simulated rig]")
    show.add_argument("--calibration-dir", default=None, type=Path)
    show.add_argument("--history", action="store_true", help="every record, oldest first")
    show.add_argument("--json", action="store_true")
    show.set_defaults(func=run_show)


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


def _finish(args, result) -> int:
    outcome, record = result
    _require_complete(outcome)
    return _report(args, record, outcome)


def run_pressure_zero_command(args) -> int:
    values = {"duration": DURATION.parse(args.duration)}
    return _finish(args, procedures.pressure_zero(args, load_config(args.config), values))


def run_aero_command(args) -> int:
    values = parse_all(AERO_PARAMETERS, {p.name: getattr(args, p.name) for p in AERO_PARAMETERS})
    values["cantilever"] = args.cantilever
    config = load_config(args.config)
    return _finish(args, procedures.aero(args, config, values, progress=_progress))


def run_deflection_command(args) -> int:
    values = parse_all(
        DEFLECTION_PARAMETERS, {p.name: getattr(args, p.name) for p in DEFLECTION_PARAMETERS}
    )
    return _finish(args, procedures.deflection(args, load_config(args.config), values))


def run_stage_command(args) -> int:
    values = parse_all(STAGE_PARAMETERS, {p.name: getattr(args, p.name) for p in STAGE_PARAMETERS})
    return _finish(args, procedures.stage(args, load_config(args.config), values))


def run_show(args) -> int:
    config = load_config(args.config)
    store = run_store(config, args.calibration_dir, config["rig"]["backend"])
    try:
        # per slot the newest record of each lever (or other components) it was made with
        records = store.records() if args.history else store.current_per_components()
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
        for record in store.current(components=config["components"]).values():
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
