"""Running an unchanged nidaqmx program against the simulated USB-6361 (`rig sim-daq run`).

The program runs as a child process with two environment settings, which are also all a
test runner needs (docs/nidaqmx-sim.md, "Running a program unchanged"):

- PYTHONPATH starts with the bootstrap folder, whose `sitecustomize` makes nidaqmx's
  default interpreter a gRPC session on the server (bootstrap/rig_sim_daq_client.py);
- RIG_SIM_DAQ_ADDRESS is the server's "host:port".

Only the standard library's portable calls are used (no fork, no process groups), so the
same code runs on Windows.
"""

from __future__ import annotations

import os
import signal
import subprocess
from collections.abc import Mapping, Sequence
from pathlib import Path

BOOTSTRAP_DIR = Path(__file__).resolve().parent / "bootstrap"
ADDRESS_VARIABLE = "RIG_SIM_DAQ_ADDRESS"  # also in bootstrap/rig_sim_daq_client.py
_CHILD_EXIT_GRACE_S = 10.0


def client_environment(address: str, base: Mapping[str, str] | None = None) -> dict[str, str]:
    """`base` (default: this process's environment) plus the two settings."""
    env = dict(os.environ if base is None else base)
    path = [str(BOOTSTRAP_DIR)] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]
    env["PYTHONPATH"] = os.pathsep.join(path)
    env[ADDRESS_VARIABLE] = address
    return env


def exit_status(returncode: int) -> int:
    """A child killed by signal N reports -N; a shell would say 128 + N."""
    return 128 - returncode if returncode < 0 else returncode


def run_against(server, command: Sequence[str]) -> int:
    """Start `server`, run `command` against it, stop the server; the command's status.

    Ctrl-C reaches the child by itself (same console); SIGTERM to us is passed on. Either
    way we wait for the child to end before stopping the device it is using.
    """
    server.start()
    try:
        child = subprocess.Popen(list(command), env=client_environment(server.address))
        previous = signal.signal(signal.SIGTERM, lambda signum, frame: child.terminate())
        try:
            return exit_status(_wait(child))
        finally:
            signal.signal(signal.SIGTERM, previous)
    finally:
        server.stop()


def _wait(child: subprocess.Popen) -> int:
    try:
        return child.wait()
    except KeyboardInterrupt:
        try:
            return child.wait(timeout=_CHILD_EXIT_GRACE_S)
        except subprocess.TimeoutExpired:
            child.kill()
            return child.wait()
