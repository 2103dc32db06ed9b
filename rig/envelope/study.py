"""The study loop: coarse-map runs and every case's bisection, fed to an executor.

All coarse-map runs are submitted at once (they are also the bracketing ladder of every
search). Each case's search then advances as its verdicts arrive: once it has bracketed the
critical speed, the rest of its bisection is submitted as one task with a higher priority,
so the bisections of all cases overlap with each other and with the rest of the map, and
the workers stay busy. Runs already in the file (`--resume`) are not submitted again: their
stored figures answer the searches (a bisection interrupted part-way restarts from the
last stored step).

Every finished run is appended to the study file when it arrives (at most `FLUSH_INTERVAL_S`
later, in one write with the others that arrived meanwhile).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

from rig.envelope import store
from rig.envelope.analysis import LeverEnvelope, envelopes, search_for
from rig.envelope.model_run import RunFigures
from rig.envelope.spec import Case, StudySpec, is_ladder_speed

FLUSH_INTERVAL_S = 1.0  # a write costs ~30 ms of the client: at most one a second
BISECTION_PRIORITY = 10


def run_study(
    spec: StudySpec,
    path: Path,
    executor,
    *,
    progress: Callable[[int, int], None] | None = None,
    stop_after: int | None = None,
) -> list[LeverEnvelope] | None:
    """Run (or continue) the study kept in `path`; the envelopes, or None if stopped early.

    `stop_after`: return after this many new runs were stored (tests of `--resume`).
    """
    done: dict[str, RunFigures] = {f.key: f for _, f in store.read_runs(path)}
    searches = {case: search_for(spec) for case in spec.cases()}
    in_flight: dict[str, Case] = {}
    pending: list[tuple[str, RunFigures]] = []
    stored_new = 0
    last_flush = time.perf_counter()

    def advance(case: Case) -> None:
        """Feed the case's search every verdict it has; submit its bisection once bracketed."""
        search = searches[case]
        while (speed := search.next_speed()) is not None:
            task = case.task(speed, spec.settings)
            if task.key in done:
                search.record(speed, done[task.key].allowed)
                continue
            if task.key in in_flight:
                return  # a coarse-map run still on its way
            key = f"bisection-{case.lever}-{case.pressure_pa:.6g}Pa"
            if key not in in_flight:
                in_flight[key] = case
                executor.submit_bisection(
                    key, search, case, spec.settings, BISECTION_PRIORITY
                )  # fmt: skip
            return

    map_tasks = []
    for case in spec.cases():
        for task in (case.task(float(v), spec.settings) for v in spec.ladder_m_per_s()):
            if task.key not in done:
                in_flight[task.key] = case
                map_tasks.append(task)
    executor.submit_many(map_tasks, 0)  # the whole coarse map in one go
    for case in spec.cases():
        advance(case)

    estimated = spec.estimated_tasks()  # once: it builds every map task
    ladder = spec.ladder_m_per_s()

    def report() -> None:
        if progress is not None:
            progress(len(done), max(estimated, len(done) + len(in_flight)))

    report()
    while in_flight:
        keys, results = executor.next_done()
        cases = {in_flight.pop(key) for key in keys}
        for figures in results:
            done[figures.key] = figures
            role = "map" if is_ladder_speed(ladder, figures.speed_m_per_s) else "bisection"
            pending.append((role, figures))
            stored_new += 1
        for case in cases:
            advance(case)
        now = time.perf_counter()
        stopping = stop_after is not None and stored_new >= stop_after
        if now - last_flush >= FLUSH_INTERVAL_S or not in_flight or stopping:
            store.append_runs(path, pending)
            pending.clear()
            last_flush = now
        report()
        if stopping:
            return None
    return envelopes(spec, done)
