"""Benchmark: the whole `rig sweep` process as a user waits for it.

    python bench/bench_cli_sweep.py [--repeat N] [-- extra rig sweep options]

Runs `python -m rig sweep --json` (the default 48.5 s simulated sweep, its run file and
its plot) in a fresh process N times and prints, for each and for the best, the simulated
seconds per wall second of the whole process: interpreter start, imports, the unit
registry, the loop, the run file and the first PNG. Goal (issue 11): at least 25x real
time. The machine's load moves the wall-time numbers; the best of N is the comparable
one, and the CPU seconds of the process (also printed) do not depend on the load.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
GOAL = 25.0


def one_run(extra: list[str]) -> tuple[float, float, float]:
    """(simulated seconds, wall seconds, CPU seconds) of one `rig sweep` process."""
    with tempfile.TemporaryDirectory() as folder:
        env = dict(os.environ, PYTHONPATH=str(REPO), MPLBACKEND="Agg")
        cpu_before = _children_cpu_s()
        started = time.perf_counter()
        done = subprocess.run(
            [sys.executable, "-m", "rig", "sweep", "--json", "--out", folder, *extra],
            capture_output=True,
            text=True,
            env=env,
            cwd=folder,
        )
        wall_s = time.perf_counter() - started
        cpu_s = _children_cpu_s() - cpu_before
    if done.returncode != 0:
        raise SystemExit(f"rig sweep failed ({done.returncode}): {done.stderr.strip()}")
    return json.loads(done.stdout)["simulated_time_s"], wall_s, cpu_s


def _children_cpu_s() -> float:
    """CPU time of finished child processes: what the sweep costs whatever the load."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("extra", nargs="*", help="options passed on to rig sweep")
    args = parser.parse_args()
    ratios = []
    for i in range(args.repeat):
        simulated_s, wall_s, cpu_s = one_run(args.extra)
        ratios.append(simulated_s / wall_s)
        print(
            f"run {i + 1}: {simulated_s:.1f} s simulated in {wall_s:.2f} s wall "
            f"({cpu_s:.2f} s CPU): {ratios[-1]:.1f}x real time "
            f"({simulated_s / cpu_s:.1f}x per CPU second)"
        )
    best = max(ratios)
    verdict = "meets" if best >= GOAL else "misses"
    print(f"best {best:.1f}x real time (whole process); {verdict} the {GOAL:g}x goal")


if __name__ == "__main__":
    main()
