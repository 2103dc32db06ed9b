"""A disk that fills during a run, at once (another program's copy): what was recorded
before stays readable, the file says why the run ended, nothing crashes.

Reproduced on a real small file system: a 60 MB tmpfs per run (the test runs as root, as
CI does; elsewhere it is skipped and says why), a real-time sweep or scan into it, and a
filler that takes every free byte at a moment of the run.
"""

from __future__ import annotations

import subprocess
import time
from pathlib import Path

import h5py
import pytest

from tests.faults.conftest import (
    POSIX_ONLY,
    config_file,
    control_rows,
    fill,
    first_h5,
    start_rig,
    wait_for,
)

pytestmark = POSIX_ONLY


def _readable(path: Path) -> dict:
    import rig

    with rig.open_run(path) as f:  # the reader, as `rig show` and the window read it
        kept = f.raw_samples("pressure_sensor_output")
        return {"status": f.status, "error": f.error, "kept": kept, "rows": len(f.control)}


@pytest.mark.parametrize("command", ["sweep", "scan"])
def test_a_disk_filled_at_once_mid_run_keeps_what_was_recorded(tmp_path, small_disks, command):
    config = config_file(tmp_path, **{"pace = 0 ": "pace = 1 "})
    args = {"sweep": ["sweep", "--stop", "5kPa"], "scan": ["scan", "--lines", "24"]}[command]
    runs = []
    for index, delay_s in enumerate((0.3, 0.9, 1.6, 2.4)):  # after the first flushed block
        disk = small_disks(f"disk{index}")
        out = disk / "runs"
        process = start_rig(*args, "--config", str(config), "--out", str(out))
        runs.append((delay_s, disk, out, process))
    for delay_s, disk, out, _process in runs:
        path = wait_for(lambda o=out: first_h5(o) if o.exists() else None, 120, "the file")
        wait_for(lambda p=path: control_rows(p) > 0, 120, "the first block")
        time.sleep(delay_s)
        fill(disk)
    for delay_s, _disk, out, process in runs:
        try:
            _, stderr = process.communicate(timeout=120)
        except subprocess.TimeoutExpired:
            process.kill()
            process.communicate()
            pytest.fail(f"the run hung on a full disk (filled {delay_s} s in)")
        assert process.returncode == 1, (delay_s, process.returncode, stderr[-3000:])  # not 139
        assert "Traceback" not in stderr and "Exception ignored" not in stderr, stderr[-3000:]
        assert "rig: run failed: " in stderr
        (path,) = [p for p in out.iterdir() if p.suffix == ".h5"]
        assert not [p for p in out.iterdir() if p.name.startswith(".")], list(out.iterdir())
        # a figure there is a whole one: none empty or cut off by the full disk
        for png in out.glob("*.png"):
            assert png.read_bytes()[-8:] == b"IEND\xaeB`\x82", png  # PNG's closing chunk
        seen = _readable(path)
        assert seen["kept"] > 0 and seen["rows"] > 0, seen  # what was recorded before
        with h5py.File(path, "r") as f:  # and any HDF5 reader opens it
            status = f.attrs["status"]
            if status == "failed":  # the status written with the room the writer kept
                assert "disk holding" in f.attrs["error"] or "failed" in f.attrs["error"]
                assert f.attrs["pump_duty_at_close"] == 0.0
            else:  # no room even for that: the data is kept, marked running, and said so
                assert status == "running", status
                assert "the final status could not be written" in stderr
