"""PNG plots of run files, made with matplotlib's non-interactive Agg backend."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np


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
    png_path = Path(png_path)
    fig.savefig(png_path, dpi=110)
    plt.close(fig)
    return png_path
