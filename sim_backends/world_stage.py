"""The Nano-M350 inside the simulated world: closed-loop axes on the DAQ sample clock.

Each axis follows its set-point as a first-order closed loop (time constant from
sim_backends.sim_stage's parameters: no vendor bandwidth figure is known), with the
waveform's velocity fed forward so a constant-speed line is followed without lag (an
idealisation: the real stage's tracking at high speed is not known). A set-point is either
held or ramped at constant speed (a hardware-timed line); commands take effect at the
sample the world has reached when they are given. Exact per sample, so the result
does not depend on how the clock is cut into blocks.

The stage's own sensor is what its loop regulates, so the sensor reads the set-point
after settling; the *true* travel differs by `true_scale` per axis (the linear coefficient
the stage calibration measures against a grating of known pitch).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def _default_ranges_um() -> dict[str, float]:
    return {"x": 50.0, "y": 50.0, "z": 20.0}  # the paper: XY 50 µm, Z 20 µm


def _default_scales() -> dict[str, float]:
    return {"x": 1.004, "y": 0.997, "z": 1.0}


@dataclass(frozen=True)
class WorldStageParameters:
    ranges_um: dict[str, float] = field(default_factory=_default_ranges_um)
    time_constant_s: float = 0.5e-3
    """Closed-loop response (assumed, as sim_backends.sim_stage)."""
    true_scale: dict[str, float] = field(default_factory=_default_scales)
    """True travel / sensor travel per axis: +0.4 % in X, -0.3 % in Y (to be calibrated)."""
    sensor_noise_um: float = 1e-4
    """0.1 nm rms: the paper's XY resolution."""


class _Axis:
    def __init__(self, range_um: float, tau_s: float, dt_s: float) -> None:
        self.range_um = range_um
        self.tau_s = tau_s
        self.dt_s = dt_s
        self.position_um = 0.0
        # the set-point as u(t) = u0 + rate * (t - t0), until t_end, then held at u_end
        self.u0_um = 0.0
        self.rate_um_per_s = 0.0
        self.t0_s = 0.0
        self.t_end_s = 0.0
        self.u_end_um = 0.0

    def hold(self, target_um: float, now_s: float) -> None:
        self.u0_um = self.u_end_um = target_um
        self.rate_um_per_s = 0.0
        self.t0_s = self.t_end_s = now_s

    def ramp(self, start_um: float, stop_um: float, speed_um_s: float, now_s: float) -> float:
        duration_s = abs(stop_um - start_um) / speed_um_s
        self.u0_um = start_um
        self.rate_um_per_s = np.sign(stop_um - start_um) * speed_um_s
        self.t0_s = now_s
        self.t_end_s = now_s + duration_s
        self.u_end_um = stop_um
        return duration_s

    def settled(self, t_s: float) -> bool:
        """Holding, and within a femtometre of the set-point: nothing left to compute."""
        return t_s >= self.t_end_s and abs(self.position_um - self.u_end_um) < 1e-9

    def advance(self, t_start_s: float, n: int, out_um: np.ndarray) -> None:
        """Positions at t_start + (k+1) dt, k < n, following the first-order loop."""
        if self.settled(t_start_s):
            out_um.fill(self.position_um)
            return
        times = t_start_s + self.dt_s * np.arange(1, n + 1)
        x0, t_prev = self.position_um, t_start_s
        # split at the ramp's end, where the set-point's slope changes
        pieces = [(0, n)]
        if t_start_s < self.t_end_s < times[-1]:
            k = int(np.searchsorted(times, self.t_end_s))
            pieces = [(0, k), (k, n)] if 0 < k < n else [(0, n)]
        for a, b in pieces:
            if a == b:
                continue
            t = times[a:b]
            mid = 0.5 * (t[0] + t[-1])
            ramping = self.t0_s <= mid < self.t_end_s
            slope = self.rate_um_per_s if ramping else 0.0
            u_prev = self.u0_um + self.rate_um_per_s * (
                min(max(t_prev, self.t0_s), self.t_end_s) - self.t0_s
            )
            # x' = (u - x)/tau + u' (the controller feeds the waveform's velocity forward,
            # so a ramp is followed without lag and only set-point jumps relax with tau):
            # with u = u_prev + slope (t - t_prev) the error decays as exp(-t/tau)
            elapsed = t - t_prev
            decay = np.exp(-elapsed / self.tau_s)
            out_um[a:b] = u_prev + slope * elapsed + (x0 - u_prev) * decay
            x0, t_prev = float(out_um[b - 1]), float(t[-1])
        self.position_um = x0


class WorldStage:
    def __init__(self, params: WorldStageParameters, sample_rate_hz: float) -> None:
        self.params = params
        dt = 1.0 / sample_rate_hz
        self.axes = {
            name: _Axis(r, params.time_constant_s, dt) for name, r in params.ranges_um.items()
        }

    def hold(self, axis: str, target_um: float, now_s: float) -> None:
        self.axes[axis].hold(target_um, now_s)

    def ramp(self, axis: str, start_um: float, stop_um: float, speed_um_s: float, now_s: float):
        return self.axes[axis].ramp(start_um, stop_um, speed_um_s, now_s)

    def advance(self, t_start_s: float, out_um: np.ndarray) -> None:
        """Sensor positions (rows x, y, z) for the next out_um.shape[1] samples."""
        n = out_um.shape[1]
        for row, name in enumerate(("x", "y", "z")):
            self.axes[name].advance(t_start_s, n, out_um[row])

    def true_m(self, axis: str, sensor_um: np.ndarray) -> np.ndarray:
        return sensor_um * (self.params.true_scale.get(axis, 1.0) * 1e-6)
