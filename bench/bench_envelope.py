"""Benchmark of `rig envelope` on dask.distributed (python bench/bench_envelope.py).

The same study twice: serially in this process (SerialExecutor: every model run here, one
after the other) and on a LocalCluster of 2 single-threaded worker processes (DaskExecutor).
Printed: both wall times of the study loop (cluster started and the kernel loaded on every
worker before the clock starts; start-up and shut-down are printed apart), the parallel
efficiency T_serial / (2 T_cluster) (goal >= 80 % on 2 cores), model runs per second, and
whether the two studies found the same critical speeds (they must: pure tasks).

The machine is shared: the load average is printed, and so are the CPU seconds the study
took (this process, plus the workers for the cluster), which other users' load does not
change. CPU efficiency = serial CPU / cluster CPU is the share of the cluster's CPU spent on
model runs rather than on scheduling and transport.

Options: --map-speeds N, --periods N (judged periods per run; longer runs amortise the
per-task overhead of the scheduler), --workers N.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rig.envelope import store  # noqa: E402
from rig.envelope.executors import (  # noqa: E402
    DaskExecutor,
    SerialExecutor,
    start_client,
    warm_kernel,
)
from rig.envelope.model_run import RunSettings  # noqa: E402
from rig.envelope.spec import StudySpec  # noqa: E402
from rig.envelope.study import run_study  # noqa: E402


def _study(map_speeds: int, periods: int) -> StudySpec:
    return StudySpec(
        cantilevers=("stiff", "soft"),
        presets=("paper", "tuned"),
        pressures_pa=(0.0, 10.0, 20.0, 40.0, 60.0, 100.0),
        speed_min_m_per_s=1e-6,
        speed_max_m_per_s=2.0,
        map_speeds=map_speeds,
        settings=RunSettings(evaluated_periods=periods),
    )


def _cpu_s(processes) -> float:
    return sum(sum(p.cpu_times()[:2]) for p in processes)


def _run(spec: StudySpec, folder: Path, name: str, executor, processes):
    """Wall time, CPU seconds of each process, runs and critical speeds of one study."""
    path = folder / f"{name}.h5"
    store.create_study_file(path, spec)
    cpu0 = [_cpu_s([p]) for p in processes]
    start = time.perf_counter()
    envelopes = run_study(spec, path, executor)
    wall = time.perf_counter() - start
    cpu = [_cpu_s([p]) - c for p, c in zip(processes, cpu0, strict=True)]
    runs = len(store.read_runs(path))
    return wall, cpu, runs, [c.speed_m_per_s for e in envelopes for c in e.critical]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--map-speeds", type=int, default=20)
    parser.add_argument("--periods", type=int, default=10)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    import psutil  # comes with distributed

    spec = _study(args.map_speeds, args.periods)
    warm_kernel()
    me = psutil.Process()
    load_start = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        t_serial, cpu_serial, runs, serial_vc = _run(spec, folder, "serial", SerialExecutor(), [me])
        t0 = time.perf_counter()
        client, cluster = start_client(args.workers, None)
        client.run(warm_kernel)
        t_start = time.perf_counter() - t0
        workers = me.children(recursive=True)
        try:
            t_cluster, cpu_cluster, runs_c, cluster_vc = _run(
                spec, folder, "cluster", DaskExecutor(client), [me, *workers]
            )
        finally:
            t0 = time.perf_counter()
            client.close()
            cluster.close()
            t_stop = time.perf_counter() - t0
    efficiency = t_serial / (args.workers * t_cluster)
    print(
        f"study: {len(spec.cases())} cases, {args.map_speeds} map speeds, "
        f"{args.periods} judged periods per run; {runs} model runs"
    )
    print(f"serial, one process:      {t_serial:7.2f} s  {runs / t_serial:7.1f} model runs/s")
    print(
        f"LocalCluster, {args.workers} workers:  {t_cluster:7.2f} s  "
        f"{runs_c / t_cluster:7.1f} model runs/s  (start-up {t_start:.2f} s, "
        f"shut-down {t_stop:.2f} s, not in the time)"
    )
    print(f"parallel efficiency:      {100 * efficiency:6.1f} %  (goal >= 80 %)")
    serial_cpu, client_cpu, worker_cpu = cpu_serial[0], cpu_cluster[0], sum(cpu_cluster[1:])
    print(
        f"CPU: serial {serial_cpu:.2f} s; cluster {client_cpu:.2f} s client (scheduler, "
        f"study loop, file) + {worker_cpu:.2f} s workers: CPU efficiency "
        f"{100 * serial_cpu / (client_cpu + worker_cpu):.1f} %"
    )
    print(f"load average (1 min) at start {load_start:.2f}, at end {os.getloadavg()[0]:.2f}")
    print(f"same critical speeds:     {serial_vc == cluster_vc}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
