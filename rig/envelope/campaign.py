"""`rig envelope` as a function: create or resume the study file, run it, write the results.

    outcome = run_envelope(spec, Path("runs/envelope.h5"), workers=2)
    outcome.cases          # [{"cantilever", "preset", "pressure_pa", "critical_speed_m_per_s",
                           #   "speedup", ..., "criteria": {name: {...}}}, ...]
    outcome.as_json()      # what `rig envelope --json` prints (docs/envelope.md)

`executor="dask"` (default) starts a LocalCluster of `workers` processes on 127.0.0.1, or
connects to `scheduler`; `executor="serial"` runs every model run in this process (the bench's
baseline). The result does not depend on which: every run is a pure function of its task.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from rig.envelope import claims, nexus, store
from rig.envelope.analysis import LeverEnvelope, envelopes_of
from rig.envelope.executors import (
    DEFAULT_WORKER_WAIT_S,
    DaskExecutor,
    SerialExecutor,
    client_errors_unprinted,
    start_client,
    warm_kernel,
)
from rig.envelope.figure import plot_envelopes
from rig.envelope.progress import ProgressBar
from rig.envelope.sensitivity import analyse
from rig.envelope.spec import StudySpec
from rig.envelope.study import StudyRuns, run_study
from rig.errors import RunFailed, UsageError


@dataclass
class EnvelopeOutcome:
    path: Path
    png: Path | None
    run_uid: str
    envelopes: list[LeverEnvelope]
    comparison: list[dict]
    table: str
    wall_time_s: float
    model_runs: int
    measured: list[dict] = field(default_factory=list)
    sensitivity: list[dict] = field(default_factory=list)
    spec: StudySpec | None = None

    @property
    def cases(self) -> list[dict]:
        return [case for env in self.envelopes for case in env.as_cases()]

    def as_json(self) -> dict:
        return {
            "study_file": str(self.path),
            "figure": str(self.png) if self.png else None,
            "run_uid": self.run_uid,
            "criteria": list(self.spec.criteria) if self.spec else [],
            "cases": self.cases,
            "levers": [env.summary() for env in self.envelopes],
            "comparison": self.comparison,
            "measured": self.measured,
            "band": [
                {"cantilever": lv["cantilever"], "pressure_pa": lv["pressure_pa"],
                 **{c: v["band"] for c, v in lv["criteria"].items()}}
                for lv in self.sensitivity
            ],
            "sensitivity": self.sensitivity,
            "rig_levers": [lever.as_dict() for lever in self.spec.rig_levers] if self.spec else [],
            "model_runs": self.model_runs,
            "sensitivity_model_runs": sum(lv["model_runs"] for lv in self.sensitivity),
            "wall_time_s": self.wall_time_s,
        }  # fmt: skip


def _connect(workers: int | None, scheduler: str | None):
    try:
        return start_client(workers, scheduler)
    except (OSError, TimeoutError) as exc:
        where = f"the scheduler at {scheduler}" if scheduler else "a LocalCluster"
        raise RunFailed(f"cannot start or reach {where} ({exc})") from None


def png_path(path: Path) -> Path:
    return path.with_suffix(".png")


def run_envelope(
    spec: StudySpec | None,
    path: Path,
    *,
    resume: bool = False,
    executor: str = "dask",
    workers: int | None = None,
    scheduler: str | None = None,
    worker_wait_s: float = DEFAULT_WORKER_WAIT_S,
    progress: bool = True,
    stop_after: int | None = None,
    figure: bool = True,
    measure: Callable[[list[LeverEnvelope]], list[dict]] | None = None,
) -> EnvelopeOutcome | None:
    """Run the study into `path` (new, or continued with `resume`). None if stopped early.

    `measure(envelopes)`, if given, runs after the model study and returns the measured
    critical speeds (rig.envelope.measure) that go beside the modelled ones. Resuming a
    study that is complete already runs nothing and gives its results.
    """
    started = time.perf_counter()
    if resume:  # checked before any cluster starts
        spec, run_uid, status = store.open_for_resume(path, spec)
        if status == "complete":
            _say(f"rig: {path} is a complete study already: its results, nothing run")
            done = stored_runs(path)
            envelopes = envelopes_of(spec, done.runs)
            measured = nexus.read_measured(path)
            png = _new_png(path) if figure else None
            outcome = _outcome(spec, path, run_uid, started, envelopes, done, measured, png)
            if png is not None:  # its figure, drawn again only where there is none
                plot_envelopes(envelopes, png, spec.settings, measured, outcome.sensitivity)
            return outcome
    elif path.exists() and path.stat().st_size > 0:  # (an empty file is our claim on the name)
        raise UsageError(f"{path} already exists; files are never overwritten (--resume?)")
    try:
        done, run_uid = _run(
            spec, path, resume, executor, workers, scheduler, worker_wait_s, progress, stop_after
        )
    except BaseException:
        if not resume and path.exists() and path.stat().st_size == 0:
            path.unlink()  # our claim on the name, and nothing in it: the name is free again
        raise
    if done is None:
        return None
    envelopes = envelopes_of(spec, done.runs)
    measured = measure(envelopes) if measure is not None else []
    png = _new_png(path) if figure else None
    outcome = _outcome(spec, path, run_uid, started, envelopes, done, measured, png)
    nexus.write_results(
        path, envelopes, outcome.comparison, outcome.table, measured, outcome.sensitivity
    )
    if png is not None:
        plot_envelopes(envelopes, png, spec.settings, measured, outcome.sensitivity)
    return outcome


def _new_png(path: Path) -> Path | None:
    """The study's figure beside it, or None where one is there already (never replaced)."""
    png = png_path(path)
    if png.exists():
        _say(f"rig: figure {png} exists, not overwritten")
        return None
    return png


def _say(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def _run(spec, path, resume, executor, workers, scheduler, worker_wait_s, progress, stop_after):
    """The executor up, the study file made (or opened), the study loop; (runs, run id)."""
    bar = ProgressBar("envelope") if progress else None
    client = cluster = None
    with client_errors_unprinted():
        try:
            warm_kernel()  # compile (or load) once here, so the workers find the cache warm
            if executor == "serial":
                jobs = SerialExecutor()
            else:
                client, cluster = _connect(workers, scheduler)
                client.run(warm_kernel)
                where = f"the scheduler at {scheduler}" if scheduler else "the LocalCluster"
                jobs = DaskExecutor(
                    client, worker_wait_s=worker_wait_s, say=_say if progress else None, where=where
                )
            # the file is made once the executor is up: a scheduler that cannot be reached
            # leaves nothing behind
            if resume:
                run_uid = store.open_for_resume(path, spec)[1]
            else:
                run_uid = store.create_study_file(path, spec)
            done = run_study(
                spec, path, jobs, progress=bar.update if bar else None, stop_after=stop_after
            )
        finally:
            if bar:
                bar.close()
            if client is not None:
                client.close()
            if cluster is not None:
                cluster.close()
    return done, run_uid


def stored_runs(path: Path) -> StudyRuns:
    """What a study file holds: its runs by key and its sensitivity samples."""
    runs = {figures.key: figures for _, figures in store.read_runs(path)}
    samples = sorted(store.read_samples(path), key=lambda r: (r.cantilever, r.index))
    return StudyRuns(runs, samples)


def _outcome(
    spec, path, run_uid, started, envelopes, done: StudyRuns, measured, png
) -> EnvelopeOutcome:
    sensitivity = analyse(spec, done.samples) if spec.sensitivity is not None else []
    comparison = [row for env in envelopes for row in claims.compare_all(env)]
    return EnvelopeOutcome(
        path, png, run_uid, envelopes, comparison, claims.format_table(comparison),
        time.perf_counter() - started, len(done.runs), measured, sensitivity, spec,
    )  # fmt: skip
