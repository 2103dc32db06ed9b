"""Benchmark: the window's frame rate during a real-time-paced sweep, and the loop's rate.

    python bench/bench_gui.py [--dwell 3s] [--stop 3kPa]

Opens the real window (Qt offscreen unless a display is set), starts a sweep paced to
the wall clock in the window's child process, and counts, over the run's regulating
part:
* frames: paints of the regulation plot that showed newly drawn data (each redraw
  counted once, when it reached the window's backing store), per second of wall time;
  goal (issue 10) >= 20, the window's timer allows at most 30;
* loop rate: the engine's block summaries per second of wall time (each stamped by the
  loop when it made the block); the loop runs at 100 Hz, so 100 is what it should keep;
and the loop health the status bar shows (late blocks, largest period).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop", default="3kPa")
    parser.add_argument("--dwell", default="3s")
    args = parser.parse_args()
    if not os.environ.get("DISPLAY"):
        os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

    from rig.gui.qt import QtWidgets
    from rig.gui.window import RigWindow

    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(["bench_gui"])
    with tempfile.TemporaryDirectory() as folder:
        window = RigWindow(runs_dir=folder, pace="realtime")
        window.show()
        window.panel.select("pressure-sweep")
        window.panel.form.set_value("start", "1kPa")
        window.panel.form.set_value("stop", args.stop)
        window.panel.form.set_value("dwell", args.dwell)
        ended: list[str] = []
        window.run_ended.connect(ended.append)
        window.start_run()
        # measure from the first block on: the child's start-up is not the window's cost
        while window.data.trace.size == 0 and not ended:
            app.processEvents()
            time.sleep(0.002)
        frames0, wall0, blocks0 = (
            window.frame_counter.frames,
            time.monotonic(),
            window.data.trace.size,
        )
        while not ended:
            app.processEvents()
            time.sleep(0.002)
        wall_s = time.monotonic() - wall0
        frames = window.frame_counter.frames - frames0
        block_wall = window.data.trace["wall_s"][blocks0:]
        loop_hz = (len(block_wall) - 1) / (block_wall[-1] - block_wall[0])
        health = window.data.health
        window.close()
    print(f"run: {ended[0]}, {wall_s:.1f} s of wall time measured")
    print(f"window: {frames / wall_s:.1f} frames/s (goal >= 20)")
    print(
        f"loop:   {loop_hz:.1f} blocks/s (100 Hz configured), {health.late_blocks} late, "
        f"largest period {health.largest_period_s * 1e3:.0f} ms"
    )
    return 0 if ended and ended[0] == "complete" else 1


if __name__ == "__main__":
    raise SystemExit(main())
