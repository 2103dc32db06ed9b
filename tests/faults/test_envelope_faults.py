"""The envelope study under faults: bad options, a full disk, a scheduler that cannot be
reached or goes away, a worker that dies, a study resumed that was complete already.

Each ends with one line and a non-zero exit (0 for the complete study: its results), and
keeps the runs the study file holds."""

from __future__ import annotations

import os
import signal
import socket
import time

import pytest

from rig.envelope import store
from rig.envelope.campaign import run_envelope
from rig.errors import RunFailed
from tests.conftest import run_rig
from tests.envelope.helpers import tiny_study
from tests.faults.conftest import POSIX_ONLY, fill, start_rig

SMALL = ("--cantilever", "soft", "--preset", "tuned", "--criteria", "bounce-rms")


def _one_error_line(stderr: str) -> str:
    assert "Traceback" not in stderr, stderr
    lines = [line for line in stderr.splitlines() if line.startswith("rig:")]
    assert len(lines) == 1, stderr
    return lines[0]


@pytest.mark.parametrize(
    "option, value, said",
    [
        ("--pressures", "0, 1e9 Pa", "0..1000 Pa"),
        ("--speeds", "1um/s...2m/s", "expected a range such as"),
        ("--speeds", "1um/s..100m/s", "within 1 nm/s..10 m/s"),
        ("--map-speeds", "100000000", "2 to 200 speeds"),
        ("--periods", "100000000", "1 to 1000 grating periods"),
        ("--worker-wait", "-1s", "--worker-wait: must be positive"),
    ],
)
def test_an_option_out_of_bounds_is_one_line_before_anything_is_made(tmp_path, option, value, said):
    done = run_rig("envelope", *SMALL, option, value, "--out", str(tmp_path), timeout=60)
    assert done.returncode == 2, done.stderr
    assert said in _one_error_line(done.stderr)
    assert list(tmp_path.iterdir()) == []  # no claim, no study file


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_an_unreachable_scheduler_leaves_no_claim_behind(tmp_path):
    out = tmp_path / "study.h5"
    address = f"tcp://127.0.0.1:{_closed_port()}"
    done = run_rig("envelope", *SMALL, "--scheduler", address, "--out", str(out), timeout=120)
    assert done.returncode == 1, done.stderr
    assert "cannot start or reach the scheduler" in _one_error_line(done.stderr)
    assert not out.exists()  # the name is free: the next try is not "already exists"


def test_resuming_a_complete_study_gives_its_results_and_runs_nothing(tmp_path, capsys):
    path = tmp_path / "study.h5"
    first = run_envelope(tiny_study(), path, executor="serial", progress=False, figure=False)
    assert first is not None
    size, mtime = path.stat().st_size, path.stat().st_mtime_ns
    again = run_envelope(None, path, resume=True, executor="serial", progress=False)
    assert again is not None
    assert again.cases == first.cases
    assert again.model_runs == first.model_runs
    assert "a complete study already" in capsys.readouterr().err
    assert (path.stat().st_size, path.stat().st_mtime_ns) == (size, mtime)  # untouched
    assert again.png == path.with_suffix(".png")  # the figure it lacked, beside it
    assert again.png.stat().st_size > 20_000
    drawn = again.png.stat().st_mtime_ns
    third = run_envelope(None, path, resume=True, executor="serial", progress=False)
    assert third is not None and third.png is None  # a figure is never replaced
    assert again.png.stat().st_mtime_ns == drawn


def test_a_study_file_that_cannot_be_written_is_one_line():
    with pytest.raises(store.StudyFileError) as caught:
        with store.writing(store.Path("study.h5")):
            raise RuntimeError("Can't destroy cache (unable to flush)\nHDF5-DIAG: more lines")
    message = str(caught.value)
    assert "\n" not in message and "Can't destroy cache" in message and "--resume" in message


@POSIX_ONLY
def test_a_full_disk_stops_the_study_with_its_runs_kept(small_disks):
    disk = small_disks("envelope-disk")
    path = disk / "study.h5"
    spec = tiny_study()
    partial = run_envelope(spec, path, executor="serial", progress=False, stop_after=5)
    assert partial is None
    stored = store.read_runs(path)
    assert len(stored) >= 5
    filler = disk / "filler"
    fill(disk)
    with pytest.raises(RunFailed) as caught:
        run_envelope(spec, path, resume=True, executor="serial", progress=False, figure=False)
    assert "MB free" in str(caught.value) and "--resume" in str(caught.value)
    assert store.read_runs(path) == stored  # what was stored is whole and readable
    filler.unlink()
    done = run_envelope(spec, path, resume=True, executor="serial", progress=False, figure=False)
    assert done is not None and done.model_runs > len(stored)


def _study_underway(tmp_path, address: str, *extra: str):
    """`rig envelope --scheduler ADDRESS` with a study long enough to be cut short, once
    its study file exists (the executor is up) and a second has passed."""
    out = tmp_path / "study.h5"
    proc = start_rig(
        "envelope", "--cantilever", "soft", "--preset", "tuned", "--periods", "60",
        "--scheduler", address, "--out", str(out), *extra,
    )  # fmt: skip
    deadline = time.monotonic() + 120
    while not (out.exists() and out.stat().st_size > 0):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the study file was never made"
        time.sleep(0.05)
    time.sleep(1.0)
    return proc, out


@POSIX_ONLY
def test_a_dead_worker_is_said_and_the_study_ends_after_the_wait(tmp_path, one_worker_cluster):
    address, _, worker = one_worker_cluster
    proc, out = _study_underway(tmp_path, address, "--worker-wait", "3s")
    os.killpg(worker.pid, signal.SIGKILL)
    _, stderr = proc.communicate(timeout=120)  # a hang fails here, not a slow machine
    assert proc.returncode == 1, stderr
    assert "no worker is connected" in stderr
    assert "no dask worker connected" in _one_error_line(stderr)
    store.read_runs(out)  # the file opens; its rows are whole


@POSIX_ONLY
def test_a_lost_scheduler_is_one_line_and_the_file_is_kept(tmp_path, one_worker_cluster):
    address, scheduler, _ = one_worker_cluster
    proc, out = _study_underway(tmp_path, address)
    os.killpg(scheduler.pid, signal.SIGKILL)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 1, stderr
    assert "lost the scheduler" in _one_error_line(stderr)
    store.read_runs(out)
