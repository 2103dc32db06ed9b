"""The study's results in its file: NXdata maps and v_c(P) curves per criterion, the set-point
controls, the sensitivity band and indices, the comparison, status.

Written once, when every run is in; the rows are sorted first (store.sort_runs) so that the
file's content does not depend on the order the runs arrived in, or on a resume.
"""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np

from rig.envelope import store
from rig.envelope.analysis import LeverEnvelope
from rig.envelope.criteria import BOUNCE_RMS, DESCRIPTIONS, slug
from rig.runfile import utc_now_iso


def _dataset(group: h5py.Group, name: str, data, units: str = "", long_name: str = ""):
    d = group.create_dataset(name, data=data)
    if units:
        d.attrs["units"] = units
    if long_name:
        d.attrs["long_name"] = long_name
    return d


def _write_map(entry: h5py.Group, env: LeverEnvelope) -> None:
    g = entry.create_group(f"map_{env.lever}")
    allowed = [f"allowed_{slug(c)}" for c in env.criteria]
    g.attrs.update(
        {
            "NX_class": "NXdata",
            "signal": "rms_height_error_nm",
            "auxiliary_signals": [
                "bounce_nm", "out_of_contact_percent", "rms_against_no_air_nm",
                "rise_above_no_air_nm", "deviation_nm", "deviation_ratio", *allowed,
            ],
            "axes": ["pressure_pa", "speed_m_per_s"],
            "pressure_pa_indices": 0,
            "speed_m_per_s_indices": 1,
            "cantilever": env.cantilever,
            "preset": env.preset,
        }
    )  # fmt: skip
    _dataset(g, "title", f"{env.cantilever} lever, {env.preset} preset: coarse map")
    _dataset(
        g, "rms_height_error_nm", env.map_rms_height_error_m * 1e9, "nm",
        "rms height error against the quasi-static trace at the same pressure (nm)",
    )  # fmt: skip
    _dataset(g, "bounce_nm", env.map_bounce_m * 1e9, "nm", "largest tip-surface gap (nm)")
    _dataset(
        g, "out_of_contact_percent", env.map_out_of_contact_fraction * 100, "%",
        "time out of contact (%)",
    )  # fmt: skip
    _dataset(
        g, "rms_against_no_air_nm", env.map_rms_against_no_air_m * 1e9, "nm",
        "rms against the quasi-static trace without air (nm)",
    )  # fmt: skip
    _dataset(
        g, "rise_above_no_air_nm", env.map_rise_above_no_air_m * 1e9, "nm",
        "largest rise above the quasi-static trace without air (nm)",
    )  # fmt: skip
    _dataset(
        g, "deviation_nm", env.map_deviation_m * 1e9, "nm",
        "largest |deviation| from the quasi-static trace without air (nm)",
    )  # fmt: skip
    _dataset(
        g, "deviation_ratio", env.map_deviation_ratio, "",
        "deviation with air / deviation without air at the same speed",
    )  # fmt: skip
    for criterion, name in zip(env.criteria, allowed, strict=True):
        _dataset(
            g, name, env.map_allowed_by[criterion].astype(np.int8), "",
            f"{criterion}: {DESCRIPTIONS[criterion]} (1/0)",
        )  # fmt: skip
    _dataset(g, "pressure_pa", env.pressures_pa, "Pa", "effective pressure (Pa)")
    _dataset(g, "speed_m_per_s", env.map_speeds_m_per_s, "m/s", "scan speed (m/s)")


def _json_safe(value):
    return json.dumps(value, sort_keys=True)


def _write_curve(entry: h5py.Group, env: LeverEnvelope, comparison: list[dict]) -> None:
    g = entry.create_group(f"critical_speed_{env.lever}")
    summary = env.summary()
    window = summary["window_speedup_above_1_5_pa"]
    auxiliary = ["speedup"]
    for criterion in env.criteria:
        auxiliary += [f"critical_speed_{slug(criterion)}_m_per_s", f"speedup_{slug(criterion)}"]
    g.attrs.update(
        {
            "NX_class": "NXdata",
            "signal": "critical_speed_m_per_s",
            "auxiliary_signals": auxiliary,
            "axes": ["pressure_pa"],
            "pressure_pa_indices": 0,
            "cantilever": env.cantilever,
            "preset": env.preset,
            "criteria": ", ".join(env.criteria),
            "best_pressure_pa": np.nan
            if summary["best_pressure_pa"] is None
            else summary["best_pressure_pa"],
            "max_speedup": np.nan if summary["max_speedup"] is None else summary["max_speedup"],
            "window_speedup_above_1_5_pa": np.array(window if window else [np.nan, np.nan]),
            "speedups_are_lower_bounds": int(env.bounded),
            "comparison_json": _json_safe(comparison),
            "summary_json": _json_safe(summary),
        }
    )
    _dataset(g, "title", f"{env.cantilever} lever, {env.preset} preset: v_c(P)")
    _dataset(
        g, "critical_speed_m_per_s", env.critical_speeds_m_per_s, "m/s",
        "critical speed v_c, bounce-rms criterion (m/s)",
    )  # fmt: skip
    _dataset(g, "speedup", env.speedup, "", "speed-up v_c(P)/v_c(0), bounce-rms criterion")
    _dataset(
        g, "refused_speed_m_per_s",
        np.array([c.refused_m_per_s for c in env.critical]) if env.critical
        else np.full(env.pressures_pa.shape, np.nan),
        "m/s", "upper end of the bisection bracket (m/s)",
    )  # fmt: skip
    _dataset(
        g, "status", [c.status for c in env.critical] or ["not judged"] * env.pressures_pa.size
    )
    for criterion, curve in env.by_criterion.items():
        name = slug(criterion)
        _dataset(
            g, f"critical_speed_{name}_m_per_s", curve.critical_speeds_m_per_s, "m/s",
            f"critical speed v_c, {criterion} criterion (m/s)",
        )  # fmt: skip
        _dataset(g, f"speedup_{name}", curve.speedup, "", f"speed-up, {criterion} criterion")
        _dataset(g, f"status_{name}", [c.status for c in curve.critical])
    _dataset(g, "pressure_pa", env.pressures_pa, "Pa", "effective pressure (Pa)")


def _write_setpoint(entry: h5py.Group, env: LeverEnvelope) -> None:
    for variant, data in env.setpoint.items():
        g = entry.create_group(f"setpoint_{variant}_{env.lever}")
        names = [f"critical_speed_{slug(c)}_m_per_s" for c in env.criteria]
        g.attrs.update(
            {
                "NX_class": "NXdata",
                "signal": names[0],
                "auxiliary_signals": names[1:] + ["clamping_force_n"],
                "axes": ["pressure_pa"],
                "pressure_pa_indices": 0,
                "cantilever": env.cantilever,
                "preset": env.preset,
                "variant": variant,
            }
        )
        what = (
            "F2 = the contact force with air" if variant == "setpoint"
            else "F2 giving the contact force with air"
        )  # fmt: skip
        _dataset(g, "title", f"{env.cantilever} lever, {env.preset} preset: no air, {what}")
        for criterion, name in zip(env.criteria, names, strict=True):
            _dataset(
                g, name, np.array([c.speed_m_per_s for c in data[criterion]]), "m/s",
                f"v_c without air at the raised set point, {criterion} criterion (m/s)",
            )  # fmt: skip
        _dataset(g, "clamping_force_n", np.array(data["clamping_force_n"]), "N", "set-point F2 (N)")
        _dataset(g, "pressure_pa", np.array(data["pressure_pa"]), "Pa", "matched pressure (Pa)")


def _write_sensitivity(entry: h5py.Group, sensitivity: list[dict]) -> None:
    for lever in sensitivity:
        g = entry.create_group(f"sensitivity_{lever['cantilever']}")
        g.attrs.update({"NX_class": "NXcollection", "summary_json": _json_safe(lever)})
        _dataset(g, "pressure_pa", np.array(lever["pressure_pa"]), "Pa", "effective pressure")
        for criterion, found in lever["criteria"].items():
            for name, values in found["band"].items():
                unit = "m/s" if name.endswith("m_per_s") else ""
                _dataset(g, f"{slug(criterion)}_{name}", np.array(values), unit)


def write_results(
    path: Path,
    envelopes: list[LeverEnvelope],
    comparison: list[dict],
    table_text: str,
    measured: list[dict] | None = None,
    sensitivity: list[dict] | None = None,
) -> None:
    """Sort the rows, write every lever's map and curves, the set-point controls, the
    sensitivity and the comparison; mark complete."""
    store.sort_runs(path)
    with store.writing(path), h5py.File(path, "r+") as f:
        entry = f["entry"]
        for env in envelopes:
            rows = [
                r
                for r in comparison
                if (r["cantilever"], r["preset"]) == (env.cantilever, env.preset)
            ]
            _write_map(entry, env)
            _write_curve(entry, env, rows)
            _write_setpoint(entry, env)
        _write_sensitivity(entry, sensitivity or [])
        entry.attrs["default"] = f"critical_speed_{envelopes[0].lever}"
        comp = entry.create_group("comparison")
        comp.attrs["NX_class"] = "NXcollection"
        _dataset(comp, "table_md", table_text)
        _dataset(comp, "rows_json", json.dumps(comparison, sort_keys=True))
        if measured:
            _dataset(comp, "measured_json", json.dumps(measured, sort_keys=True))
        f.attrs["status"] = "complete"
        f.attrs["finished_at"] = utc_now_iso()


def read_measured(path: Path) -> list[dict]:
    """The measured critical speeds a `--measure` study stored beside its model ([] if none)."""
    with h5py.File(path, "r") as f:
        measured = f.get("entry/comparison/measured_json")
        return json.loads(_text(measured[()])) if measured is not None else []


def _text(value) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def read_curves(path: Path) -> dict[str, dict]:
    """lever name -> {cantilever, preset, pressure_pa, criteria: {name: {critical_speed_m_per_s,
    status}}}; a study file of format 1 holds the bounce-rms criterion only."""
    out = {}
    with h5py.File(path, "r") as f:
        for name, group in f["entry"].items():
            if not name.startswith("critical_speed_"):
                continue
            criteria = {}
            names = [c.strip() for c in _text(group.attrs.get("criteria", BOUNCE_RMS)).split(",")]
            for criterion in names:
                stem = slug(criterion)
                if f"critical_speed_{stem}_m_per_s" in group:
                    speeds = group[f"critical_speed_{stem}_m_per_s"][:]
                    statuses = group[f"status_{stem}"][:]
                else:  # format 1: the one criterion, under the plain names
                    speeds = group["critical_speed_m_per_s"][:]
                    statuses = group["status"][:]
                criteria[criterion] = {
                    "critical_speed_m_per_s": speeds,
                    "status": [_text(s) for s in statuses],
                }
            out[name.removeprefix("critical_speed_")] = {
                "cantilever": _text(group.attrs["cantilever"]),
                "preset": _text(group.attrs["preset"]),
                "pressure_pa": group["pressure_pa"][:],
                "criteria": criteria,
            }
    return out
