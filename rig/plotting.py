"""PNG plots of run files, made with matplotlib's non-interactive Agg backend."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np


def free_png_path(run_path: Path) -> Path:
    """`<run>.png` beside the run file, or `<run>-2.png`, ...: never an existing file."""
    run_path = Path(run_path)
    candidate = run_path.with_suffix(".png")
    n = 2
    while candidate.exists():
        candidate = run_path.with_name(f"{run_path.stem}-{n}.png")
        n += 1
    return candidate


def _save(fig, png_path: Path) -> Path:
    """Write the figure to a new file: "x" refuses an existing one (also one made by
    another process since the name was chosen)."""
    png_path = Path(png_path)
    try:
        with open(png_path, "xb") as handle:
            fig.savefig(handle, dpi=110, format="png")
    finally:
        _pyplot().close(fig)
    return png_path


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_sweep(run_path: Path, png_path: Path) -> Path:
    """Two panels: displacement vs pressure (the Fig. 7 view) and the pressure trace."""
    plt = _pyplot()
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
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 8), constrained_layout=True)
    ax1.errorbar(pressure, displacement, yerr=displacement_std, fmt="o-", ms=4, capsize=2)
    ax1.set_xlabel("line pressure (kPa)")
    ax1.set_ylabel("lever displacement towards sample (µm)")
    ax1.set_title(title)
    ax1.grid(True, alpha=0.3)
    ax2.plot(t, p, lw=0.8, label="measured pressure")
    ax2.step(t, sp, where="post", lw=0.8, ls="--", label="setpoint")
    ax2.set_xlabel("sample-clock time (s)")
    ax2.set_ylabel("pressure (kPa)")
    ax2.grid(True, alpha=0.3)
    twin = ax2.twinx()
    twin.plot(t, duty, lw=0.5, color="grey", alpha=0.6, label="PWM duty")
    twin.set_ylabel("PWM duty (fraction)")
    twin.set_ylim(0, 1.05)
    ax2.legend(loc="upper left")
    if len(setpoints):
        ax1.set_xlim(left=min(0.0, float(np.nanmin(pressure)) - 0.5))
    return _save(fig, png_path)


def plot_scan(run_path: Path, png_path: Path) -> Path:
    """The first line of each pass (height vs stage X) and, for images, each pass's image."""
    plt = _pyplot()
    with h5py.File(run_path, "r", libver="latest", swmr=True) as f:
        scan = f["entry/scan"]
        passes = sorted(k for k in scan if k.startswith("pass"))
        profiles = []
        images = []
        for name in passes:
            group = scan[name]
            line = group.get("line000")
            if line is not None and line["x_um"].shape[0]:
                profiles.append(
                    (group.attrs["effective_pressure_pa"], line["x_um"][()], line["height_nm"][()])
                )
            if group["image_nm"].shape[0] > 1:
                images.append(
                    (
                        group.attrs["effective_pressure_pa"],
                        group["x_um"][()],
                        group["y_um"][()],
                        group["image_nm"][()],
                    )
                )
        title = f"{f.attrs['protocol']} {f.attrs['run_uid'][:8]} ({f.attrs['status']})"
    rows = 1 + len(images)
    fig, axes = plt.subplots(
        rows, 1, figsize=(9, 3.6 * rows), constrained_layout=True, squeeze=False
    )
    ax = axes[0, 0]
    for pressure, x, z in profiles:
        label = "unmodified (no air)" if pressure == 0 else f"modified ({pressure:g} Pa)"
        ax.plot(x, z - np.nanpercentile(z, 5), lw=0.7, label=label)
    ax.set_xlabel("stage X (µm)")
    ax.set_ylabel("height (nm)")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    if profiles:
        ax.legend(loc="upper right")
    for i, (pressure, x, y, image) in enumerate(images, start=1):
        ax = axes[i, 0]
        levelled = image - np.nanpercentile(image, 5, axis=1, keepdims=True)  # trench = 0
        mesh = ax.imshow(
            levelled,
            aspect="auto",
            origin="lower",
            cmap="afmhot",
            extent=(x[0], x[-1], y[0], y[-1]),
        )
        ax.set_xlabel("X (µm)")
        ax.set_ylabel("Y (µm)")
        ax.set_title(f"image, {pressure:g} Pa (each line's lower level at 0)")
        fig.colorbar(mesh, ax=ax, label="height (nm)")
    return _save(fig, png_path)
