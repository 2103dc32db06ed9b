"""The envelope figure: per lever and preset, the coarse map with v_c(P) and the paper's claim.

Colour: rms height error against the quasi-static trace (log scale); the refused cells are
hatched. The line is the critical speed v_c(P) from the bisection. The paper's claim is drawn
where it would put v_c: its minimum speed-up times the model's v_c(0), over the pressure
range it names (dashed box). Measured critical speeds (`--measure`) are drawn as squares.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from rig.envelope.analysis import LeverEnvelope
from rig.envelope.claims import PAPER_CLAIMS


def _edges(values: np.ndarray, log: bool) -> np.ndarray:
    v = np.log10(values) if log else values.astype(float)
    if v.size == 1:
        mid = np.array([v[0] - 0.5, v[0] + 0.5])
    else:
        inner = 0.5 * (v[1:] + v[:-1])
        mid = np.concatenate([[v[0] - (inner[0] - v[0])], inner, [v[-1] + (v[-1] - inner[-1])]])
    return 10**mid if log else mid


def plot_envelopes(
    envelopes: list[LeverEnvelope],
    path: Path,
    tolerance_m: float,
    measured: list[dict] | None = None,
) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm
    from matplotlib.patches import Rectangle

    n = len(envelopes)
    cols = 2 if n > 1 else 1
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(6.2 * cols, 4.6 * rows), squeeze=False)
    values = np.concatenate([e.map_rms_height_error_m.ravel() * 1e9 for e in envelopes])
    values = values[np.isfinite(values) & (values > 0)]
    norm = LogNorm(vmin=max(values.min(), 1e-3), vmax=values.max()) if values.size else None
    mesh = None
    for ax, env in zip(axes.ravel(), envelopes, strict=False):
        x_edges = _edges(env.pressures_pa, log=False)
        y_edges = _edges(env.map_speeds_m_per_s, log=True)
        rms = np.clip(env.map_rms_height_error_m.T * 1e9, 1e-3, None)
        mesh = ax.pcolormesh(x_edges, y_edges, rms, norm=norm, cmap="viridis", shading="flat")
        # refused cells hatched, cell by cell (so both criteria show, not only the colour's)
        for i, j in zip(*np.nonzero(~env.map_allowed), strict=True):
            ax.add_patch(
                Rectangle(
                    (x_edges[i], y_edges[j]), x_edges[i + 1] - x_edges[i],
                    y_edges[j + 1] - y_edges[j], fill=False, hatch="//", lw=0.0,
                    edgecolor=(1, 1, 1, 0.35),
                )
            )  # fmt: skip
        v = env.critical_speeds_m_per_s
        ax.plot(env.pressures_pa, v, "o-", color="white", mec="black", lw=2.0, label="model v_c(P)")
        claim = PAPER_CLAIMS[env.cantilever]
        v0 = v[int(np.argmin(np.abs(env.pressures_pa)))]
        if math.isfinite(v0):
            lo, hi = claim.pressure_range_pa
            target = claim.min_speedup * v0
            ax.plot(
                [lo, hi], [target, target], "--", color="red", lw=2.0,
                label=f"paper: {claim.speedup_text} v_c(0), {claim.pressure_text}",
            )  # fmt: skip
            ax.axvspan(lo, hi, color="red", alpha=0.08)
        for m in measured or []:
            if (m["cantilever"], m["preset"]) == (env.cantilever, env.preset) and m.get(
                "measured_critical_speed_m_per_s"
            ):
                ax.plot(
                    m["pressure_pa"], m["measured_critical_speed_m_per_s"], "s", color="orange",
                    mec="black", ms=8, label="measured (simulated rig)",
                )  # fmt: skip
        ax.set_yscale("log")
        top = y_edges[-1]
        if math.isfinite(v0):  # the paper's claim stays in view above a short speed range
            top = max(top, 1.5 * claim.min_speedup * v0)
        ax.set_ylim(y_edges[0], top)
        ax.set_xlim(x_edges[0], x_edges[-1])
        ax.set_xlabel("effective air pressure (Pa)")
        ax.set_ylabel("scan speed (m/s)")
        speedup = env.max_speedup
        ax.set_title(
            f"{env.cantilever} lever, {env.preset} preset: max speed-up "
            f"{speedup:.3g}x at {env.best_pressure_pa:g} Pa",
            fontsize=10,
        )
        handles, labels = ax.get_legend_handles_labels()
        unique = dict(zip(labels, handles, strict=True))
        ax.legend(unique.values(), unique.keys(), loc="lower right", fontsize=7, framealpha=0.85)
    for ax in axes.ravel()[n:]:
        ax.set_visible(False)
    if mesh is not None:
        bar = fig.colorbar(mesh, ax=axes.ravel().tolist(), shrink=0.9)
        bar.set_label("rms height error vs quasi-static trace (nm); hatched: refused")
    fig.suptitle(
        f"Operating envelope (tolerance {tolerance_m * 1e9:g} nm on bounce and rms error)",
        fontsize=11,
    )
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
