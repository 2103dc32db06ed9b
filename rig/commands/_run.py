"""What every run command does around the engine: options, progress, plot, report, exit.

A command names its protocol and the parameter values it read; this module checks them
with the protocol's declarations, runs the protocol with console progress, writes the
plot, prints the protocol's summary (or JSON) and turns a run that did not complete
into `RunFailed` (exit 1) with the reason and where the data is.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rig.errors import RunFailed, UsageError

PACE_CHOICES = ("realtime", "fast")


def add_metadata_options(parser) -> None:
    parser.add_argument("--sample-name", default="", help="what is under the tip (in the file)")
    parser.add_argument("--operator", default="", help="who runs it (in the file)")
    parser.add_argument("--note", default="", help="a note kept with the run")
    parser.add_argument(
        "--pace",
        choices=PACE_CHOICES,
        default=None,
        help="simulated rig: realtime paces the world to the wall clock, fast runs it as fast "
        "as it goes [config's]",
    )


def options_from(args) -> Any:
    from rig.engine.protocol import RunOptions

    return RunOptions(
        out=args.out,
        backend=args.backend,
        seed=args.seed,
        calibration_dir=args.calibration_dir,
        accept_calibration=args.accept_calibration,
        pace=getattr(args, "pace", None),
        sample_name=getattr(args, "sample_name", ""),
        operator=getattr(args, "operator", ""),
        note=getattr(args, "note", ""),
    )


def given_values(args, parameters) -> dict[str, Any]:
    """The declared parameters the command line set (None: left at the default)."""
    return {p.name: getattr(args, p.name) for p in parameters if getattr(args, p.name) is not None}


def run_protocol(
    args,
    protocol_name: str,
    given: dict[str, Any],
    *,
    plot: Callable[[Path, Path], Path] | None,
    json_result: Callable[[Any], dict[str, Any]],
) -> int:
    from rig.engine.console import ConsoleProgress
    from rig.engine.runner import execute, prepare
    from rig.engine.signals import process_control
    from rig.protocols.registry import protocol

    definition = protocol(protocol_name)
    prepared = prepare(definition, given, options_from(args), args.config)
    control = process_control()
    if plot is not None:
        from rig.plotting import prepare as prepare_plotting

        prepare_plotting()  # matplotlib loads in a helper process while the run goes on
    outcome = execute(prepared, control=control, subscribers=[ConsoleProgress()])
    exists = outcome.path.exists()
    png = None
    if exists and plot is not None:
        from rig.plotting import free_png_path

        try:
            png = plot(outcome.path, free_png_path(outcome.path))
        except OSError as exc:  # the data is safe in the file; only the picture is missing
            print(f"rig: warning: the plot could not be written: {exc}", file=sys.stderr)
    if args.json:
        doc = {
            "run_file": str(outcome.path),
            "plot": str(png) if png else None,
            "status": outcome.status,
            "error": outcome.error,
            "simulated_time_s": outcome.simulated_time_s,
            **json_result(outcome.result),
        }
        print(json.dumps(json_safe(doc), indent=2))
    elif outcome.result:
        print(definition.summary(outcome.result))
    if exists:
        print(f"run file: {outcome.path} ({outcome.status})", file=sys.stderr)
    if png:
        print(f"plot:     {png}", file=sys.stderr)
    if outcome.status != "complete":
        kept = f", data kept in {outcome.path}" if exists else ", no run file written"
        raise RunFailed(f"{outcome.error} (status {outcome.status}{kept})")
    if control is not None and control.stop_reason is not None:
        raise RunFailed(
            f"{control.stop_reason} after the run had completed (status complete, {outcome.path})"
        )
    return 0


def json_safe(value):
    if isinstance(value, float) and math.isnan(value):
        return None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    return value


def refuse_mixed(args, option: str, others: list[str]) -> None:
    given = [o for o in others if getattr(args, o.lstrip("-").replace("-", "_")) is not None]
    if given:
        raise UsageError(f"{option} replaces {', '.join(given)}; give one or the other")
