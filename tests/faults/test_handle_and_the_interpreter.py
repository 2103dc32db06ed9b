"""A script's run (`rig.start`) ends through the normal shutdown however the script ends:
Ctrl-C (once or twice), the script's last line, an exception, from any thread."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import h5py
import pytest

from tests.faults.conftest import POSIX_ONLY, control_rows, rig_env, wait_for

pytestmark = POSIX_ONLY

SCRIPT = """
import sys, threading, time
import rig

how = sys.argv[2]
options = dict(stop="2 kPa", dwell="30 s", out=sys.argv[1], pace="realtime")
if how == "thread":  # started from a worker thread: signals are not that thread's
    box = {}
    start = lambda: box.setdefault("h", rig.start("pressure-sweep", **options))
    starter = threading.Thread(target=start)
    starter.start()
    starter.join()
    handle = box["h"]
else:
    handle = rig.start("pressure-sweep", **options)
handle.wait_started(60)
print(handle.path, flush=True)
if how == "ends":
    sys.exit(0)  # the script is done, its run is not
if how == "raises":
    raise RuntimeError("the script's own bug")
handle.wait()  # Ctrl-C lands here, in the main thread
"""


AS_AT_A_TERMINAL = "import signal; signal.signal(signal.SIGINT, signal.default_int_handler)\n"
"""What Python sets up at start when a terminal gives it Ctrl-C: a test run from a
background job (a CI shell, nohup) hands its children SIGINT ignored, and Python then
raises no KeyboardInterrupt, so a script whose run no handler of ours watches would never
see it. (Set in the script, not by a preexec_fn: a fork beside gRPC's threads is unsafe.)"""


def _script(tmp_path, how: str) -> tuple[subprocess.Popen, str]:
    process = subprocess.Popen(
        [sys.executable, "-c", AS_AT_A_TERMINAL + SCRIPT, str(tmp_path), how],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=rig_env(),
    )
    path = process.stdout.readline().strip()
    assert path, process.communicate()[1]
    if how not in ("ends", "raises"):  # those end at once, before a block may be flushed
        wait_for(lambda: control_rows(path) > 0, 60, "the first block")
    return process, path


def _ended_safely(process, path, reason: str) -> None:
    try:
        _, stderr = process.communicate(timeout=60)  # the shutdown takes well under 1 s
    except subprocess.TimeoutExpired:
        process.kill()
        process.communicate()
        pytest.fail("the run went on after the script ended")
    with h5py.File(path, "r") as f:
        assert f.attrs["status"] == "aborted", (f.attrs["status"], stderr[-2000:])
        assert f.attrs["error"] == reason
        assert f.attrs["pump_off_confirmed"] == 1 and f.attrs["pump_duty_at_close"] == 0.0
        planned = 2 * 30 + 2  # at least a minute of dwell was planned: it was cut short
        assert f.attrs["simulated_time_s"] < planned


@pytest.mark.parametrize("presses", [1, 2])
def test_ctrl_c_in_a_script_stops_its_run_through_the_shutdown(tmp_path, presses):
    process, path = _script(tmp_path, "waits")
    process.send_signal(signal.SIGINT)
    if presses == 2:  # while the interpreter waits for the run's shutdown
        time.sleep(0.05)
        process.send_signal(signal.SIGINT)
    _ended_safely(process, path, "stopped by Ctrl-C")


@pytest.mark.parametrize("how", ["ends", "raises"])
def test_a_script_that_ends_stops_its_run_through_the_shutdown(tmp_path, how):
    process, path = _script(tmp_path, how)
    _ended_safely(process, path, "stopped: the script ended (the interpreter is exiting)")


@pytest.mark.parametrize("presses", [1, 3])
def test_a_run_started_from_another_thread_stops_on_ctrl_c_too(tmp_path, presses):
    """No handler of ours is installed then (signals are the main thread's): Python's own
    KeyboardInterrupt ends the script, and the presses after it land in the interpreter's
    exit, which waits for the run's shutdown through all of them."""
    process, path = _script(tmp_path, "thread")
    for press in range(presses):  # a burst 10 ms apart, as a user's repeated Ctrl-C
        if press:
            time.sleep(0.01)
        process.send_signal(signal.SIGINT)  # the main thread's KeyboardInterrupt ends it
    _ended_safely(process, path, "stopped: the script ended (the interpreter is exiting)")
