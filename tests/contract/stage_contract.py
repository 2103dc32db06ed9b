"""The contract every Stage backend passes.

A backend's test module subclasses `StageContract` and provides a `stage` fixture: an
open stage at rest.
"""

import numpy as np
import pytest

from drivers.errors import LimitError
from drivers.interfaces import Stage

SCAN_SPEED_UM_S = 112.0  # the paper's scan speed


class StageContract:
    """What any Stage backend does. Needs a `stage` fixture: an open stage at rest."""

    def test_is_a_stage(self, stage):
        assert isinstance(stage, Stage)

    def test_ranges_and_position_cover_the_same_axes(self, stage):
        ranges = stage.axis_ranges_um
        assert set(ranges) == {"x", "y", "z"}
        assert all(r > 0 for r in ranges.values())
        assert set(stage.position_um()) == set(ranges)

    def test_move_settles_within_tolerance(self, stage):
        stage.move_to(x=12.5, y=37.25, z=3.0)
        here = stage.position_um()
        for axis, target in (("x", 12.5), ("y", 37.25), ("z", 3.0)):
            assert here[axis] == pytest.approx(target, abs=0.01)  # the driver's tolerance

    def test_move_outside_range_is_refused_and_nothing_moves(self, stage):
        stage.move_to(x=10.0, y=10.0)
        before = stage.position_um()
        top = stage.axis_ranges_um["y"]
        with pytest.raises(LimitError, match=r"y target .* outside the range 0\.\.50"):
            stage.move_to(x=20.0, y=top + 0.5)  # x is legal, but the move is one move
        assert stage.position_um()["x"] == pytest.approx(before["x"], abs=0.01)
        with pytest.raises(LimitError):
            stage.move_to(z=-0.1)
        with pytest.raises(LimitError):
            stage.move_to(x=float("nan"))

    def test_range_edges_are_reachable(self, stage):
        stage.move_to(x=0.0, y=stage.axis_ranges_um["y"])
        assert stage.position_um()["y"] == pytest.approx(stage.axis_ranges_um["y"], abs=0.01)

    def test_park_centres_xy_and_retracts_z(self, stage):
        stage.move_to(x=3.0, y=44.0, z=15.0)
        stage.park()
        here, ranges = stage.position_um(), stage.axis_ranges_um
        assert here["x"] == pytest.approx(ranges["x"] / 2, abs=0.01)
        assert here["y"] == pytest.approx(ranges["y"] / 2, abs=0.01)
        assert here["z"] == pytest.approx(0.0, abs=0.01)

    def test_line_scan_runs_at_the_commanded_speed(self, stage):
        result = stage.line_scan("x", 5.0, 45.0, SCAN_SPEED_UM_S)
        times = np.arange(result.measured_um.size) * result.measured_period_s
        # the middle of the line, away from the start transient (a few time constants)
        middle = (times > 0.02) & (times < result.plan.duration_s - 0.02)
        speed = np.polyfit(times[middle], result.measured_um[middle], 1)[0]
        assert speed == pytest.approx(SCAN_SPEED_UM_S, rel=0.005)
        assert result.measured_um[0] == pytest.approx(5.0, abs=0.05)

    def test_line_scan_outside_range_or_too_fast_is_refused(self, stage):
        with pytest.raises(LimitError, match="outside"):
            stage.plan_line_scan("y", 10.0, 60.0, SCAN_SPEED_UM_S)
        with pytest.raises(LimitError, match="too fast"):
            stage.plan_line_scan("x", 0.0, 50.0, 1.12e6)  # the paper's 1120 mm/s

    def test_describe_names_what_was_found(self, stage):
        found = stage.describe()
        for key in ("product", "serial", "firmware", "axis_ranges_um"):
            assert key in found
        assert found["axis_ranges_um"] == stage.axis_ranges_um

    def test_close_twice_is_harmless(self, stage):
        stage.close()
        stage.close()
