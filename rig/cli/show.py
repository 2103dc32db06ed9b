"""`rig show FILE...`: each run file's summary, and a plot of it.

The plot never replaces a file: it is `<run>-show.png` (or `-show-2.png`, ...) beside the
run file, or in the folder `--out` names, so the run's own plot stays as the run left it.
The summary is printed before the plot is drawn: a folder the plot cannot be written to
costs the plot, not the summary.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from rig.errors import RunFailed, UsageError
from rig.runfile.reader import DamagedRunFile, RunFileError, RunReader

SUMMARY_ATTRS = (
    "format",
    "format_version",
    "protocol",
    "protocol_shape",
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
    parser = subparsers.add_parser("show", help="summarise run files and plot them")
    parser.add_argument("files", type=Path, nargs="+", metavar="FILE", help=".h5 run files")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.add_argument("--no-plot", action="store_true", help="do not write the PNG")
    parser.add_argument(
        "--out", type=Path, default=None, help="folder for the plots [beside each run file]"
    )
    parser.set_defaults(func=run)


MALFORMED = (KeyError, AttributeError, TypeError, ValueError, IndexError, OSError, RuntimeError)
"""What reading a file that says afm-rig-run but lacks its layout (or whose HDF5 metadata
is damaged past the reader's checks) raises."""


def read_summary(path: Path) -> dict:
    """The run file's attributes, raw stream lengths, step table and analysis, as plain
    values. A damaged or malformed file is one UsageError naming the file."""
    with RunReader(path) as reader:  # the one opener: the same verdict as `rig runs`
        try:
            return _summary(reader, path)
        except MALFORMED as exc:
            # a file that says afm-rig-run but lacks its layout: name what is wrong
            raise DamagedRunFile(f"{path} is a malformed afm-rig run file: {_what(exc)}") from None


def _what(exc: Exception) -> str:
    text = str(exc).strip("'\"") or type(exc).__name__
    return text.replace("Unable to synchronously open object ", "")


def _summary(reader: RunReader, path: Path) -> dict:
    attrs = reader.h5.attrs
    summary = {k: _plain(reader.attr(k)) for k in SUMMARY_ATTRS if k in attrs}
    for key in ("status", "protocol", "error"):  # text, or the reader says what is wrong
        if key in summary:
            summary[key] = reader._text(key, "")
    summary["raw_samples_per_channel"] = {
        name: reader.raw_samples(name) for name in reader.channels
    }
    summary["sample_rate_hz"] = reader.sample_rate_hz
    steps = reader.steps
    if "steps" in reader.h5["entry"]:
        count = len(next(iter(steps.values()))) if steps else 0
        summary["steps"] = [
            {name: _plain(values[i]) for name, values in steps.items()} for i in range(count)
        ]
    summary["file_size_bytes"] = path.stat().st_size
    analysis = reader.attr("analysis_json")
    if analysis is not None:
        summary["analysis"] = reader.analysis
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


def plot_path(run_path: Path, out: Path | None) -> Path:
    """A new PNG name for `rig show`'s plot: never the run's own `<run>.png`."""
    from rig.plots import free_png_path

    folder = Path(out) if out is not None else Path(run_path).parent
    return free_png_path(folder / f"{Path(run_path).stem}-show.h5")


def figure_for(summary: dict):
    """The run's figure: its protocol's, else the one of its file's shape (a protocol no
    longer listed, or a file written before files said their shape); None: no figure."""
    from rig.protocols.registry import known

    definition = known(summary.get("protocol", ""))
    if definition is not None and definition.figure is not None:
        return definition.figure
    shape = summary.get("protocol_shape") or _shape_from_layout(summary)
    if shape == "scan":
        from rig.plots.scan import scan_figure

        return scan_figure
    if shape == "sweep":
        from rig.plots.sweep import sweep_figure

        return sweep_figure
    if shape == "ramp":
        from rig.plots.sweep import ramp_figure

        return ramp_figure
    return None


def _shape_from_layout(summary: dict) -> str:
    if "analysis" in summary:
        return "scan"
    if "steps" in summary:
        return "sweep"
    return ""


def write_plot(run_path: Path, summary: dict, out: Path | None) -> Path | None:
    from rig.plots import save_png

    figure = figure_for(summary)
    if figure is None:
        return None
    png = plot_path(run_path, out)
    try:
        return save_png(figure(run_path), png)
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise RunFailed(f"the plot of {run_path} could not be written to {png}: {reason}") from None
    except MALFORMED as exc:
        raise DamagedRunFile(f"{run_path} is a malformed afm-rig run file: {_what(exc)}") from None


def format_summary(summary: dict) -> str:
    """The summary as text for people: one value per line, then the step or scan table."""
    from rig.protocols.pressure_sweep import format_table

    lines = []
    for key in SUMMARY_ATTRS:
        if key in summary and summary[key] not in ("", None):
            lines.append(f"{key:>18}: {summary[key]}")
    rate = summary["sample_rate_hz"]
    for name, count in summary["raw_samples_per_channel"].items():
        lines.append(f"{'raw':>18}: {name}: {count} samples ({count / rate:.3f} s at {rate:g} S/s)")
    lines.append(f"{'file size':>18}: {summary['file_size_bytes'] / 1e6:.1f} MB")
    if summary.get("steps"):
        steps = [
            {k: (float("nan") if v is None else v) for k, v in s.items()} for s in summary["steps"]
        ]
        lines.append(format_table(steps))
    if summary.get("analysis"):
        from rig.protocols.scan_analysis import format_report

        lines.append(format_report(summary["analysis"]))
    return "\n".join(lines)


def plot_folder(out: Path | None) -> Path | None:
    """`--out`: a folder for the plots, made if missing (as `rig sweep --out` makes one);
    refused when it names a file."""
    if out is None:
        return None
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out} exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"--out {out}: cannot make the folder ({exc.strerror})") from None
    return out


def run(args) -> int:
    """Each file's summary (and plot) as it is read; a file that cannot be read is one
    line on stderr and exit 2, after every other file has been shown."""
    out = plot_folder(args.out) if not args.no_plot else args.out
    several = len(args.files) > 1
    failed, unreadable, documents = [], [], []
    for path in args.files:
        try:
            summary = read_summary(path)
        except RunFileError as exc:
            unreadable.append(path)
            print(f"rig: error: {exc}", file=sys.stderr, flush=True)
            if several:
                documents.append({"run_file": str(path), "error": str(exc)})
            continue
        if not args.json:
            if several:
                print(f"{chr(10) if documents else ''}== {path}")
            print(format_summary(summary), flush=True)
        if not args.no_plot:
            try:
                png = write_plot(path, summary, out)
            except RunFileError as exc:
                unreadable.append(path)
                print(f"rig: error: {exc}", file=sys.stderr)
                png = None
            except RunFailed as exc:
                failed.append(str(exc))
                print(f"rig: {exc}", file=sys.stderr)
                png = None
            if png:
                summary["plot"] = str(png)
                if not args.json:
                    print(f"plot: {png}", file=sys.stderr)
        documents.append(summary)
    if args.json and documents:
        print(json.dumps(documents[0] if not several else documents, indent=2))
    if unreadable:
        return 2
    return 1 if failed else 0
