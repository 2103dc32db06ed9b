"""The run file tells the truth and survives: viewers, kill -9, a full disk, races."""

from __future__ import annotations

import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import threading
import time
from datetime import datetime

import h5py
import pytest

import rig
from drivers.errors import DeviceError
from rig.engine.protocol import RunSpec
from rig.errors import RunFailed, UsageError
from tests.conftest import run_body, run_rig, sim_config
from tests.faults.conftest import (
    POSIX_ONLY,
    config_file,
    control_rows,
    first_h5,
    start_rig,
    wait_for,
)

SPEC = RunSpec(needed_calibration=("pressure-sensor", "deflection"))


VIEWER = """
import sys, time, h5py
f = h5py.File(sys.argv[1], "r", libver="latest", swmr=True)
print("open", flush=True)
time.sleep(120)
"""


def test_a_viewer_holding_the_file_cannot_stop_the_final_status(tmp_path):
    """h5web, silx or a notebook keep the file open in SWMR mode with HDF5's own file
    locking (the default): the writer still records the end."""
    handle = rig.start("pressure-sweep", stop="1 kPa", dwell="300 ms", out=tmp_path)
    assert handle.wait_started(30)
    path = handle.path
    wait_for(lambda: control_rows(path) > 0, 30, "first data")
    # another process, with HDF5's default file locking, as h5web or silx open it
    viewer = subprocess.Popen(
        [sys.executable, "-c", VIEWER, str(path)], stdout=subprocess.PIPE, text=True
    )
    try:
        assert viewer.stdout.readline().strip() == "open"
        outcome = handle.wait(60)
    finally:
        viewer.kill()
        viewer.communicate()
    assert outcome.status == "complete", outcome.error
    with h5py.File(path, "r") as f:
        assert f.attrs["status"] == "complete" and f.attrs["finished_at"]


def test_a_failed_pump_off_is_recorded_not_a_duty_of_zero(tmp_path):
    def body(context):
        loop = context.loop
        loop.regulate(3.0, 0)
        for _ in range(20):
            loop.step()

        def pump_off_fails():  # the one narrow seam: the DAQ server is gone
            raise DeviceError("counter output: the NI gRPC Device Server did not answer")

        context.rig.compressor.off = pump_off_fails
        raise RunFailed("reading analog inputs: the server went away")

    outcome = run_body(sim_config(), SPEC, tmp_path / "run.h5", body)
    assert outcome.status == "failed"
    first, *rest = outcome.error.split("; ")
    assert first == "reading analog inputs: the server went away"  # the first error first
    assert any(r.startswith("switching the compressor off failed") for r in rest)
    with h5py.File(outcome.path) as f:
        assert f.attrs["pump_off_confirmed"] == 0
        assert "pump_duty_at_close" not in f.attrs  # never claimed without confirmation


@POSIX_ONLY
def test_kill_9_at_real_time_pace_loses_at_most_a_quarter_second(tmp_path):
    """At real-time pace the sample clock runs with the wall clock: the event log's wall
    times say where the clock was when, so the loss is the clock at the kill less the
    data in the file. Killed right after the first block, that block is in the file."""
    config = config_file(tmp_path, **{"pace = 0 ": "pace = 1 "})
    losses = []
    for delay_s in (0.0, 0.45, 0.7, 0.95, 1.2):
        out = tmp_path / f"k{delay_s}"
        process = start_rig("sweep", "--stop", "2kPa", "--config", str(config), "--out", str(out))
        path = wait_for(lambda o=out: first_h5(o) if o.exists() else None, 30, "the file")
        wait_for(lambda p=path: control_rows(p) > 0, 30, "the first block")
        time.sleep(delay_s)
        killed_at = time.time()
        process.kill()
        process.communicate()
        assert sorted(p.name for p in out.iterdir()) == [path.name]  # the close reserve too
        # is gone: only the killed writer's descriptor held it, and the system freed it
        with rig.open_run(path) as f:
            assert f.status == "running"  # interrupted: no writer closed it
            kept_s = f.raw_samples("pressure_sensor_output") / f.sample_rate_hz
            assert kept_s > 0  # from the first block on
            clocked = [e for e in f.events if e["time_s"] == e["time_s"]]  # not NaN
        if not clocked:
            continue  # killed before the first event reached the file: no clock reference
        first = clocked[0]
        wall = datetime.fromisoformat(first["wall_time"].replace("Z", "+00:00")).timestamp()
        clock_at_kill_s = first["time_s"] + (killed_at - wall)
        losses.append(clock_at_kill_s - kept_s)
    print(f"kill -9 losses at real-time pace: {', '.join(f'{x:.3f} s' for x in losses)}")
    assert len(losses) >= 3 and max(losses) <= 0.25


@POSIX_ONLY
def test_the_file_is_complete_in_layout_the_moment_it_has_its_name(tmp_path):
    out = tmp_path / "now"
    process = start_rig("sweep", "--stop", "2kPa", "--out", str(out))
    path = wait_for(lambda: first_h5(out) if out.exists() else None, 30, "the file")
    process.kill()  # within a millisecond or so of the name appearing
    process.communicate()
    with rig.open_run(path) as f:
        for group in ("daq", "control", "events", "steps", "instrument", "sample"):
            assert group in f.h5["entry"], group
        assert f.status == "running"
    done = run_rig("show", str(path), "--no-plot")
    assert done.returncode == 0, done.stderr


def test_two_runs_to_one_file_one_wins_before_any_device_opens(tmp_path):
    target = tmp_path / "one.h5"
    a = start_rig("sweep", "--stop", "1kPa", "--dwell", "0.2s", "--out", str(target))
    b = start_rig("sweep", "--stop", "1kPa", "--dwell", "0.2s", "--out", str(target))
    results = [p.communicate(timeout=120) + (p.returncode,) for p in (a, b)]
    codes = sorted(r[2] for r in results)
    assert codes == [0, 2], results
    loser = next(r for r in results if r[2] == 2)
    assert "already exists" in loser[1] and "run file:" not in loser[1]
    assert not list(tmp_path.glob(".*.partial"))
    pngs = list(tmp_path.glob("*.png"))
    assert len(pngs) == 1


@pytest.mark.parametrize("kind", ["dangling", "proc"])
def test_unusable_out_is_refused_before_devices(tmp_path, kind):
    if kind == "dangling":
        out = tmp_path / "gone.h5"
        out.symlink_to(tmp_path / "nowhere" / "x.h5")
    else:
        if not os.path.isdir("/proc/self"):
            pytest.skip("no /proc here")
        out = "/proc/self/run.h5"
    done = run_rig("sweep", "--out", str(out))
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("\n") == 1 and "--out" in done.stderr


def test_a_run_that_cannot_fit_on_the_disk_is_refused_with_both_numbers(tmp_path, monkeypatch):
    real = shutil.disk_usage

    def small_disk(path):  # the narrow seam: what the operating system says is free
        usage = real(path)
        return usage._replace(free=30_000_000)

    monkeypatch.setattr(shutil, "disk_usage", small_disk)
    with pytest.raises(UsageError, match=r"needs about \d+ MB .* has only 30 MB free"):
        rig.run("pressure-sweep", out=tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_the_disk_filling_during_a_run_ends_it_safely(tmp_path, monkeypatch):
    real = shutil.disk_usage
    calls = {"n": 0}

    def filling_disk(path):  # plenty at the start, then another program fills the disk
        calls["n"] += 1
        usage = real(path)
        return usage._replace(free=usage.free if calls["n"] < 4 else 3_000_000)

    monkeypatch.setattr(shutil, "disk_usage", filling_disk)
    outcome = rig.run("pressure-sweep", stop="3 kPa", dwell="1 s", out=tmp_path)
    assert outcome.status == "failed"
    assert "has only 3.0 MB left" in outcome.error
    with h5py.File(outcome.path) as f:
        assert f.attrs["status"] == "failed" and f.attrs["pump_duty_at_close"] == 0.0


def _limit_files_to(size_bytes):
    def limit():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # as a full disk: writes just fail
        resource.setrlimit(resource.RLIMIT_FSIZE, (size_bytes, size_bytes))

    return limit


@POSIX_ONLY
def test_a_run_too_big_for_the_file_size_limit_is_refused_before_it_starts(tmp_path):
    process = start_rig("sweep", "--out", str(tmp_path), preexec_fn=_limit_files_to(12_000_000))
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 2, stderr
    assert "files are limited to 12 MB here" in stderr and stderr.count("\n") == 1
    assert list(tmp_path.iterdir()) == []


FILLING_RUN = """
import sys
from rig.engine.protocol import RunSpec
from tests.conftest import run_body
from tests.conftest import sim_config

def body(context):  # no plan to check beforehand: 60 s of data, 72 MB, into a 12 MB limit
    context.loop.regulate(3.0, 0)
    while context.loop.time_s < 60:
        context.loop.step()

spec = RunSpec(needed_calibration=("pressure-sensor", "deflection"))
outcome = run_body(sim_config(), spec, sys.argv[1], body)
print(outcome.status)
print(outcome.error)
"""


@POSIX_ONLY
def test_a_file_size_limit_reached_during_a_run_is_a_clean_failure_never_a_crash(tmp_path):
    import subprocess
    import sys

    from tests.faults.conftest import rig_env

    done = subprocess.run(
        [sys.executable, "-c", FILLING_RUN, str(tmp_path / "run.h5")],
        capture_output=True,
        text=True,
        env=rig_env(),
        preexec_fn=_limit_files_to(12_000_000),
        timeout=120,
    )
    assert done.returncode == 0, done.stderr[-2000:]  # no segfault, no traceback
    assert "Exception ignored" not in done.stderr and "Traceback" not in done.stderr
    status, error = done.stdout.splitlines()[:2]
    assert status == "failed" and "(ulimit -f): stopped while the file can still be closed" in error
    with h5py.File(tmp_path / "run.h5") as f:
        assert f.attrs["status"] == "failed" and f.attrs["pump_duty_at_close"] == 0.0
        assert f["entry/daq/pressure_sensor_output"].shape[0] > 0


@POSIX_ONLY
def test_a_frozen_process_is_found_when_it_runs_again(tmp_path):
    config = config_file(tmp_path, **{"pace = 0 ": "pace = 1 "})
    out = tmp_path / "frozen"
    process = start_rig("sweep", "--stop", "2kPa", "--config", str(config), "--out", str(out))
    path = wait_for(lambda: first_h5(out) if out.exists() else None, 30, "the file")
    wait_for(lambda: control_rows(path) > 0, 30, "the first block")
    process.send_signal(signal.SIGSTOP)
    time.sleep(3.0)
    process.send_signal(signal.SIGCONT)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 1, stderr
    with h5py.File(path) as f:
        assert f.attrs["status"] == "failed"
        assert "held up for" in f.attrs["error"] or "stalled" in f.attrs["error"]
        assert f.attrs["pump_duty_at_close"] == 0.0


def test_events_in_the_file_say_when_the_run_paused(tmp_path):
    """(paused intervals are part of the record, not only of the live view)"""
    box = {}

    def pause_once(event):
        if event.kind == "step-settled" and "paused" not in box:
            box["paused"] = True
            box["handle"].pause()
            threading.Timer(0.2, box["handle"].resume).start()

    box["handle"] = handle = rig.start(
        "pressure-sweep", stop="1 kPa", dwell="500 ms", out=tmp_path, subscribers=[pause_once]
    )
    outcome = handle.wait(60)
    with rig.open_run(outcome.path) as f:
        kinds = [e["kind"] for e in f.events]
        intervals = json.loads(f.attr("paused_intervals_json"))
    assert kinds.count("paused") == kinds.count("resumed") == 1 and len(intervals) == 1


HOLDER = """
import sys, time, h5py
with h5py.File(sys.argv[1], "r+", libver="latest", locking=False) as f:  # as the final write
    print("holding", flush=True)
    time.sleep(0.5)
    f.attrs["status"] = "complete"
"""


def test_a_reader_waits_out_the_final_status_write_instead_of_failing(tmp_path):
    outcome = rig.run("pressure-sweep", stop="1 kPa", dwell="100 ms", out=tmp_path / "r.h5")
    holder = subprocess.Popen(
        [sys.executable, "-c", HOLDER, str(outcome.path)], stdout=subprocess.PIPE, text=True
    )
    assert holder.stdout.readline().strip() == "holding"
    started = time.monotonic()
    with rig.open_run(outcome.path) as f:  # while the file is open for writing, not SWMR
        assert f.status == "complete"
    holder.wait(10)
    # a bound on a hang only (the holder keeps the file 0.5 s): the reader waited, not failed
    assert time.monotonic() - started < 30.0
