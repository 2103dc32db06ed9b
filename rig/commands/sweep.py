"""`rig sweep`: the pressure sweep of paper Fig. 7 (0 to 20 kPa in 1 kPa steps)."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from rig.config import BACKENDS, load_config
from rig.errors import RunFailed, UsageError
from rig.parameters import add_options, parse_all
from rig.protocols import pressure_sweep


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "sweep",
        help="pressure sweep: regulate each setpoint, record lever displacement",
        description=__doc__,
    )
    add_options(parser, pressure_sweep.PARAMETERS)
    add_common_run_options(parser)
    parser.add_argument("--json", action="store_true", help="print the step table as JSON")
    parser.set_defaults(func=run)


def add_common_run_options(parser) -> None:
    parser.add_argument("--out", default="runs", help="folder (timestamped name) or .h5 file")
    parser.add_argument("--config", default=None, help="rig config TOML [shipped simulated rig]")
    parser.add_argument("--seed", type=_seed, default=None, help="simulation seed [config]")
    parser.add_argument("--backend", choices=BACKENDS, default=None, help="[config's backend]")
    parser.add_argument(
        "--calibration-dir", default=None, type=Path, help="calibration records [config's]"
    )
    parser.add_argument(
        "--accept-calibration",
        action="store_true",
        help="use records made with other components (recorded in the run file)",
    )


def run_options(args) -> dict:
    """The options every run takes, from the command line, as keyword arguments."""
    return {
        "seed": args.seed,
        "backend": args.backend,
        "calibration_dir": args.calibration_dir,
        "accept_calibration": args.accept_calibration,
    }


def _seed(text: str) -> int:
    try:
        seed = int(text)
    except ValueError:
        raise UsageError(f"--seed must be a whole number, got {text!r}") from None
    if seed < 0:
        raise UsageError("--seed must be 0 or more")
    return seed


def _progress(index, count, setpoint_kpa, measured_kpa, displacement_um, time_s) -> None:
    print(
        f"step {index + 1:3d}/{count}  setpoint {setpoint_kpa:7.3f} kPa  "
        f"measured {measured_kpa:7.3f} kPa  displacement {displacement_um:7.3f} µm  "
        f"t = {time_s:7.2f} s (sample clock)",
        file=sys.stderr,
        flush=True,
    )


def format_table(steps: list[dict]) -> str:
    header = (
        f"{'step':>4} {'setpoint':>9} {'pressure':>9} {'± std':>7} {'displ.':>8} {'± std':>7} "
        f"{'rise':>7} {'overshoot':>9} {'settling':>8}\n"
        f"{'':>4} {'kPa':>9} {'kPa':>9} {'kPa':>7} {'µm':>8} {'µm':>7} "
        f"{'ms':>7} {'%':>9} {'ms':>8}"
    )
    lines = [header]
    for s in steps:

        def ms(v):
            return "—" if math.isnan(v) else f"{v * 1e3:.1f}"

        overshoot = "—" if math.isnan(s["overshoot_percent"]) else f"{s['overshoot_percent']:.2f}"
        lines.append(
            f"{s['step_index']:>4} {s['setpoint_kpa']:>9.3f} {s['mean_pressure_kpa']:>9.3f} "
            f"{s['std_pressure_kpa']:>7.3f} {s['mean_displacement_um']:>8.3f} "
            f"{s['std_displacement_um']:>7.3f} {ms(s['rise_time_s']):>7} {overshoot:>9} "
            f"{ms(s['settling_time_s']):>8}"
        )
    return "\n".join(lines)


def _json_safe(value):
    if isinstance(value, float) and math.isnan(value):
        return None
    return value


def run(args) -> int:
    from rig.plotting import free_png_path, plot_sweep, prepare
    from rig.sweep_run import run_sweep

    values = parse_all(
        pressure_sweep.PARAMETERS,
        {p.name: getattr(args, p.name) for p in pressure_sweep.PARAMETERS},
    )
    config = load_config(args.config)
    prepare()  # matplotlib loads in a helper process while the sweep runs
    outcome = run_sweep(
        config,
        values,
        args.out,
        **run_options(args),
        progress=_progress,
    )
    png = None
    if outcome.path.exists():
        png = plot_sweep(outcome.path, free_png_path(outcome.path))
    if args.json:
        doc = {
            "run_file": str(outcome.path),
            "plot": str(png) if png else None,
            "status": outcome.status,
            "error": outcome.error,
            "simulated_time_s": outcome.simulated_time_s,
            "steps": [{k: _json_safe(v) for k, v in s.items()} for s in (outcome.result or [])],
        }
        print(json.dumps(doc, indent=2))
    elif outcome.result:
        print(format_table(outcome.result))
    if outcome.path.exists():
        print(f"run file: {outcome.path} ({outcome.status})", file=sys.stderr)
    if png:
        print(f"plot:     {png}", file=sys.stderr)
    if outcome.status != "complete":
        kept = (
            f", data kept in {outcome.path}" if outcome.path.exists() else ", no run file written"
        )
        raise RunFailed(f"{outcome.error} (status {outcome.status}{kept})")
    return 0
