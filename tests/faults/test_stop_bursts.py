"""Bursts of stop signals: at every phase of a command, and inside the handler itself.

A burst of Ctrl-C (an operator hammering the key) once deadlocked the stop: a signal
landing inside the handler of the one before re-entered a lock the interrupted handler
held. The handler now takes no lock; these tests make a signal land at every call the
handler makes, and send bursts to real `rig sweep` processes from start-up to exit.
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import h5py
import pytest

from tests.faults.conftest import (
    POSIX_ONLY,
    config_file,
    first_h5,
    rig_env,
    start_rig,
    wait_for,
)

pytestmark = POSIX_ONLY

NESTED = """
import os, signal, sys
from rig.engine import signals

control = signals.install_process_handlers()
sent = []

def profile(frame, event, arg):
    # while a handler runs, one more signal at each call it makes: it lands at the next
    # bytecode boundary, inside whatever the handler was doing (taking a lock, say)
    inside = False
    f = frame
    while f is not None:
        if f.f_code.co_name == "handler":
            inside = True
            break
        f = f.f_back
    if inside and len(sent) < 300 and event in ("call", "c_call"):
        sent.append(event)
        os.kill(os.getpid(), signal.SIGINT)

sys.setprofile(profile)
os.kill(os.getpid(), signal.SIGINT)
for _ in range(10000):
    pass
sys.setprofile(None)
print(len(sent), control.stop_requests, control.stop_reason, flush=True)
"""


def test_a_signal_landing_inside_the_handler_runs_it_again_harmlessly(tmp_path):
    """Before the fix this process hung for good (SIGTERM could not end it either):
    the nested handler waited for a lock its own thread held."""
    process = subprocess.Popen(
        [sys.executable, "-c", NESTED],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=rig_env(),
    )
    try:
        out, err = process.communicate(timeout=60)  # it takes well under a second
    except subprocess.TimeoutExpired:
        process.kill()
        process.communicate()
        pytest.fail("a signal inside the stop handler deadlocked it")
    assert process.returncode == 0, err
    sent, requests, reason = out.split(maxsplit=2)
    assert int(sent) > 0  # signals did land inside the handler
    # every signal that reached Python is one more request (the kernel merges a signal
    # sent while the same one is pending, so there may be fewer than were sent)
    assert 2 <= int(requests) <= int(sent) + 1
    assert reason.strip() == "stopped by Ctrl-C"
    assert "Traceback" not in err


# -- bursts at every phase of `rig sweep` -------------------------------------------------

BURSTS = """
import json, os, random, signal, sys, threading, time
from rig.cli import main

outside = []  # signals that came when no command was running (between two of them)
for sig in (signal.SIGINT, signal.SIGTERM):
    signal.signal(sig, lambda signum, frame: outside.append(signum))
rng = random.Random(int(sys.argv[3]))
results = []
for i in range(int(sys.argv[2])):
    out = os.path.join(sys.argv[1], f"run{i}")
    # anywhere in the command's life: parsing, opening, zeroing, settling, dwelling, the
    # shutdown, the plot (the sweep takes about 0.6 s of wall time at 4x)
    delay = rng.uniform(0.0, 1.5)
    signals = [rng.choice([signal.SIGINT, signal.SIGTERM]) for _ in range(5)]
    gaps = [rng.uniform(0.0, 0.003) for _ in range(5)]

    def burst():
        time.sleep(delay)
        for sig, gap in zip(signals, gaps):
            os.kill(os.getpid(), sig)
            time.sleep(gap)

    before = len(outside)
    thread = threading.Thread(target=burst)
    thread.start()
    code = main(["sweep", "--stop", "1kPa", "--step", "1kPa", "--dwell", "0.3s",
                 "--config", sys.argv[4], "--out", out])
    thread.join()
    results.append({"code": code, "out": out, "outside": len(outside) - before,
                    "delay": delay})
print(json.dumps(results))
"""


def _statuses_are_safe(out: Path, context) -> str | None:
    path = first_h5(out) if out.exists() else None
    if path is None:
        return None  # stopped before the run file had its name
    with h5py.File(path, "r") as f:
        status = f.attrs["status"]
        assert status in ("aborted", "complete"), (status, context)
        assert f.attrs["pump_off_confirmed"] == 1, context
        assert f.attrs["pump_duty_at_close"] == 0.0, context
    return status


def test_fifty_bursts_at_every_phase_of_a_command_never_hang(tmp_path):
    """Fifty sweeps in one process (the command's main(), as the `rig` command calls it),
    each hit by a burst of five SIGINT/SIGTERM at a random moment of its life."""
    config = config_file(tmp_path, **{"pace = 0 ": "pace = 4 "})
    process = subprocess.Popen(
        [sys.executable, "-c", BURSTS, str(tmp_path), "50", "20261218", str(config)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=rig_env(),
    )
    try:
        out, err = process.communicate(timeout=400)  # about a minute; a hang is forever
    except subprocess.TimeoutExpired:
        process.kill()
        out, err = process.communicate()
        pytest.fail(f"a burst hung the stop; last lines: {err[-600:]}")
    assert process.returncode == 0, err[-2000:]
    assert "Traceback" not in err and "Exception ignored" not in err, err[-2000:]
    results = json.loads(out.strip().splitlines()[-1])
    assert len(results) == 50
    statuses = []
    for r in results:
        if r["outside"] == 5:  # the whole burst came after the command had ended
            assert r["code"] == 0, r
        elif r["outside"] == 0:  # every signal reached the command: it says so, exit 1
            assert r["code"] == 1, r
        else:  # the burst spanned the command's end, and the kernel merges a signal sent
            # while the same one is pending, so how many reached the command is not known
            assert r["code"] in (0, 1), r
        statuses.append(_statuses_are_safe(Path(r["out"]), r))
    assert statuses.count("aborted") >= 10  # many landed in the run itself
    print(
        f"bursts: {statuses.count('aborted')} runs aborted, {statuses.count('complete')} "
        f"stopped after completing, {statuses.count(None)} before the file existed"
    )


# -- the `rig` process itself: its first moment and its exit -------------------------------

SIGTERM_BIT = 1 << (signal.SIGTERM - 1)


def _handler_installed(pid: int) -> bool:
    """Whether the process catches SIGTERM yet (the rig's handler: Python alone does not)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    caught = next(line for line in status.splitlines() if line.startswith("SigCgt:"))
    return bool(int(caught.split()[1], 16) & SIGTERM_BIT)


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


class _Stderr:
    """A process's stderr, collected by a thread, so a test can wait for a line."""

    def __init__(self, process: subprocess.Popen) -> None:
        self.lines: list[str] = []
        self._thread = threading.Thread(target=self._read, args=(process,), daemon=True)
        self._thread.start()

    def _read(self, process) -> None:
        for line in process.stderr:
            self.lines.append(line)

    def has(self, text: str) -> bool:
        return any(text in line for line in self.lines)

    def text(self) -> str:
        self._thread.join(10)
        return "".join(self.lines)


def _burst(process, rng) -> bool:
    """Five signals; whether the process was alive (not yet a zombie) at the first."""
    alive = _alive(process.pid)
    for _ in range(5):
        process.send_signal(rng.choice([signal.SIGINT, signal.SIGTERM]))
        time.sleep(rng.uniform(0.0, 0.003))
    return alive


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs /proc (Linux)")
def test_bursts_at_the_first_moment_and_at_exit_end_with_1_and_a_line(tmp_path):
    """From the moment the process has its handler (before that the operating system's
    default action is all there is) to its last instruction: exit 1 and a line (130 and a
    line before the command started), never -2 or -15."""
    rng = random.Random(24)
    config = config_file(tmp_path, **{"pace = 0 ": "pace = 4 "})
    running = []
    for index, phase in enumerate(["start-up"] * 3 + ["exit"] * 3):
        out = tmp_path / f"run{index}"
        process = start_rig(
            "sweep", "--stop", "1kPa", "--step", "1kPa", "--dwell", "0.3s",
            "--config", str(config), "--out", str(out),
        )  # fmt: skip
        stderr = _Stderr(process)
        running.append((phase, process, stderr, out))
    results = []
    for phase, process, stderr, out in running:
        if phase == "start-up":
            wait_for(lambda p=process: _handler_installed(p.pid), 60, "the rig's handler")
        else:  # the plot is written: the command is ending, then the interpreter exits
            wait_for(lambda e=stderr: e.has("plot:"), 120, "the end of the command")
            time.sleep(rng.uniform(0.0, 0.1))
        delivered = _burst(process, rng)
        results.append((phase, process, stderr, out, delivered))
    for phase, process, stderr, out, delivered in results:
        try:
            process.wait(timeout=60)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
            pytest.fail(f"hung after a burst at {phase}")
        err = stderr.text()
        assert "Traceback" not in err, err
        if not delivered:
            continue  # it had already exited: nothing to answer
        if phase == "start-up" and process.returncode == 130:  # before the command started
            assert err == "rig: interrupted before it started\n", err
            assert not out.exists()
            continue
        assert process.returncode == 1, (phase, process.returncode, err)
        assert err.strip().splitlines()[-1].startswith("rig: "), err
        status = _statuses_are_safe(out, (phase, err))
        if phase == "start-up":
            assert status == "aborted", err


SIGNAL_DURING_THE_IMPORT = '''
import importlib.abc, os, signal, sys

class _SignalWhenImported(importlib.abc.MetaPathFinder):
    """A stop signal while the command line is being imported, as a user's Ctrl-C in the
    first tenth of a second lands (the window before the command's own handlers)."""

    def find_spec(self, name, path, target=None):
        if name == "rig.cli":
            sys.meta_path.remove(self)
            os.kill(os.getpid(), getattr(signal, os.environ["RIG_TEST_SIGNAL"]))
        return None

sys.meta_path.insert(0, _SignalWhenImported())
'''


@pytest.mark.parametrize("name", ["SIGINT", "SIGTERM"])
def test_a_stop_signal_while_the_command_line_is_imported_is_exit_130_and_a_line(tmp_path, name):
    """It used to end with a KeyboardInterrupt traceback out of the import (-2), or -15."""
    site = tmp_path / "site"
    site.mkdir()
    (site / "sitecustomize.py").write_text(SIGNAL_DURING_THE_IMPORT)
    env = {**rig_env(), "RIG_TEST_SIGNAL": name}
    env["PYTHONPATH"] = os.pathsep.join([str(site), env.get("PYTHONPATH", "")])
    done = subprocess.run(
        [sys.executable, "-m", "rig", "sweep", "--out", str(tmp_path / "runs")],
        capture_output=True, text=True, env=env, timeout=60,
    )  # fmt: skip
    assert done.returncode == 130, (done.returncode, done.stderr)
    assert done.stderr == "rig: interrupted before it started\n"
    assert not (tmp_path / "runs").exists()  # nothing was started
