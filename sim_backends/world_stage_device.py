"""The simulated Nano-M350 as a `Stage` device on the world's sample clock.

The in-process counterpart of the Madlib driver for scans: its moves and lines are
scheduled on the world's clock, which only the DAQ advances, so a scan's stage, tip and
acquisition share one time base exactly as hardware-timed waveforms do on a real rig.
Because of that, nothing here can block: `move_to(wait=True)` is refused while the clock
belongs to the DAQ; callers command with `wait=False` and step the acquisition until
`position_um()` says the stage arrived. A line accepts any speed the simulated stage can
follow (the issue: the simulated rig accepts the whole range); ranges are enforced.
"""

from __future__ import annotations

import math

import numpy as np

from drivers.errors import DeviceError, LimitError
from drivers.interfaces import LineScanPlan, LineScanResult
from sim_backends.world import STAGE_MONITOR_FULL_SCALE_V, SimWorld

WAVEFORM_POINT_PERIOD_S = 1.0 / 6000.0
"""The fastest Madlib waveform point rate (1/6 ms): how finely the line is described."""


class WorldStageDevice:
    def __init__(self, world: SimWorld, *, park_z_um: float = 0.0) -> None:
        self.world = world
        self.park_z_um = park_z_um
        self._line: LineScanPlan | None = None
        self._line_started_s = 0.0
        self._closed = False

    @property
    def axis_ranges_um(self) -> dict[str, float]:
        return dict(self.world.params.stage.ranges_um)

    def _require_open(self) -> None:
        if self._closed:
            raise DeviceError("simulated Nano-M350: used after close")

    def position_um(self) -> dict[str, float]:
        self._require_open()
        return {name: axis.position_um for name, axis in self.world.stage.axes.items()}

    def _check(self, axis: str, target_um: float) -> None:
        ranges = self.axis_ranges_um
        if axis not in ranges:
            raise LimitError(f"simulated Nano-M350: no axis {axis!r}; it has {sorted(ranges)}")
        if not (math.isfinite(target_um) and 0.0 <= target_um <= ranges[axis]):
            raise LimitError(
                f"simulated Nano-M350: {axis} target {target_um!r} µm is outside the range "
                f"0..{ranges[axis]:g} µm"
            )

    def move_to(self, *, wait: bool = True, **position_um: float) -> None:
        self._require_open()
        for axis, target in position_um.items():
            self._check(axis, target)
        if wait:
            raise DeviceError(
                "simulated Nano-M350: a waiting move would stop the sample clock; move with "
                "wait=False and step the acquisition until the stage has arrived"
            )
        for axis, target in position_um.items():
            self.world.command_stage(axis, float(target))

    def plan_line_scan(
        self, axis: str, start_um: float, stop_um: float, speed_um_s: float
    ) -> LineScanPlan:
        self._require_open()
        self._check(axis, start_um)
        self._check(axis, stop_um)
        if not (math.isfinite(speed_um_s) and speed_um_s > 0):
            raise LimitError(f"simulated Nano-M350: speed {speed_um_s!r} µm/s must be > 0")
        if start_um == stop_um:
            raise LimitError("simulated Nano-M350: a line needs different start and stop")
        duration_s = abs(stop_um - start_um) / speed_um_s
        points = max(2, math.ceil(duration_s / WAVEFORM_POINT_PERIOD_S))
        return LineScanPlan(axis, start_um, stop_um, speed_um_s, points, duration_s / points)

    def start_line_scan(
        self, axis: str, start_um: float, stop_um: float, speed_um_s: float
    ) -> LineScanPlan:
        plan = self.plan_line_scan(axis, start_um, stop_um, speed_um_s)
        self._line = plan
        self._line_started_s = self.world.time_s
        self.world.ramp_stage(axis, start_um, stop_um, speed_um_s)
        return plan

    def wait_line_scan(self) -> LineScanResult:
        if self._line is None:
            raise DeviceError("simulated Nano-M350: no line scan was started")
        plan, self._line = self._line, None
        if self.world.time_s < self._line_started_s + plan.duration_s:
            raise DeviceError(
                "simulated Nano-M350: the line is still running on the sample clock; "
                "acquire until it has ended"
            )
        commanded = np.linspace(plan.start_um, plan.stop_um, plan.points)
        return LineScanResult(plan, commanded, commanded.copy(), plan.point_period_s)

    def line_scan(self, axis: str, start_um: float, stop_um: float, speed_um_s: float):
        raise DeviceError(
            "simulated Nano-M350: a blocking line would stop the sample clock; use "
            "start_line_scan and acquire for its duration"
        )

    def park(self) -> None:
        if self._closed:
            return
        ranges = self.axis_ranges_um
        self.world.command_stage("z", self.park_z_um)
        self.world.command_stage("x", ranges["x"] / 2)
        self.world.command_stage("y", ranges["y"] / 2)

    def describe(self) -> dict[str, object]:
        return {
            "product": "simulated Nano-M350 (world-clocked)",
            "axis_ranges_um": self.axis_ranges_um,
            "monitor_full_scale_v": STAGE_MONITOR_FULL_SCALE_V,
        }

    def close(self) -> None:
        self._closed = True
