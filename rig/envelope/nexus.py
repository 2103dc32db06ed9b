"""The study's results in its file: NXdata maps and v_c(P) curves, the comparison, status.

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
    g.attrs.update(
        {
            "NX_class": "NXdata",
            "signal": "rms_height_error_nm",
            "auxiliary_signals": ["bounce_nm", "out_of_contact_percent", "allowed"],
            "axes": ["pressure_pa", "speed_m_per_s"],
            "pressure_pa_indices": 0,
            "speed_m_per_s_indices": 1,
            "cantilever": env.cantilever,
            "preset": env.preset,
        }
    )
    _dataset(g, "title", f"{env.cantilever} lever, {env.preset} preset: coarse map")
    _dataset(
        g, "rms_height_error_nm", env.map_rms_height_error_m * 1e9, "nm",
        "rms height error against the quasi-static trace (nm)",
    )  # fmt: skip
    _dataset(g, "bounce_nm", env.map_bounce_m * 1e9, "nm", "largest tip-surface gap (nm)")
    _dataset(
        g, "out_of_contact_percent", env.map_out_of_contact_fraction * 100, "%",
        "time out of contact (%)",
    )  # fmt: skip
    _dataset(g, "allowed", env.map_allowed.astype(np.int8), "", "both criteria met (1/0)")
    _dataset(g, "pressure_pa", env.pressures_pa, "Pa", "effective pressure (Pa)")
    _dataset(g, "speed_m_per_s", env.map_speeds_m_per_s, "m/s", "scan speed (m/s)")


def _write_curve(entry: h5py.Group, env: LeverEnvelope, comparison: dict) -> None:
    g = entry.create_group(f"critical_speed_{env.lever}")
    summary = env.summary()
    window = summary["window_speedup_above_1_5_pa"]
    g.attrs.update(
        {
            "NX_class": "NXdata",
            "signal": "critical_speed_m_per_s",
            "auxiliary_signals": ["speedup"],
            "axes": ["pressure_pa"],
            "pressure_pa_indices": 0,
            "cantilever": env.cantilever,
            "preset": env.preset,
            "best_pressure_pa": np.nan
            if summary["best_pressure_pa"] is None
            else summary["best_pressure_pa"],
            "max_speedup": np.nan if summary["max_speedup"] is None else summary["max_speedup"],
            "window_speedup_above_1_5_pa": np.array(window if window else [np.nan, np.nan]),
            "speedups_are_lower_bounds": int(env.bounded),
            "comparison_json": json.dumps(comparison, sort_keys=True),
        }
    )
    _dataset(g, "title", f"{env.cantilever} lever, {env.preset} preset: v_c(P)")
    _dataset(
        g, "critical_speed_m_per_s", env.critical_speeds_m_per_s, "m/s",
        "critical speed v_c (m/s)",
    )  # fmt: skip
    _dataset(g, "speedup", env.speedup, "", "speed-up v_c(P)/v_c(0)")
    _dataset(
        g, "refused_speed_m_per_s", np.array([c.refused_m_per_s for c in env.critical]), "m/s",
        "upper end of the bisection bracket (m/s)",
    )  # fmt: skip
    _dataset(g, "status", [c.status for c in env.critical])
    _dataset(g, "pressure_pa", env.pressures_pa, "Pa", "effective pressure (Pa)")


def write_results(
    path: Path,
    envelopes: list[LeverEnvelope],
    comparison: list[dict],
    table_text: str,
    measured: list[dict] | None = None,
) -> None:
    """Sort the rows, write every lever's map and curve and the comparison; mark complete."""
    store.sort_runs(path)
    with h5py.File(path, "r+") as f:
        entry = f["entry"]
        for env, row in zip(envelopes, comparison, strict=True):
            _write_map(entry, env)
            _write_curve(entry, env, row)
        entry.attrs["default"] = f"critical_speed_{envelopes[0].lever}"
        comp = entry.create_group("comparison")
        comp.attrs["NX_class"] = "NXcollection"
        _dataset(comp, "table_md", table_text)
        _dataset(comp, "rows_json", json.dumps(comparison, sort_keys=True))
        if measured:
            _dataset(comp, "measured_json", json.dumps(measured, sort_keys=True))
        f.attrs["status"] = "complete"
        f.attrs["finished_at"] = utc_now_iso()


def read_curves(path: Path) -> dict[str, dict]:
    """lever name -> {cantilever, preset, pressure_pa, critical_speed_m_per_s, status}."""
    out = {}
    with h5py.File(path, "r") as f:
        for name, group in f["entry"].items():
            if not name.startswith("critical_speed_"):
                continue
            out[name.removeprefix("critical_speed_")] = {
                "cantilever": str(group.attrs["cantilever"]),
                "preset": str(group.attrs["preset"]),
                "pressure_pa": group["pressure_pa"][:],
                "critical_speed_m_per_s": group["critical_speed_m_per_s"][:],
                "status": [s.decode() if isinstance(s, bytes) else s for s in group["status"][:]],
            }
    return out
