"""`rig show FILE`: a run file's summary, and its plot written next to it."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from rig.errors import UsageError

SUMMARY_ATTRS = (
    "format",
    "format_version",
    "protocol",
    "status",
    "error",
    "backend",
    "run_uid",
    "started_at",
    "finished_at",
    "simulated_time_s",
    "software_version",
    "git_commit",
    "seed",
    "config_source",
)


def register(subparsers) -> None:
    parser = subparsers.add_parser("show", help="summarise a run file and write its plot")
    parser.add_argument("file", type=Path, help="an .h5 run file")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.add_argument("--no-plot", action="store_true", help="do not write the PNG")
    parser.set_defaults(func=run)


def read_summary(path: Path) -> dict:
    import h5py

    if not path.is_file():
        raise UsageError(f"{path} is not a file")
    try:
        # SWMR read: works while a sweep is still writing, and on a file whose writer died
        f = h5py.File(path, "r", libver="latest", swmr=True)
    except OSError as exc:
        raise UsageError(f"{path} is not a readable HDF5 file ({exc})") from None
    with f:
        if f.attrs.get("format") != "afm-rig-run":
            raise UsageError(f"{path} is not an afm-rig run file (no format = afm-rig-run)")
        summary = {k: _plain(f.attrs[k]) for k in SUMMARY_ATTRS if k in f.attrs}
        daq = f["entry/daq"]
        summary["raw_samples_per_channel"] = {name: int(d.shape[0]) for name, d in daq.items()}
        summary["sample_rate_hz"] = float(daq.attrs["sample_rate_hz"])
        steps = f.get("entry/steps")
        if steps is not None:
            columns = {name: d[()] for name, d in steps.items()}
            count = len(next(iter(columns.values()))) if columns else 0
            summary["steps"] = [
                {name: _plain(values[i]) for name, values in columns.items()} for i in range(count)
            ]
        summary["file_size_bytes"] = path.stat().st_size
        if "analysis_json" in f.attrs:
            import json as _json

            summary["analysis"] = _json.loads(f.attrs["analysis_json"])
    return summary


def _plain(value):
    import math

    import numpy as np

    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and math.isnan(value):
        return None
    return value


def run(args) -> int:
    from rig.commands.sweep import format_table

    summary = read_summary(args.file)
    png = None
    protocol = summary.get("protocol", "")
    if not args.no_plot and "steps" in summary:
        from rig.plotting import free_png_path, plot_sweep

        png = plot_sweep(args.file, free_png_path(args.file))
        summary["plot"] = str(png)
    elif not args.no_plot and protocol in ("grating-scan", "calibrate-stage"):
        from rig.plotting import free_png_path, plot_scan

        png = plot_scan(args.file, free_png_path(args.file))
        summary["plot"] = str(png)
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    for key in SUMMARY_ATTRS:
        if key in summary and summary[key] not in ("", None):
            print(f"{key:>18}: {summary[key]}")
    rate = summary["sample_rate_hz"]
    for name, count in summary["raw_samples_per_channel"].items():
        print(f"{'raw':>18}: {name}: {count} samples ({count / rate:.3f} s at {rate:g} S/s)")
    print(f"{'file size':>18}: {summary['file_size_bytes'] / 1e6:.1f} MB")
    if summary.get("steps"):
        steps = [
            {k: (float("nan") if v is None else v) for k, v in s.items()} for s in summary["steps"]
        ]
        print(format_table(steps))
    if summary.get("analysis"):
        from rig.commands.scan import format_report

        print(format_report(summary["analysis"]))
    if png:
        print(f"plot: {png}", file=sys.stderr)
    return 0
