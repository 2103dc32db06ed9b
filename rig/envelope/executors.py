"""Where the model runs execute: serially in this process, or as dask.distributed tasks.

Both offer `submit_many(tasks, priority)` (coarse-map runs), `submit_bisection(key, search,
case, settings, priority)` (the rest of one case's bisection) and `next_done() -> (job keys,
figures)`; the study loop does not know which it has. The dask one sends pure functions of
their parameters to a LocalCluster or to an existing scheduler; higher priority runs first,
which the study uses to let bisections overtake the remaining coarse-map runs.

One model run takes about 17 ms and dask's own handling of a task (client, scheduler,
worker) about 10 ms of CPU on this 2-core machine, which alone held the parallel
efficiency at 38 % with one run per task. So the coarse map's runs go in chunks of
MAP_CHUNK (`run_models`), and each case's bisection, whose steps wait for each other
anyway, is one task (`run_bisection`: from the bracket the map gave to 2 %, about 6 runs).
Results are stored run by run as each task returns.
"""

from __future__ import annotations

import copy
import logging
from collections import deque

from rig.envelope.model_run import ModelTask, RunFigures, RunSettings, run_model
from rig.envelope.search import CriticalSpeedSearch
from rig.envelope.spec import Case

MAP_CHUNK = 10
"""Coarse-map runs per dask task: ~0.2 s of work, so dask's cost per task is ~5 %, and
still dozens of tasks to share among the workers."""


def run_models(tasks: list[ModelTask]) -> list[RunFigures]:
    """Several model runs in one task: the same figures `run_model` gives for each."""
    return [run_model(task) for task in tasks]


def run_bisection(
    search: CriticalSpeedSearch, case: Case, settings: RunSettings
) -> list[RunFigures]:
    """The rest of one case's search from the verdicts it has: every run it asks for.

    A pure function of its parameters: the search is deterministic, so the client, given
    these runs' verdicts, walks the same path and finds each run it needs among them.
    """
    search = copy.deepcopy(search)
    figures = []
    while (speed := search.next_speed()) is not None:
        result = run_model(case.task(speed, settings))
        search.record(speed, result.allowed)
        figures.append(result)
    return figures


class SerialExecutor:
    """Runs each job when it is asked for a result (one process, one core)."""

    def __init__(self) -> None:
        self._queue: deque = deque()

    def _put(self, job, priority: int) -> None:
        if priority > 0:
            self._queue.appendleft(job)
        else:
            self._queue.append(job)

    def submit_many(self, tasks: list[ModelTask], priority: int = 0) -> None:
        for task in tasks:
            self._put(([task.key], run_models, ([task],)), priority)

    def submit_bisection(
        self, key: str, search: CriticalSpeedSearch, case: Case, settings: RunSettings,
        priority: int = 0,
    ) -> None:  # fmt: skip
        # a snapshot, as dask's pickling makes one: the search goes on in the study loop
        self._put(([key], run_bisection, (copy.deepcopy(search), case, settings)), priority)

    def next_done(self) -> tuple[list[str], list[RunFigures]]:
        keys, function, arguments = self._queue.popleft()
        return keys, function(*arguments)

    def close(self) -> None:
        pass


def warm_kernel() -> bool:
    """Load (or compile) the model kernel in this process: run on every worker first."""
    from rig.envelope.model_run import RunSettings

    settings = RunSettings(transient_periods=0, evaluated_periods=1, samples_per_period=10)
    run_model(ModelTask("stiff", "tuned", 0.0, 1e-3, settings))
    return True


class DaskExecutor:
    """Tasks on a dask.distributed client (LocalCluster or `--scheduler` address)."""

    def __init__(self, client) -> None:
        from distributed import as_completed

        self._client = client
        self._completed = as_completed()
        self._jobs: dict[str, list[str]] = {}  # dask key -> the study's job keys

    def submit_bisection(
        self, key: str, search: CriticalSpeedSearch, case: Case, settings: RunSettings,
        priority: int = 0,
    ) -> None:  # fmt: skip
        future = self._client.submit(
            run_bisection, search, case, settings, key=f"envelope-{key}", priority=priority,
            pure=False,
        )  # fmt: skip
        self._jobs[future.key] = [key]
        self._completed.add(future)

    def submit_many(self, tasks: list[ModelTask], priority: int = 0) -> None:
        """Many tasks in one message to the scheduler (one submit each costs a round trip)."""
        if not tasks:
            return
        chunks = [tasks[i : i + MAP_CHUNK] for i in range(0, len(tasks), MAP_CHUNK)]
        keys = [f"envelope-runs-{c[0].key}-{len(c)}" for c in chunks]
        futures = self._client.map(run_models, chunks, key=keys, priority=priority, pure=False)
        for chunk, future in zip(chunks, futures, strict=True):
            self._jobs[future.key] = [task.key for task in chunk]
        self._completed.update(futures)

    def next_done(self) -> tuple[list[str], list[RunFigures]]:
        future = next(self._completed)
        keys = self._jobs.pop(future.key)
        figures = future.result()  # a task that raised re-raises here, with its message
        future.release()
        return keys, figures

    def close(self) -> None:
        pass


LOCAL_WORKER_CONFIG = {
    # dask sets MALLOC_TRIM_THRESHOLD_ in its workers to hand memory back to the OS. Setting
    # it at all switches off glibc's adaptive mmap threshold, so every model run's arrays
    # are mmapped and unmapped afresh: page faults that cost the workers 25 % more CPU.
    "distributed.nanny.pre-spawn-environ": {
        "OMP_NUM_THREADS": 1,
        "MKL_NUM_THREADS": 1,
        "OPENBLAS_NUM_THREADS": 1,
    },
    # The statistical profiler samples the worker's stack every 10 ms: no one reads it here.
    "distributed.worker.profile.enabled": False,
}
"""Settings for the workers of our own LocalCluster (a user's scheduler keeps its own)."""


def start_client(workers: int | None, scheduler: str | None):
    """A dask client: on an existing scheduler, or on a new LocalCluster of `workers`
    single-threaded worker processes (the kernel holds the GIL: processes, not threads)."""
    import dask
    from distributed import Client, LocalCluster

    if scheduler:
        return Client(scheduler, timeout="10s"), None
    with dask.config.set(LOCAL_WORKER_CONFIG):
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            host="127.0.0.1",
            silence_logs=logging.ERROR,  # shutdown chatter is not the user's business
        )
    return Client(cluster), cluster
