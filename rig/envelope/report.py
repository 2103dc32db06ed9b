"""The text tables `rig envelope` prints: cases per criterion, the deviation ratio at the
paper's speeds, the set-point control, the sensitivity study, the rig preset's records."""

from __future__ import annotations

import math

from rig.envelope.model_run import SAME_CONTACT_FORCE, SETPOINT


def speed_text(v: float | None) -> str:
    if v is None:
        return "—"
    if v >= 1e-3:
        return f"{v * 1e3:.4g} mm/s"
    return f"{v * 1e6:.4g} µm/s"


def _up(value: float | None) -> str:
    return "—" if value is None else f"{value:.3g}x"


def format_cases(cases: list[dict], criteria: list[str]) -> str:
    """One line per case: v_c and speed-up under every criterion."""
    head = f"{'lever':>6} {'preset':>6} {'P (Pa)':>7}"
    for name in criteria:
        head += f" | {name + ' v_c':>20} {'speed-up':>9}"
    lines = [head]
    for c in cases:
        line = f"{c['cantilever']:>6} {c['preset']:>6} {c['pressure_pa']:>7g}"
        for name in criteria:
            found = c["criteria"][name]
            v = found["critical_speed_m_per_s"]
            text = speed_text(v) if v is not None else found["status"]
            if found["status"] == "at least":
                text = ">= " + text
            line += f" | {text:>20} {_up(found['speedup']):>9}"
        lines.append(line)
    return "\n".join(lines)


def format_deviation(levers: list[dict]) -> str:
    """The paper's own measure: the deviation ratio at the paper's speeds, and its window."""
    lines = [
        "| lever | preset | speed | deviation ratio per pressure | window (ratio <= 0.5) |",
        "|---|---|---|---|---|",
    ]
    for lever in levers:
        for entry in lever["deviation_ratio"]:
            ratios = ", ".join(
                f"{p:g} Pa {r:.2f}" if r is not None else f"{p:g} Pa —"
                for p, r in zip(entry["pressure_pa"], entry["ratio"], strict=True)
            )
            window = entry["window_pa"]
            lines.append(
                f"| {lever['cantilever']} | {lever['preset']} | "
                f"{speed_text(entry['speed_m_per_s'])} | {ratios} | "
                f"{f'{window[0]:g}-{window[1]:g} Pa' if window else 'none'} |"
            )
    return "\n".join(lines)


def format_setpoint(levers: list[dict], criteria: list[str]) -> str:
    """v_c without air at the raised set point, beside v_c with air, per criterion."""
    lines = [
        "| lever | preset | pressure | control | F2 | criterion | v_c with air | v_c control "
        "| air beyond the press | press share |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    names = {SETPOINT: "F2 = air's contact force", SAME_CONTACT_FORCE: "same contact force"}
    for lever in levers:
        for row in lever["setpoint_control"]:
            for name in criteria:
                found = row["criteria"][name]
                share = found["press_share"]
                control = found["critical_speed_m_per_s"]
                lines.append(
                    f"| {lever['cantilever']} | {lever['preset']} | {row['pressure_pa']:g} Pa | "
                    f"{names[row['variant']]} | {row['clamping_force_n'] * 1e9:.4g} nN | {name} | "
                    f"{speed_text(found['with_air_critical_speed_m_per_s'])} | "
                    f"{speed_text(control) if control else found['status']} | "
                    f"{_up(found['air_beyond_press'])} | "
                    f"{'—' if share is None else f'{share * 100:.0f} %'} |"
                )
    return "\n".join(lines)


def _bounded_speed(speed_m_per_s: float, searched: tuple[float, float]) -> str:
    """A censored sample stands one ladder step below the searched range (or at its top):
    a percentile there is a bound, not a critical speed."""
    low, high = searched
    if speed_m_per_s < low:
        return f"< {speed_text(low)}"
    return f">= {speed_text(high)}" if speed_m_per_s >= high else speed_text(speed_m_per_s)


def _bounded_speedup(speedup: float, censored: bool, ladder_step: float) -> str:
    """A speed-up whose percentile lies among the censored samples: their v_c is below the
    slowest speed searched, so the speed-up is below the stand-in's times one ladder step."""
    return f"< {speedup * ladder_step:.3g}x" if censored else f"{speedup:.3g}x"


def format_sensitivity(levers: list[dict]) -> str:
    """Per lever and criterion: the band at every pressure and the quantities by influence."""
    lines = []
    for lever in levers:
        lines.append(
            f"sensitivity, {lever['cantilever']} lever: {lever['points']} samples "
            f"({lever['samples']} base), {lever['model_runs']} model runs"
        )
        for name, found in lever["criteria"].items():
            band = found["band"]
            lines.append(f"  {name}: v_c 5-95 % (median) and speed-up 5-95 % per pressure")
            searched = lever.get("speed_range_m_per_s", (0.0, math.inf))
            step = lever.get("ladder_step", 1.0)
            for i, p in enumerate(lever["pressure_pa"]):
                below = band["below_range_fraction"][i]
                v5, v50, v95 = (
                    _bounded_speed(band[f"critical_speed_p{q}_m_per_s"][i], searched)
                    for q in (5, 50, 95)
                )
                up5, up95 = (
                    _bounded_speedup(band[f"speedup_p{q}"][i], below >= share, step)
                    for q, share in ((5, 0.05), (95, 0.95))
                )
                lines.append(
                    f"    {p:>6g} Pa: {v5} .. {v95} ({v50}); {up5} .. {up95}; "
                    f"below range {below * 100:.0f} %"
                )
            for output, indices in found["indices"].items():
                st = indices["ST"]
                if not st:
                    lines.append(f"    {output}: no variance (nothing to attribute)")
                    continue
                ranked = ", ".join(
                    f"{q} {st[q]:.2f}" for q in indices["ranking"] if st[q] is not None
                )
                lines.append(f"    {output}, total Sobol' index: {ranked}")
    return "\n".join(lines)


def format_rig_levers(levers: list[dict]) -> str:
    lines = []
    for lever in levers:
        thermal = lever["thermal_record"] or "none (the Table 1 lever's stiffness and modes)"
        lines.append(
            f"rig preset, {lever['cantilever']} lever ({lever['component']}): aero record "
            f"{lever['aero_record']} (factor {lever['effective_pressure_factor']:.4g}, air force "
            f"scale {lever['air_force_scale']:.3g}), thermal record {thermal}; spring constant "
            f"{lever['spring_constant_n_per_m']:.4g} N/m"
        )
    return "\n".join(lines)
