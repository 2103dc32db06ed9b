"""`rig envelope --measure`: the critical speed measured on the rig by a ladder of real scans.

For each pressure, grating scans (rig.scan_run.run_scan, the ordinary scan with its run
file) go up a ladder of speeds; the signal-based contact-loss detector (rig/analysis/
contact.py) judges each scan's first line. The detector has false alarms (its threshold is
set for 1 % per pass from the noise; on the simulated rig it flags a lone sample now and
then), so one flagged rung followed by a kept one is an isolated loss, recorded but not the
end: the ladder stops at two lost rungs in a row, and the measured critical speed is the
fastest kept rung below them. On the simulated rig the
tip is the dynamic model under the world's preset (tuned), so the modelled v_c of that preset
is what it is shown beside.

The two criteria are not the same: the detector flags any flight it can see in the samples
(200 kS/s: a flight shorter than ~5 us is invisible), the model's criterion is the bounce and
rms error against the tolerance. Agreement within one rung is the check, and it is reported,
not assumed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from rig.config import RigConfig
from rig.parameters import parse_all
from rig.protocols import grating_scan


def measure_ladder(
    config: RigConfig,
    cantilever: str,
    pressures_pa: tuple[float, ...],
    speeds_m_per_s: np.ndarray,
    out_dir: Path,
    *,
    seed: int | None = None,
    calibration_dir: Path | None = None,
    progress: Callable[[str], None] | None = None,
) -> list[dict]:
    """One entry per pressure: the rungs scanned and the measured critical speed."""
    from rig.scan_run import run_scan

    out_dir.mkdir(parents=True, exist_ok=True)
    results = []
    for pressure in pressures_pa:
        rungs = []
        for speed in speeds_m_per_s:
            values = parse_all(
                grating_scan.PARAMETERS,
                {"speed": f"{speed * 1e6:.9g}um/s", "pressure": f"{pressure:g}Pa"},
            )
            outcome = run_scan(
                config, values, out_dir, cantilever=cantilever, seed=seed,
                calibration_dir=calibration_dir,
            )  # fmt: skip
            line = {}
            if outcome.result is not None:
                line = outcome.result.analysis["passes"][0].get("first_line", {})
            lost = bool(line.get("contact_lost", True)) or outcome.status != "complete"
            rungs.append(
                {
                    "speed_m_per_s": float(speed),
                    "contact_lost": lost,
                    "run_file": str(outcome.path),
                    "run_uid": outcome.run_uid,
                    "status": outcome.status,
                    "detected_out_of_contact_us": line.get("time_out_of_contact_us"),
                }
            )
            if progress is not None:
                progress(
                    f"measure: {cantilever} lever, {pressure:g} Pa, {speed * 1e3:.4g} mm/s: "
                    f"contact {'LOST' if lost else 'kept'}"
                )
            if len(rungs) >= 2 and rungs[-1]["contact_lost"] and rungs[-2]["contact_lost"]:
                break
        losses = [r["contact_lost"] for r in rungs]
        end = next((i for i in range(len(losses) - 1) if losses[i] and losses[i + 1]), None)
        if end is None and losses and losses[-1]:
            end = len(losses) - 1  # the last rung lost, with nothing above it to confirm
        below = rungs if end is None else rungs[:end]
        kept = [r["speed_m_per_s"] for r in below if not r["contact_lost"]]
        results.append(
            {
                "cantilever": cantilever,
                "pressure_pa": float(pressure),
                "measured_critical_speed_m_per_s": kept[-1] if kept else None,
                "first_lost_m_per_s": None if end is None else rungs[end]["speed_m_per_s"],
                "isolated_losses_m_per_s": [r["speed_m_per_s"] for r in below if r["contact_lost"]],
                "rungs": rungs,
            }
        )
    return results


def beside_model(measured: list[dict], envelopes, preset: str, ladder: np.ndarray) -> list[dict]:
    """Each measured entry with the modelled v_c (same lever, preset, pressure) and whether
    the two agree within one ladder step (ratio of neighbouring rungs)."""
    step = float(ladder[1] / ladder[0])
    out = []
    for m in measured:
        env = next(e for e in envelopes if (e.cantilever, e.preset) == (m["cantilever"], preset))
        i = int(np.argmin(np.abs(env.pressures_pa - m["pressure_pa"])))
        model = float(env.critical_speeds_m_per_s[i])
        meas = m["measured_critical_speed_m_per_s"]
        if meas is None or not math.isfinite(model):
            agree = False
        else:
            agree = abs(math.log(meas / model)) <= math.log(step) * (1 + 1e-9)
        out.append(
            {
                **m,
                "preset": preset,
                "modelled_critical_speed_m_per_s": model if math.isfinite(model) else None,
                "ladder_step": step,
                "agree_within_one_step": agree,
            }
        )
    return out


def format_measured(rows: list[dict]) -> str:
    lines = ["| lever | preset | pressure | measured v_c | modelled v_c | within one rung |"]
    lines.append("|---|---|---|---|---|---|")
    for r in rows:
        meas = r["measured_critical_speed_m_per_s"]
        model = r["modelled_critical_speed_m_per_s"]
        lines.append(
            f"| {r['cantilever']} | {r['preset']} | {r['pressure_pa']:g} Pa | "
            f"{'below the ladder' if meas is None else f'{meas * 1e3:.4g} mm/s'} | "
            f"{'—' if model is None else f'{model * 1e3:.4g} mm/s'} | "
            f"{'yes' if r['agree_within_one_step'] else 'no'} |"
        )
    return "\n".join(lines)
