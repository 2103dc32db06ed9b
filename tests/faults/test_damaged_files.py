"""Damaged run files: every reader answers within seconds, in one line, never hangs.

A file whose writer was killed is still marked open for writing, so readers open it in
SWMR mode, where HDF5 retried each damaged piece of metadata 100 times with growing
sleeps: `rig runs`, `rig.open_run`, the window hung for many minutes on one such file.
"""

from __future__ import annotations

import shutil
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from rig.runfile.reader import DamagedRunFile
from tests.conftest import run_rig
from tests.faults.conftest import (
    POSIX_ONLY,
    config_file,
    control_rows,
    first_h5,
    start_rig,
    wait_for,
)

DAMAGED = ("entry/control/time_s", "entry/steps/setpoint_kpa")
"""Objects whose headers are spoiled: every reader reads the control log or the steps."""


@pytest.fixture(scope="module")
def killed_run(tmp_path_factory) -> Path:
    """A sweep killed with SIGKILL mid-run: its file is still marked open for writing."""
    folder = tmp_path_factory.mktemp("killed")
    config = config_file(folder, **{"pace = 0 ": "pace = 1 "})
    out = folder / "runs"
    process = start_rig("sweep", "--stop", "2kPa", "--config", str(config), "--out", str(out))
    path = wait_for(lambda: first_h5(out) if out.exists() else None, 60, "the file")
    wait_for(lambda: control_rows(path) > 0, 60, "the first block")
    time.sleep(1.0)  # a few flushes, the steps table among them
    process.kill()
    process.communicate()
    return path


def damage(source: Path, target: Path, names=DAMAGED) -> Path:
    """A copy of `source` with the object headers of `names` overwritten by zeros past
    their signature (their checksum fails): as a bad block or a torn copy leaves it."""
    with h5py.File(source, "r", libver="latest", swmr=True, locking=False) as f:
        addresses = [h5py.h5o.get_info(f[name].id).addr for name in names]
    shutil.copy(source, target)
    with open(target, "r+b") as f:
        for address in addresses:
            f.seek(address + 12)
            f.write(bytes(24))
    return target


READ = """
import sys, time, rig
from rig.runfile.reader import RunFileError
started = time.monotonic()
try:
    reader = rig.open_run(sys.argv[1])
    reader.control, reader.steps
    print("read")
except RunFileError as exc:
    print("refused:", exc)
print(f"{time.monotonic() - started:.3f}")
"""


@POSIX_ONLY
def test_a_damaged_file_whose_writer_was_killed_is_refused_at_once(killed_run, tmp_path):
    import subprocess

    from tests.faults.conftest import rig_env

    path = damage(killed_run, tmp_path / "damaged.h5")
    try:
        done = subprocess.run(
            [sys.executable, "-c", READ, str(path)],
            capture_output=True,
            text=True,
            env=rig_env(),
            timeout=120,  # it takes milliseconds; before, many minutes
        )
    except subprocess.TimeoutExpired:
        pytest.fail("rig.open_run hung on a damaged file (HDF5's SWMR retries)")
    verdict, took = done.stdout.strip().splitlines()
    assert verdict.startswith(f"refused: {path} is damaged: "), done.stdout + done.stderr
    assert "checksum" in verdict
    print(f"a damaged file refused in {float(took):.3f} s")


@POSIX_ONLY
def test_a_folder_of_damaged_files_lists_each_unreadable_in_seconds(killed_run, tmp_path):
    runs = tmp_path / "runs"
    runs.mkdir()
    shutil.copy(killed_run, runs / "0-intact.h5")
    for i in range(30):
        damage(killed_run, runs / f"damaged-{i:02d}.h5")
    started = time.monotonic()
    done = run_rig("runs", str(runs), "--json", timeout=300)
    took = time.monotonic() - started
    assert done.returncode == 0, done.stderr
    import json

    entries = {Path(e["path"]).name: e for e in json.loads(done.stdout)}
    assert len(entries) == 31
    assert entries["0-intact.h5"]["status"] in ("running", "interrupted")
    for name, entry in entries.items():
        if name.startswith("damaged"):
            assert entry["status"] == "unreadable", entry
            assert "is damaged: " in entry["error"] and "checksum" in entry["error"]
    print(f"rig runs: 31 files ({30} damaged) in {took:.1f} s")


@POSIX_ONLY
@pytest.mark.parametrize("how", ["--open", "--follow"])
def test_the_window_refuses_a_damaged_file_in_one_line(killed_run, tmp_path, how):
    path = damage(killed_run, tmp_path / "damaged.h5")
    args = ["gui", how, str(path), "--runs", str(tmp_path)]
    args += ["--quit-after", "1s"] if how == "--follow" else []
    done = run_rig(*args, timeout=120)
    assert done.returncode == 2, done.stderr
    assert "Traceback" not in done.stderr and done.stderr.count("\n") == 1, done.stderr
    assert f"{path} is damaged" in done.stderr


def test_rig_show_shows_the_good_file_and_names_the_damaged_one(tmp_path):
    import rig

    good = rig.run("pressure-sweep", stop="1 kPa", dwell="100 ms", out=tmp_path / "good.h5")
    bad = tmp_path / "bad.h5"
    shutil.copy(good.path, bad)
    with h5py.File(bad, "r+") as f:  # a column that is not what the step table holds
        del f["entry/steps/setpoint_kpa"]
        f["entry/steps/setpoint_kpa"] = np.zeros((2, 2))
        del f["entry/daq/deflection_signal"]
        f["entry/daq"].create_group("deflection_signal")
    done = run_rig("show", str(good.path), str(bad), "--no-plot")
    assert done.returncode == 2, done.stderr
    assert f"== {good.path}" in done.stdout and "status: complete" in done.stdout
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr
    assert f"{bad} is a malformed afm-rig run file" in done.stderr
    assert "entry/daq/deflection_signal is a group, not a raw stream" in done.stderr
    # the same verdict from the API (and so the window), not an h5py attribute error
    with pytest.raises(DamagedRunFile, match="is a group, not a raw stream"):
        with rig.open_run(bad) as f:
            f.raw_samples("deflection_signal")
    with pytest.raises(DamagedRunFile, match="is a group, not a raw stream"):
        with rig.open_run(bad) as f:
            f.raw_volts("deflection_signal", 0, 10)


def test_a_status_that_is_not_text_is_named(tmp_path):
    import rig

    good = rig.run("pressure-sweep", stop="1 kPa", dwell="100 ms", out=tmp_path / "good.h5")
    with h5py.File(good.path, "r+") as f:
        f.attrs["status"] = np.arange(3)
    done = run_rig("show", str(good.path), "--no-plot")
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("\n") == 1, done.stderr
    assert "its status is not text" in done.stderr


def test_rig_show_makes_a_missing_plot_folder_as_rig_sweep_does(tmp_path):
    import rig

    good = rig.run("pressure-sweep", stop="1 kPa", dwell="100 ms", out=tmp_path / "good.h5")
    done = run_rig("show", str(good.path), "--out", str(tmp_path / "plots" / "new"))
    assert done.returncode == 0, done.stderr
    assert list((tmp_path / "plots" / "new").glob("*.png"))
    (tmp_path / "a-file").write_text("")
    done = run_rig("show", str(good.path), "--out", str(tmp_path / "a-file"))
    assert done.returncode == 2 and "exists and is not a folder" in done.stderr
