"""The envelope figure: per lever and preset a row of two maps over pressure x speed.

Left, the critical speed: colour, the rms height error against the quasi-static trace without
air (log scale; the air's offset counts); hatched, the cells the figure's criterion refuses
(offset-aware where it was judged); a line per criterion for v_c(P), a triangle on the
bottom edge where it is below the speed range; dashed, the set-point control (v_c without
air, F2 raised to the air's static contact force), dotted, the same with F2 equal to that
contact force; shaded, the sensitivity band (5th-95th percentile of v_c(P) over the open
quantities), when the study has one. The controls and the band follow `control_criterion`:
the figure's criterion where it gives a v_c at every pressure, else the first that does,
drawn in its colour; red, where the paper's claim puts
v_c (its speed-up times v_c(0), over its pressure range); orange squares, measured critical
speeds (`--measure`). One legend for all panels, below them.

Right, the paper's own measure: the deviation ratio (deviation from the profile with air over
the same without air, same speed), its 0.5 contour, and the paper's speeds (stars).

The x axis spans the studied pressures: the first and last cells are half cells.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from rig.envelope.analysis import DEVIATION_HALVED, LeverEnvelope
from rig.envelope.claims import PAPER_CLAIMS
from rig.envelope.criteria import BOUNCE_RMS, CONTACT_TIME, OFFSET_AWARE
from rig.envelope.model_run import SAME_CONTACT_FORCE, SETPOINT, RunSettings

STYLES = {
    OFFSET_AWARE: {"color": "white", "marker": "s", "mec": "black"},
    BOUNCE_RMS: {"color": "#7fdbff", "marker": "o", "mec": "black"},
    CONTACT_TIME: {"color": "#ff7fd0", "marker": "^", "mec": "black"},
}


def figure_criterion(envelope: LeverEnvelope) -> str:
    return OFFSET_AWARE if OFFSET_AWARE in envelope.criteria else envelope.criteria[0]


def control_criterion(envelope: LeverEnvelope) -> str:
    """The criterion the set-point controls and the sensitivity band are drawn under: the
    figure's own where it gives a v_c at every studied pressure, else the first that does
    (`offset-aware` refuses every speed once the air's offset passes the tolerance, which
    would leave the soft lever's controls without the pressures they are for)."""
    first = figure_criterion(envelope)
    for name in (first, *envelope.criteria):
        if np.isfinite(envelope.by_criterion[name].critical_speeds_m_per_s).all():
            return name
    return first


def pressure_edges(pressures: np.ndarray) -> np.ndarray:
    """Cell edges halfway between the studied pressures, ends at the first and last."""
    p = pressures.astype(float)
    if p.size == 1:
        return np.array([p[0] - 0.5, p[0] + 0.5])
    return np.concatenate([[p[0]], 0.5 * (p[1:] + p[:-1]), [p[-1]]])


def speed_edges(speeds: np.ndarray) -> np.ndarray:
    v = np.log10(speeds)
    inner = 0.5 * (v[1:] + v[:-1])
    return 10 ** np.concatenate([[v[0] - (inner[0] - v[0])], inner, [v[-1] + (v[-1] - inner[-1])]])


def _band_of(sensitivity: list[dict], cantilever: str, criterion: str):
    for lever in sensitivity or []:
        if lever["cantilever"] == cantilever and criterion in lever["criteria"]:
            band = lever["criteria"][criterion]["band"]
            return (
                np.array(lever["pressure_pa"]),
                np.array(band["critical_speed_p5_m_per_s"]),
                np.array(band["critical_speed_p95_m_per_s"]),
            )
    return None


def _critical_panel(ax, env: LeverEnvelope, norm, settings, measured, sensitivity):
    from matplotlib import patheffects
    from matplotlib.colors import to_rgb
    from matplotlib.patches import Rectangle

    criterion = figure_criterion(env)
    x_edges = pressure_edges(env.pressures_pa)
    y_edges = speed_edges(env.map_speeds_m_per_s)
    values = np.clip(env.map_rms_against_no_air_m.T * 1e9, 1e-3, None)
    mesh = ax.pcolormesh(x_edges, y_edges, values, norm=norm, cmap="viridis", shading="flat")
    refused = ~env.map_allowed_by[criterion]
    for i, j in zip(*np.nonzero(refused), strict=True):
        ax.add_patch(
            Rectangle(
                (x_edges[i], y_edges[j]), x_edges[i + 1] - x_edges[i], y_edges[j + 1] - y_edges[j],
                fill=False, hatch="//", lw=0.0, edgecolor=(1, 1, 1, 0.35),
            )
        )  # fmt: skip
    controlled = control_criterion(env)
    control_colour = STYLES[controlled]["color"]
    band = _band_of(sensitivity, env.cantilever, controlled)
    if band is not None:
        pressures, low, high = band
        ax.fill_between(
            pressures, low, high, facecolor=(*to_rgb(control_colour), 0.22),
            edgecolor=control_colour, lw=1.0, linestyle="-.",
            label=f"sensitivity band, {controlled} (5-95 %)",
            path_effects=[patheffects.withStroke(linewidth=2.2, foreground="black")],
        )  # fmt: skip
    bottom = y_edges[0]
    for name, curve in env.by_criterion.items():
        style = STYLES[name]
        v = curve.critical_speeds_m_per_s
        ax.plot(
            env.pressures_pa, v, "-", lw=2.0 if name == criterion else 1.3, ms=5,
            label=f"v_c(P), {name}", clip_on=False,
            path_effects=[patheffects.withStroke(linewidth=2.8, foreground="black")], **style,
        )  # fmt: skip
        below = ~np.isfinite(v)
        if below.any():
            ax.plot(
                env.pressures_pa[below], np.full(int(below.sum()), bottom), "v", ms=8,
                color=style["color"], mec="black", clip_on=False,
                label=f"below the speed range, {name}",
            )  # fmt: skip
    zero = int(np.argmin(env.pressures_pa))
    v0 = env.by_criterion[criterion].critical_speeds_m_per_s[zero]
    v0_controlled = env.by_criterion[controlled].critical_speeds_m_per_s[zero]
    for variant, line, text in (
        (SAME_CONTACT_FORCE, "--", "no air, F2 raised to the same contact force"),
        (SETPOINT, ":", "no air, F2 = the contact force with air"),
    ):
        control = env.setpoint.get(variant)
        if control is None:
            continue
        ax.plot(
            [env.pressures_pa[zero], *control["pressure_pa"]],
            [v0_controlled, *[c.speed_m_per_s for c in control[controlled]]],
            line, color=control_colour, lw=1.6, label=f"{text} ({controlled})",
            path_effects=[patheffects.withStroke(linewidth=3.2, foreground="black")],
        )  # fmt: skip
    claim = PAPER_CLAIMS[env.cantilever]
    top = y_edges[-1]
    if math.isfinite(v0):
        lo, hi = claim.pressure_range_pa
        target = claim.min_speedup * v0
        ax.plot(
            [lo, hi], [target, target], "-", color="red", lw=2.0,
            label="the paper's claim: its speed-up x v_c(0), over its pressures",
        )  # fmt: skip
        ax.axvspan(lo, hi, color="red", alpha=0.08)
        top = max(top, 1.5 * target)  # the paper's claim stays in view above a short range
    for m in measured or []:
        if (m["cantilever"], m["preset"]) == (env.cantilever, env.preset) and m.get(
            "measured_critical_speed_m_per_s"
        ):
            ax.plot(
                m["pressure_pa"], m["measured_critical_speed_m_per_s"], "s", color="orange",
                mec="black", ms=8, label="measured (simulated rig)",
            )  # fmt: skip
    ax.set_yscale("log")
    ax.set_ylim(y_edges[0], top)
    ax.set_xlim(x_edges[0], x_edges[-1])
    ax.set_xlabel("effective air pressure (Pa)")
    ax.set_ylabel("scan speed (m/s)")
    ups = ", ".join(f"{name} {curve.max_speedup:.3g}x" for name, curve in env.by_criterion.items())
    ax.set_title(
        f"{env.cantilever} lever, {env.preset} preset (paper: {claim.speedup_text}, "
        f"{claim.pressure_text})\nmax speed-up: {ups}",
        fontsize=8.5,
    )
    return mesh


def _deviation_panel(ax, env: LeverEnvelope, norm):
    x_edges = pressure_edges(env.pressures_pa)
    y_edges = speed_edges(env.map_speeds_m_per_s)
    ratio = np.clip(env.map_deviation_ratio.T, norm.vmin, norm.vmax)
    mesh = ax.pcolormesh(x_edges, y_edges, ratio, norm=norm, cmap="coolwarm", shading="flat")
    if env.pressures_pa.size > 1:
        ax.contour(
            env.pressures_pa, env.map_speeds_m_per_s, env.map_deviation_ratio.T,
            levels=[DEVIATION_HALVED], colors="black", linewidths=1.2,
        )  # fmt: skip
    for entry in env.deviation_at_paper_speeds:
        speed = entry["speed_m_per_s"]
        ratios = np.array([np.nan if r is None else r for r in entry["ratio"]])
        halved = ratios <= DEVIATION_HALVED
        ax.plot(env.pressures_pa, np.full(ratios.shape, speed), ":", color="black", lw=0.8)
        ax.plot(
            env.pressures_pa[halved], np.full(int(halved.sum()), speed), "*", color="gold",
            mec="black", ms=11,
        )  # fmt: skip
        window = entry["window_pa"]
        text = f"halved at {window[0]:g}-{window[1]:g} Pa" if window else "halved nowhere"
        ax.annotate(
            f"paper's speed {speed * 1e3:g} mm/s: {text}", (x_edges[0], speed),
            xytext=(4, 4), textcoords="offset points", fontsize=7,
            bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "none", "alpha": 0.7},
        )  # fmt: skip
    ax.set_yscale("log")
    ax.set_ylim(y_edges[0], y_edges[-1])
    ax.set_xlim(x_edges[0], x_edges[-1])
    ax.set_xlabel("effective air pressure (Pa)")
    ax.set_title(
        f"{env.cantilever} lever, {env.preset} preset: deviation ratio\n(contour: 0.5; "
        "stars: halved at the paper's speeds)",
        fontsize=8.5,
    )
    return mesh


def plot_envelopes(
    envelopes: list[LeverEnvelope],
    path: Path,
    settings: RunSettings,
    measured: list[dict] | None = None,
    sensitivity: list[dict] | None = None,
) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    rows = len(envelopes)
    fig, axes = plt.subplots(
        rows, 2, figsize=(13.0, 4.2 * rows + 1.2), squeeze=False, layout="constrained"
    )
    values = np.concatenate([e.map_rms_against_no_air_m.ravel() * 1e9 for e in envelopes])
    values = values[np.isfinite(values) & (values > 0)]
    norm = LogNorm(vmin=max(values.min(), 1e-3), vmax=values.max()) if values.size else None
    ratio_norm = LogNorm(vmin=0.1, vmax=10.0)
    left = right = None
    for row, env in zip(axes, envelopes, strict=True):
        left = _critical_panel(row[0], env, norm, settings, measured, sensitivity)
        right = _deviation_panel(row[1], env, ratio_norm)
    if left is not None:
        for column, mesh, label in (
            (0, left, "rms against the quasi-static\ntrace without air (nm)"),
            (1, right, "deviation ratio\n(with air / without air)"),
        ):
            bar = fig.colorbar(mesh, ax=axes[:, column].tolist(), shrink=0.6, aspect=40, pad=0.01)
            bar.set_label(label, fontsize=9)
    from matplotlib.patches import Patch

    handles, labels = [], []
    for ax in axes[:, 0]:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            if label.startswith("sensitivity band"):  # pale on the white legend: a proxy
                name = label.removeprefix("sensitivity band, ").split(" (")[0]
                colour = STYLES[name]["color"] if name != OFFSET_AWARE else "0.85"
                handle = Patch(facecolor=colour, edgecolor="black", linestyle="-.")
            if label not in labels:
                handles.append(handle)
                labels.append(label)
    fig.legend(handles, labels, loc="outside lower center", ncol=3, fontsize=8, frameon=False)
    fig.suptitle(
        f"Operating envelope (tolerance {settings.tolerance_m * 1e9:g} nm; contact-time: "
        f"at most {settings.out_of_contact_tolerance * 100:g} % out of contact)",
        fontsize=11,
    )
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
