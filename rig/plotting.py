"""PNG plots of run files, drawn with matplotlib's Agg renderer and written as new files.

The figures are built on `matplotlib.figure.Figure` without pyplot: no global figure
registry to clean up, and one import fewer at start-up. The sweep figure lives here; the
scan figure in rig/scan_plot.py.
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np


def free_png_path(run_path: Path) -> Path:
    """`<run>.png` beside the run file, or `<run>-2.png`, ...: never an existing file."""
    run_path = Path(run_path)
    candidate = run_path.with_suffix(".png")
    n = 2
    while candidate.exists() or candidate.is_symlink():
        candidate = run_path.with_name(f"{run_path.stem}-{n}.png")
        n += 1
    return candidate


def new_figure(*, layout: str | None = "constrained", **kwargs):
    """A figure not known to pyplot (Agg canvas), laid out by constrained layout unless
    told otherwise."""
    from matplotlib.figure import Figure

    return Figure(layout=layout, **kwargs)


def save_png(fig, png_path: Path) -> Path:
    """Write the figure to a new file: "x" refuses an existing one (also one made by
    another process since the name was chosen)."""
    png_path = Path(png_path)
    with open(png_path, "xb") as handle:
        fig.savefig(handle, dpi=110, format="png")
    return png_path


def prepare() -> None:
    """Start loading the plotting code in a helper process while a run goes on."""
    from rig import plot_worker

    plot_worker.start()


def plot_sweep(run_path: Path, png_path: Path) -> Path:
    """Two panels: displacement vs pressure (the Fig. 7 view) and the pressure trace.
    Drawn by the helper process when `prepare()` started one."""
    from rig import plot_worker

    drawn = plot_worker.draw("sweep", run_path, png_path)
    if drawn is not None:
        return drawn
    return save_png(sweep_figure(run_path), png_path)


def sweep_figure(run_path: Path):
    with h5py.File(run_path, "r", libver="latest", swmr=True) as f:
        steps = f["entry/steps"]
        pressure = steps["mean_pressure_kpa"][()]
        displacement = steps["mean_displacement_um"][()]
        displacement_std = steps["std_displacement_um"][()]
        setpoints = steps["setpoint_kpa"][()]
        control = f["entry/control"]
        t = control["time_s"][()]
        p = control["pressure_kpa"][()]
        sp = control["setpoint_kpa"][()]
        duty = control["duty_fraction"][()]
        title = f"{f.attrs['protocol']} {f.attrs['run_uid'][:8]} ({f.attrs['status']})"
    # fixed margins: the two panels' labels are known, and a constrained layout costs a
    # third of the drawing time the user waits for after every sweep
    fig = new_figure(figsize=(8, 8), layout=None)
    fig.subplots_adjust(left=0.09, right=0.9, top=0.95, bottom=0.065, hspace=0.22)
    ax1, ax2 = fig.subplots(2, 1)
    ax1.errorbar(
        pressure, displacement, yerr=displacement_std, fmt="o-", ms=4, capsize=2,
        label="step mean ± std",
    )  # fmt: skip
    ax1.set_xlabel("line pressure (kPa)")
    ax1.set_ylabel("lever displacement towards sample (µm)")
    ax1.set_title(title)
    ax1.grid(True, alpha=0.3)
    ax1.legend(loc="best")
    ax2.plot(t, p, lw=0.8, label="measured pressure")
    ax2.step(t, sp, where="post", lw=0.8, ls="--", label="setpoint")
    ax2.set_xlabel("sample-clock time (s)")
    ax2.set_ylabel("pressure (kPa)")
    ax2.grid(True, alpha=0.3)
    twin = ax2.twinx()
    twin.plot(t, duty, lw=0.5, color="grey", alpha=0.6, label="PWM duty (right axis)")
    twin.set_ylabel("PWM duty (fraction)")
    twin.set_ylim(0, 1.05)
    # one legend for both axes: the duty trace lives on the twin and had none
    handles, labels = ax2.get_legend_handles_labels()
    twin_handles, twin_labels = twin.get_legend_handles_labels()
    ax2.legend(handles + twin_handles, labels + twin_labels, loc="upper left")
    if len(setpoints):
        ax1.set_xlim(left=min(0.0, float(np.nanmin(pressure)) - 0.5))
    return fig


def plot_scan(run_path: Path, png_path: Path) -> Path:
    from rig.scan_plot import plot_scan as draw

    return draw(run_path, png_path)
