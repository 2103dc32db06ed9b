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
    """Two panels: displacement vs pressure (the Fig. 7 view) and the pressure trace."""
    return _drawn("sweep", sweep_figure, run_path, png_path)


def _drawn(kind: str, figure, run_path: Path, png_path: Path) -> Path:
    """By the helper process when `prepare()` started one, else here."""
    from rig import plot_worker

    drawn = plot_worker.draw(kind, run_path, png_path)
    if drawn is not None:
        return drawn
    return save_png(figure(run_path), png_path)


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
        direction = steps["direction"][()] if "direction" in steps else np.zeros(len(pressure))
    fig, ax1, ax2 = _fig7_and_regulation(title, "line pressure (kPa)")
    _branches(ax1, pressure, displacement, displacement_std, direction)
    ax1.legend(loc="best")
    _regulation(ax2, t, p, sp, duty, steps=True)
    if len(setpoints):
        ax1.set_xlim(left=min(0.0, float(np.nanmin(pressure)) - 0.5))
    return fig


def plot_scan(run_path: Path, png_path: Path) -> Path:
    from rig.scan_plot import plot_scan as draw

    return draw(run_path, png_path)


def _branches(ax, pressure, displacement, displacement_std, direction) -> None:
    """Fig. 7's points; with a falling branch (up-down sweeps, ramps) each branch its own."""
    direction = np.asarray(direction)
    if not np.any(direction < 0):
        ax.errorbar(
            pressure,
            displacement,
            yerr=displacement_std,
            fmt="o-",
            ms=4,
            capsize=2,
            label="step mean ± std",
        )
        return
    # the turning point belongs to both branches, so the two lines meet there
    falling = np.flatnonzero(direction < 0)
    turn = falling[0] - 1 if falling[0] > 0 else falling[0]
    rising = np.flatnonzero(direction >= 0)
    rising = rising[rising <= turn] if len(rising) else rising
    down = np.concatenate(([turn], falling)) if turn not in falling else falling
    for idx, label, style in ((rising, "pressure rising", "o-"), (down, "pressure falling", "s--")):
        ax.errorbar(
            pressure[idx],
            displacement[idx],
            yerr=displacement_std[idx],
            fmt=style,
            ms=4,
            capsize=2,
            label=label,
        )
    ax.legend(loc="upper left")


def plot_ramp(run_path: Path, png_path: Path) -> Path:
    """The ramp's binned displacement vs measured pressure, and the pressure trace."""
    return _drawn("ramp", ramp_figure, run_path, png_path)


def ramp_figure(run_path: Path):
    with h5py.File(run_path, "r", libver="latest", swmr=True) as f:
        bins = f["entry/bins"]
        pressure = bins["mean_pressure_kpa"][()]
        displacement = bins["mean_displacement_um"][()]
        displacement_std = bins["std_displacement_um"][()]
        direction = bins["direction"][()]
        control = f["entry/control"]
        t = control["time_s"][()]
        p = control["pressure_kpa"][()]
        sp = control["setpoint_kpa"][()]
        duty = control["duty_fraction"][()]
        title = f"{f.attrs['protocol']} {f.attrs['run_uid'][:8]} ({f.attrs['status']})"
    fig, ax1, ax2 = _fig7_and_regulation(title, "line pressure, bin mean (kPa)")
    for sign, label, style in ((1, "pressure rising", "o-"), (-1, "pressure falling", "s--")):
        idx = np.flatnonzero(direction == sign)
        if len(idx):
            ax1.errorbar(
                pressure[idx],
                displacement[idx],
                yerr=displacement_std[idx],
                fmt=style,
                ms=3,
                capsize=1.5,
                label=label,
            )
    ax1.legend(loc="upper left")
    _regulation(ax2, t, p, sp, duty, steps=False)
    return fig


def _fig7_and_regulation(title: str, pressure_label: str):
    """Two panels: displacement vs pressure above, the regulation trace below."""
    # fixed margins: the two panels' labels are known, and a constrained layout costs a
    # third of the drawing time the user waits for after every sweep
    fig = new_figure(figsize=(8, 8), layout=None)
    fig.subplots_adjust(left=0.09, right=0.9, top=0.95, bottom=0.065, hspace=0.22)
    ax1, ax2 = fig.subplots(2, 1)
    ax1.set_xlabel(pressure_label)
    ax1.set_ylabel("lever displacement towards sample (µm)")
    ax1.set_title(title)
    ax1.grid(True, alpha=0.3)
    return fig, ax1, ax2


def _regulation(ax, t, pressure_kpa, setpoint_kpa, duty, *, steps: bool) -> None:
    """Measured pressure and setpoint against the sample clock, PWM duty on the right."""
    ax.plot(t, pressure_kpa, lw=0.8, label="measured pressure")
    if steps:
        ax.step(t, setpoint_kpa, where="post", lw=0.8, ls="--", label="setpoint")
    else:  # a ramp's setpoint moves every block
        ax.plot(t, setpoint_kpa, lw=0.8, ls="--", label="setpoint")
    ax.set_xlabel("sample-clock time (s)")
    ax.set_ylabel("pressure (kPa)")
    ax.grid(True, alpha=0.3)
    twin = ax.twinx()
    twin.plot(t, duty, lw=0.5, color="grey", alpha=0.6, label="PWM duty (right axis)")
    twin.set_ylabel("PWM duty (fraction)")
    twin.set_ylim(0, 1.05)
    # one legend for both axes: the duty trace lives on the twin
    handles, labels = ax.get_legend_handles_labels()
    twin_handles, twin_labels = twin.get_legend_handles_labels()
    ax.legend(handles + twin_handles, labels + twin_labels, loc="upper left")
