"""`rig calibrate ...`: calibration procedures and the records they leave.

Each procedure is a run (it writes a run file like any other) that ends in a new record
in the store it read its own records from (`--calibration-dir`, or the config's, else
`./calibration-records`, which on the simulated rig starts from the shipped records). A
new record supersedes the current one of its slot and names the records its run used
(`built_on`); nothing is overwritten. The procedures are the registry's protocols named
`calibrate-NAME` (rig/calibrations/), so `rig calibrate NAME` takes their declared
parameters. The store commands: `rig calibrate show` shows it, `reject ID --reason TEXT`
takes a record out of use, `pin ID` keeps one current although newer ones exist, `unpin
ID` ends that; each writes an action file beside the records (calibration/standing.py),
nothing is deleted.
"""

from __future__ import annotations

import json
from datetime import UTC, datetime
from pathlib import Path

from calibration.records import KINDS, CalibrationError, CalibrationRecord, made_with
from rig.cli.options import add_common_run_options, add_options, given_values
from rig.cli.protocol_run import run_protocol
from rig.config import load_config
from rig.engine.calibration import run_store
from rig.errors import UsageError

PREFIX = "calibrate-"


def register(subparsers, argv: list[str] | None = None) -> None:
    from rig.cli import words
    from rig.protocols.registry import names, protocol

    named = [PREFIX + w for w in words(argv)[1:2]] if argv is not None else []
    everything = names()
    chosen = [n for n in named if n in everything] or [
        n for n in everything if n.startswith(PREFIX)
    ]

    parser = subparsers.add_parser("calibrate", help="calibration procedures and records")
    kinds = parser.add_subparsers(dest="procedure", required=True, metavar="PROCEDURE")
    for name in chosen:
        definition = protocol(name)
        sub = kinds.add_parser(name[len(PREFIX) :], help=definition.title.split(": ", 1)[-1])
        add_options(sub, definition.parameters)
        add_common_run_options(sub)
        sub.add_argument("--json", action="store_true", help="print the new record as JSON")
        sub.set_defaults(func=_procedure_command(definition))

    show = kinds.add_parser("show", help="the current records, their age and origin")
    show.add_argument("--config", default=None, help="rig config TOML [shipped simulated rig]")
    show.add_argument("--calibration-dir", default=None, type=Path)
    show.add_argument("--history", action="store_true", help="every record, oldest first")
    show.add_argument("--json", action="store_true")
    show.set_defaults(func=run_show)

    for action, text in (
        ("reject", "take a record out of use for good (it stays in the history)"),
        ("pin", "keep a record current for its slot although newer ones exist"),
        ("unpin", "end a pin: the newest record of the slot is current again"),
    ):
        sub = kinds.add_parser(action, help=text)
        sub.add_argument("record_id", metavar="ID", help="the record's id (`show --history`)")
        sub.add_argument(
            "--reason",
            required=action == "reject",
            default="",
            help="why (kept with the action)" + (" [required]" if action == "reject" else ""),
        )
        sub.add_argument("--config", default=None, help="rig config TOML [shipped simulated rig]")
        sub.add_argument("--calibration-dir", default=None, type=Path)
        sub.set_defaults(func=_store_action(action))


def _store_action(action: str):
    def run(args) -> int:
        config = load_config(args.config)
        store = run_store(config, args.calibration_dir, config["rig"]["backend"])
        try:
            if action == "reject" and not args.reason.strip():
                raise UsageError("--reason: say why the record is rejected")
            done = store.act(action, args.record_id, args.reason.strip())
            current = store.current(components=config["components"])
        except CalibrationError as exc:
            raise UsageError(str(exc)) from None
        what = {"reject": "rejected", "pin": "pinned", "unpin": "unpinned"}[action]
        print(f"{args.record_id} {what} ({done.path})")

        def shown(slot: str) -> str:
            record = current[slot]
            if made_with(record, config["components"]):
                return f"{slot} {record.id}"
            return f"{slot} none made with the config's components (newest: {record.id})"

        print("current now: " + ", ".join(shown(slot) for slot in sorted(current)))
        return 0

    return run


def _procedure_command(definition):
    def run(args) -> int:
        def record_path(outcome) -> dict:
            result = outcome.result or {}
            return {"record": result["record_path"]} if "record_path" in result else {}

        return run_protocol(
            args, definition, given_values(args, definition.parameters), after=record_path
        )

    return run


def run_show(args) -> int:
    config = load_config(args.config)
    store = run_store(config, args.calibration_dir, config["rig"]["backend"])
    try:
        # per slot the newest record of each lever (or other components) it was made with
        records = store.records() if args.history else store.current_per_components()
    except CalibrationError as exc:
        raise UsageError(str(exc)) from None
    now = datetime.now(UTC)
    try:
        standing = store.standing()
    except CalibrationError as exc:
        raise UsageError(str(exc)) from None
    rows = [_row(r, config, now, standing) for r in records]
    if args.json:
        print(json.dumps({"folder": str(store.reading_directory), "records": rows}, indent=2))
        return 0
    print(f"calibration store: {store.describe()}")
    for row in rows:
        flag = "" if row["matches_config"] else "  [made with other components than the config]"
        if row["standing"]:
            flag += f"  [{row['standing'].upper()}]"
        print(f"\n{row['slot']}: {row['id']}  ({row['age_days']:.1f} days old){flag}")
        if row["standing_reason"]:
            print(f"  {row['standing'] + ':':<11} {row['standing_reason']}")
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
        actions = store.actions()
        if actions:
            print("\nstore actions (the newest on a record decides):")
            for a in actions:
                reason = f": {a.reason}" if a.reason else ""
                print(f"  {a.date.isoformat(timespec='seconds')} {a.action} {a.record_id}{reason}")
        print("\nchain of the current records (each built on the records below it):")
        by_id = {r.id: r for r in records}
        for record in store.current(components=config["components"]).values():
            for line in _chain(record, by_id):
                print(line)
    return 0


def _row(r: CalibrationRecord, config, now: datetime, standing) -> dict:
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
        "standing": standing.of(r.id),
        "standing_reason": standing.rejected.get(r.id)
        or (standing.pinned[r.id][1] if r.id in standing.pinned else ""),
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
