"""The figure's set-point controls and band follow a criterion that has a v_c to compare."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from rig.envelope.criteria import BOUNCE_RMS, CONTACT_TIME, OFFSET_AWARE
from rig.envelope.figure import control_criterion


def _envelope(**speeds_m_per_s):
    curves = {
        name.replace("_", "-"): SimpleNamespace(critical_speeds_m_per_s=np.array(v))
        for name, v in speeds_m_per_s.items()
    }
    return SimpleNamespace(criteria=tuple(curves), by_criterion=curves)


def test_offset_aware_where_it_gives_a_speed_at_every_pressure():
    env = _envelope(
        bounce_rms=[3e-5, 3.4e-5], offset_aware=[2.9e-5, 3.1e-5], contact_time=[1e-5, 1.1e-5]
    )
    assert control_criterion(env) == OFFSET_AWARE


def test_the_first_that_resolves_every_pressure_where_offset_aware_refuses():
    # the soft tuned lever: offset-aware refuses every speed from 40 Pa on (nan, below range)
    env = _envelope(
        bounce_rms=[1.8e-4, 9.1e-4, 1.2e-3],
        offset_aware=[1.8e-4, 9.1e-4, np.nan],
        contact_time=[1.8e-4, 1e-3, 1.3e-3],
    )
    assert control_criterion(env) == BOUNCE_RMS
    env = _envelope(
        bounce_rms=[1e-4, np.nan], offset_aware=[1e-4, np.nan], contact_time=[1e-4, 2e-4]
    )
    assert control_criterion(env) == CONTACT_TIME


def test_offset_aware_still_when_none_resolves_every_pressure():
    env = _envelope(
        bounce_rms=[1e-4, np.nan], offset_aware=[np.nan, np.nan], contact_time=[np.nan, 1e-4]
    )
    assert control_criterion(env) == OFFSET_AWARE


def test_the_report_prints_a_censored_percentile_as_a_bound_not_a_speed():
    from rig.envelope.report import format_sensitivity

    # what analyse() gives where most samples fail at the slowest speed: the stand-in one
    # ladder step below 1 µm/s, which is not a critical speed anyone measured
    band = {
        "critical_speed_p5_m_per_s": [9e-6, 4.66e-7],
        "critical_speed_p50_m_per_s": [1.4e-4, 4.66e-7],
        "critical_speed_p95_m_per_s": [6.1e-4, 4.66e-7],
        "speedup_p5": [1.0, 0.00076],
        "speedup_p95": [1.0, 0.00076],
        "below_range_fraction": [0.0, 0.97],
    }
    lever = {
        "cantilever": "soft",
        "samples": 16,
        "points": 112,
        "model_runs": 100,
        "pressure_pa": [0.0, 60.0],
        "speed_range_m_per_s": [1e-6, 2.0],
        "ladder_step": 2.146,
        "criteria": {OFFSET_AWARE: {"band": band, "indices": {}}},
    }
    text = format_sensitivity([lever])
    (line,) = [row for row in text.splitlines() if "60 Pa" in row]
    assert "0.466" not in line
    assert line.split(": ", 1)[1].startswith(
        "< 1 µm/s .. < 1 µm/s (< 1 µm/s); < 0.00163x .. < 0.00163x"
    )
