"""Checks of the pump and line, and of the interlocks that switch the pump off.

Pure functions of a recorded pressure trace (kPa per sample, against sample-clock time)
and the times at which the procedure did something (pulse on, pulse off, a trip).

The line is a first-order lag (docs/simulated-world.md; any small volume behind a
restriction is): after the pump stops, p(t) = p0 exp(-t/tau) towards ambient. tau =
volume compliance x flow resistance, so a leak, a second way out, shortens it; a blocked
duct lengthens it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rig.selftest.verdict import Verdict, advice_for

BIN_S = 0.001
"""Pressure traces are averaged into 1 ms bins before timing or fitting: 100 samples at
100 kS/s, far below the line's tens of ms, and noise down by 10."""
DISCONNECTED_BELOW_KPA = 0.1
"""A rise smaller than this is no rise: 5 x the sensor's noise on a 50 ms mean."""
PUMP_OFF_FRACTION = 0.2
"""After an interlock, the pressure must fall below this fraction of where it was within
0.3 s: 5 time constants of a 60 ms line leave 0.7 %, of a 120 ms line 8 %."""
PUMP_OFF_WITHIN_S = 0.3
FIT_AFTER_STOP_S = 0.005
"""The decay is fitted from 5 ms after the stop: the tube's delay (2 ms on the simulated
rig) and the sensor's 1 ms response are past."""
DEVICE_FEED_INTERVAL_FRACTION = 0.25
"""The rig feeds a device watchdog at least every quarter of its timeout (rig/devices/builder.py:
the USB-6361's timer every quarter timeout of loop iterations, the PWM board on every
write), so once the writes stop it may expire from 3/4 of its timeout on."""
OVERPRESSURE_PEAK_MAX_FACTOR = 1.5
RAW_TRIP_EARLY_FRACTION = 0.1
"""The raw-signal overpressure backstop (rig/control/safety.py) judges Vout/Vs with the datasheet's
nominal sensitivity, not the calibration: on a sensor a few per cent more sensitive than
nominal it trips that much below the calibrated limit, which is what it is for."""
"""The peak may pass the lowered limit by the rise during one loop block plus the tube's
delay (12 ms on a 60 ms line rising through half its span: +20 %); 50 % is the band."""


@dataclass(frozen=True)
class LineBands:
    """From the config's [selftest] section."""

    time_constant_min_s: float
    time_constant_max_s: float
    rise_min_kpa: float
    rise_time_max_s: float


def binned(t_s: np.ndarray, p_kpa: np.ndarray, bin_s: float = BIN_S):
    """Mean of each whole bin: (bin centre times, mean pressures)."""
    dt = float(t_s[1] - t_s[0]) if t_s.size > 1 else bin_s
    per_bin = max(1, int(round(bin_s / dt)))
    n = (t_s.size // per_bin) * per_bin
    t = t_s[:n].reshape(-1, per_bin).mean(axis=1)
    p = p_kpa[:n].reshape(-1, per_bin).mean(axis=1)
    return t, p


def _window_mean(t_s, p_kpa, start_s, stop_s) -> float:
    inside = (t_s >= start_s) & (t_s < stop_s)
    return float(p_kpa[inside].mean()) if inside.any() else float("nan")


def pump_rise(
    t_s: np.ndarray, p_kpa: np.ndarray, on_s: float, off_s: float, bands: LineBands
) -> Verdict:
    """A duty pulse from `on_s` to `off_s` must raise the line by at least the band and
    reach 63 % of its rise within the rise-time band (one time constant plus the tube)."""
    baseline = _window_mean(t_s, p_kpa, t_s[0], on_s)
    plateau = _window_mean(t_s, p_kpa, off_s - 0.05, off_s)
    rise = plateau - baseline
    t, p = binned(t_s, p_kpa)
    after = (t >= on_s) & (t < off_s) & (p >= baseline + 0.632 * rise)
    t63 = float(t[after][0] - on_s) if rise > 0 and after.any() else float("nan")
    figures = {"rise_kpa": rise, "plateau_kpa": plateau, "baseline_kpa": baseline, "t63_s": t63}
    value = f"rise {rise:.2f} kPa (to {plateau:.2f} kPa), 63 % after {t63 * 1e3:.1f} ms"
    expected = f"rise >= {bands.rise_min_kpa:g} kPa, 63 % within {bands.rise_time_max_s * 1e3:g} ms"
    if rise < DISCONNECTED_BELOW_KPA:
        value = f"no rise: {rise:+.3f} kPa (baseline {baseline:.3f} kPa)"
        return Verdict(
            "pump-rise", "fail", value, expected, "pump-disconnected",
            advice_for("pump-disconnected"), figures,
        )  # fmt: skip
    if rise < bands.rise_min_kpa:
        advice = (
            "the pump answers but weakly: check its supply voltage, the stall duty in "
            "[compressor], and the tube from the pump for a large leak"
        )
        return Verdict("pump-rise", "fail", value, expected, "", advice, figures)
    if not t63 <= bands.rise_time_max_s:
        advice = "the line fills slowly: a kinked or long tube, or a larger volume than designed"
        return Verdict("pump-rise", "fail", value, expected, "", advice, figures)
    return Verdict("pump-rise", "pass", value, expected, figures=figures)


def fit_decay(t_s: np.ndarray, p_kpa: np.ndarray, start_s: float, stop_s: float):
    """Least-squares fit of p = A exp(-(t - start)/tau) + c on [start, stop): (A, tau, c)."""
    from scipy.optimize import curve_fit

    t, p = binned(t_s, p_kpa)
    inside = (t >= start_s) & (t < stop_s)
    t, p = t[inside] - start_s, p[inside]

    def model(x, a, tau, c):
        return a * np.exp(-x / tau) + c

    guess = (float(p[0] - p[-1]), 0.06, float(p[-1]))
    (a, tau, c), _ = curve_fit(model, t, p, p0=guess, bounds=((0, 1e-4, -5), (100, 10, 5)))
    return float(a), float(tau), float(c)


def line_decay(t_s: np.ndarray, p_kpa: np.ndarray, off_s: float, bands: LineBands) -> Verdict:
    """The pressure's time constant after the pump stops, against the config's band; the
    leak-down rate where the fit starts (A / tau, FIT_AFTER_STOP_S after the stop) is
    named with it."""
    start = off_s + FIT_AFTER_STOP_S
    stop = off_s + 5 * bands.time_constant_max_s
    expected = f"tau {bands.time_constant_min_s * 1e3:g}..{bands.time_constant_max_s * 1e3:g} ms"
    try:
        a, tau, c = fit_decay(t_s, p_kpa, start, stop)
    except (RuntimeError, ValueError) as exc:  # no convergence, or too little data
        advice = f"the decay after the stop could not be fitted ({exc}); see the trace"
        return Verdict("line-decay", "fail", "no fit", expected, "", advice)
    rate = a / tau
    figures = {"tau_s": tau, "decay_rate_kpa_per_s": rate, "residual_kpa": c}
    value = (
        f"tau {tau * 1e3:.1f} ms, falling {rate:.1f} kPa/s from {a:.2f} kPa "
        f"{FIT_AFTER_STOP_S * 1e3:g} ms after the stop"
    )
    if tau < bands.time_constant_min_s:
        return Verdict("line-decay", "fail", value, expected, "leak", advice_for("leak"), figures)
    if tau > bands.time_constant_max_s:
        advice = (
            "the line empties too slowly: the duct is blocked or narrower than 0.2 mm, or "
            "a valve is closed; clean the duct"
        )
        return Verdict("line-decay", "fail", value, expected, "", advice, figures)
    return Verdict("line-decay", "pass", value, expected, figures=figures)


def _pump_went_off(t_s, p_kpa, at_s: float, reference_kpa: float) -> tuple[float, bool]:
    after = _window_mean(t_s, p_kpa, at_s + PUMP_OFF_WITHIN_S - 0.05, at_s + PUMP_OFF_WITHIN_S)
    return after, after <= PUMP_OFF_FRACTION * reference_kpa


def overpressure_trip(
    t_s: np.ndarray,
    p_kpa: np.ndarray,
    limit_kpa: float,
    tripped_at_s: float | None,
    trip_message: str = "",
) -> Verdict:
    """The overpressure interlock, on a lowered limit: it must trip near the limit, and the
    pressure must then fall (the pump went off)."""
    peak = float(np.max(binned(t_s, p_kpa)[1]))
    expected = (
        f"trip at {limit_kpa:.2f} kPa, peak <= {OVERPRESSURE_PEAK_MAX_FACTOR * limit_kpa:.2f} "
        f"kPa, below {PUMP_OFF_FRACTION:.0%} of the peak {PUMP_OFF_WITHIN_S:g} s later"
    )
    figures = {"limit_kpa": limit_kpa, "peak_kpa": peak}
    if tripped_at_s is None:
        value = f"no trip; peak {peak:.2f} kPa"
        advice = (
            "the overpressure interlock did not trip: do not run sweeps until it does "
            "(report it: this is the rig's software, not the wiring)"
            if peak > limit_kpa
            else "the pump did not reach the lowered limit: see pump-rise"
        )
        return Verdict("overpressure-trip", "fail", value, expected, "", advice, figures)
    after, off = _pump_went_off(t_s, p_kpa, tripped_at_s, peak)
    figures.update({"tripped_at_s": tripped_at_s, "pressure_after_kpa": after})
    value = (
        f"tripped at t = {tripped_at_s:.3f} s, peak {peak:.2f} kPa, "
        f"{after:.2f} kPa {PUMP_OFF_WITHIN_S:g} s later"
    )
    raw_backstop = trip_message.startswith("overpressure") and "raw sensor signal" in trip_message
    early_ok = raw_backstop and peak >= (1 - RAW_TRIP_EARLY_FRACTION) * limit_kpa
    if peak < limit_kpa and not early_ok:
        advice = (
            "the loop tripped, but the trace never reached the lowered limit: the trip was "
            f"another safety rule, not overpressure ({trip_message or 'no message'})"
        )
        return Verdict("overpressure-trip", "fail", value, expected, "", advice, figures)
    if peak > OVERPRESSURE_PEAK_MAX_FACTOR * limit_kpa or not off:
        advice = (
            "the trip came late or the pump kept running after it: check that the PWM "
            "output really goes low on 'off' (the driver stage, the board's firmware)"
        )
        return Verdict("overpressure-trip", "fail", value, expected, "", advice, figures)
    return Verdict("overpressure-trip", "pass", value, expected, figures=figures)


def loop_watchdog(
    t_s: np.ndarray,
    p_kpa: np.ndarray,
    stall_at_s: float,
    expired: bool,
    stall_wall_s: float,
    timeout_s: float,
) -> Verdict:
    """The loop-stall watchdog: with the pump at a low duty the loop stops reading; within
    its timeout (wall time) the watchdog must switch the pump off, which the trace shows
    as the pressure falling once reading resumes (on hardware: while it was stalled)."""
    before = _window_mean(t_s, p_kpa, stall_at_s - 0.05, stall_at_s)
    after, off = _pump_went_off(t_s, p_kpa, stall_at_s, before)
    late_s = OVERPRESSURE_PEAK_MAX_FACTOR * timeout_s + 0.5
    expected = (
        f"trip within {timeout_s:g}..{late_s:g} s of wall time; pressure below "
        f"{PUMP_OFF_FRACTION:.0%} of {before:.2f} kPa {PUMP_OFF_WITHIN_S:g} s later"
    )
    figures = {
        "pressure_before_kpa": before,
        "pressure_after_kpa": after,
        "stall_wall_s": stall_wall_s,
        "timeout_s": timeout_s,
    }
    value = (
        f"{'tripped' if expired else 'no trip'} after {stall_wall_s:.2f} s stalled; "
        f"{before:.2f} kPa -> {after:.2f} kPa"
    )
    if before < DISCONNECTED_BELOW_KPA:
        advice = "the pump was not running before the stall, so nothing was shown: see pump-rise"
        return Verdict("loop-watchdog", "fail", value, expected, "", advice, figures)
    if not expired or not timeout_s <= stall_wall_s <= late_s or not off:
        advice = (
            "the loop watchdog did not switch the pump off in time: do not leave the rig "
            "unattended; report it (this is the rig's software)"
        )
        return Verdict("loop-watchdog", "fail", value, expected, "", advice, figures)
    return Verdict("loop-watchdog", "pass", value, expected, figures=figures)


def device_watchdog(
    t_s: np.ndarray, p_kpa: np.ndarray, silent_at_s: float, timeout_s: float, device: str
) -> Verdict:
    """The PWM device's own watchdog: from `silent_at_s` the host's writes stopped reaching
    it while the loop kept reading (and its own watchdog fed). The device must switch the
    pump off by itself after its timeout: the trace falls to half its level no sooner than
    the timeout and no later than the late bound (plus the line's half-life)."""
    before = _window_mean(t_s, p_kpa, silent_at_s - 0.05, silent_at_s)
    t, p = binned(t_s, p_kpa)
    early_s = (1.0 - DEVICE_FEED_INTERVAL_FRACTION) * timeout_s
    late_s = OVERPRESSURE_PEAK_MAX_FACTOR * timeout_s + 0.5
    fallen = (t > silent_at_s) & (p < 0.5 * before)
    fell_after_s = float(t[fallen][0] - silent_at_s) if fallen.any() else float("nan")
    expected = (
        f"pressure falls to half of {before:.2f} kPa between {early_s:g} s and "
        f"{late_s:g} s after the host's writes stop ({timeout_s:g} s timeout)"
    )
    figures = {
        "pressure_before_kpa": before,
        "fell_after_s": fell_after_s,
        "timeout_s": timeout_s,
    }
    value = (
        f"{device}: fell to half after {fell_after_s:.2f} s"
        if fallen.any()
        else f"{device}: still {float(p[-1]):.2f} kPa at the end"
    )
    if before < DISCONNECTED_BELOW_KPA:
        advice = "the pump was not running before the writes stopped: see pump-rise"
        return Verdict("device-watchdog", "fail", value, expected, "", advice, figures)
    if not early_s <= fell_after_s <= late_s:
        advice = (
            f"the {device}'s own watchdog did not stop the pump in time: check that it is "
            "armed (rig devices) and, for a counter output, that the DAQ supports expiration "
            "states; until then only the software watchdog protects"
        )
        return Verdict("device-watchdog", "fail", value, expected, "", advice, figures)
    return Verdict("device-watchdog", "pass", value, expected, figures=figures)
