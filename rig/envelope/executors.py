"""Where the model runs execute: serially in this process, or as dask.distributed tasks.

Both offer `submit(task, priority)` and `next_done() -> (task, figures)`; the study loop does
not know which it has. The dask one sends `run_model(task)` (a pure function of its
parameters) to a LocalCluster or to an existing scheduler; higher priority runs first, which
the study uses to let bisection steps overtake the remaining coarse-map runs.

The coarse map's runs go to dask in chunks (`run_models`, a pure function of its list of
tasks): one model run takes about 17 ms and dask's own handling of a task (client,
scheduler, worker) about 10 ms of CPU on this 2-core machine, which alone held the
parallel efficiency at 38 %. A chunk of MAP_CHUNK runs pays that once. Results still
arrive, and are stored, run by run. Bisection steps, each waiting for the last, go one by one.
"""

from __future__ import annotations

import logging
from collections import deque

from rig.envelope.model_run import ModelTask, RunFigures, run_model

MAP_CHUNK = 10
"""Coarse-map runs per dask task: ~0.2 s of work, so dask's cost per task is ~5 %, and
still dozens of tasks to share among the workers."""


def run_models(tasks: list[ModelTask]) -> list[RunFigures]:
    """Several model runs in one task: the same figures `run_model` gives for each."""
    return [run_model(task) for task in tasks]


class SerialExecutor:
    """Runs each task when it is asked for its result (one process, one core)."""

    def __init__(self) -> None:
        self._queue: deque[ModelTask] = deque()

    def submit(self, task: ModelTask, priority: int = 0) -> None:
        if priority > 0:
            self._queue.appendleft(task)
        else:
            self._queue.append(task)

    def submit_many(self, tasks: list[ModelTask], priority: int = 0) -> None:
        for task in tasks:
            self.submit(task, priority)

    def next_done(self) -> tuple[ModelTask, RunFigures]:
        task = self._queue.popleft()
        return task, run_model(task)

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
        self._tasks: dict[str, list[ModelTask]] = {}
        self._ready: deque[tuple[ModelTask, RunFigures]] = deque()

    def submit(self, task: ModelTask, priority: int = 0) -> None:
        key = f"envelope-run-{task.key}"
        future = self._client.submit(run_models, [task], key=key, priority=priority, pure=False)
        self._tasks[future.key] = [task]
        self._completed.add(future)

    def submit_many(self, tasks: list[ModelTask], priority: int = 0) -> None:
        """Many tasks in one message to the scheduler (one submit each costs a round trip)."""
        if not tasks:
            return
        chunks = [tasks[i : i + MAP_CHUNK] for i in range(0, len(tasks), MAP_CHUNK)]
        keys = [f"envelope-runs-{c[0].key}-{len(c)}" for c in chunks]
        futures = self._client.map(run_models, chunks, key=keys, priority=priority, pure=False)
        for chunk, future in zip(chunks, futures, strict=True):
            self._tasks[future.key] = chunk
        self._completed.update(futures)

    def next_done(self) -> tuple[ModelTask, RunFigures]:
        if not self._ready:
            future = next(self._completed)
            tasks = self._tasks.pop(future.key)
            figures = future.result()  # a task that raised re-raises here, with its message
            future.release()
            self._ready.extend(zip(tasks, figures, strict=True))
        return self._ready.popleft()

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
