"""A rig config with `backend = "nidaqmx"` pointed at a standalone `rig sim-daq`.

The standalone server wires every DAQ terminal the simulated rig's world drives, as
rig/config/shipped/sim.toml names them: the sensor, its supply, the pickup and the Nano-Drive's
X, Y and Z sensor monitor outputs (ai3..ai5), and the pump PWM on ctr0. So every DAQ
channel the rig opens behaves as on hardware. The stage itself is Madlib's: a `nidaqmx`
config drives the real Madlib, which this machine does not have, so what needs the stage
stops there with Madlib's one-line error; that is asserted too, as what is left to do.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from rig.config import shipped_config_text
from tests.conftest import REPO, run_rig


@pytest.fixture
def standalone_server():
    process = subprocess.Popen(
        [sys.executable, "-m", "rig", "sim-daq", "--port", "0", "--pace", "fast"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=REPO,
    )
    try:
        first = process.stdout.readline()
        assert "serving nidaqmx_grpc.NiDAQmx on " in first, first + process.stderr.read()
        address = first.rsplit(" ", 1)[1].strip()
        # the NI gRPC Device Server's start-up line, which test harnesses wait for
        assert process.stdout.readline() == f"Server listening on port {address.rsplit(':')[1]}\n"
        yield address
    finally:
        process.terminate()
        process.communicate(timeout=20)


def _config(tmp_path: Path, address: str) -> Path:
    text = shipped_config_text()
    text = text.replace('backend = "sim" ', 'backend = "nidaqmx"', 1)
    text = text.replace('grpc_address = "" ', f'grpc_address = "{address}"', 1)
    assert f'grpc_address = "{address}"' in text and 'backend = "nidaqmx"' in text
    path = tmp_path / "standalone.toml"
    path.write_text(text)
    return path


def test_the_rig_on_a_standalone_sim_daq(tmp_path, standalone_server):
    config = _config(tmp_path, standalone_server)
    store = tmp_path / "calibration"
    devices = run_rig("devices", "--config", str(config))
    # every DAQ channel of the config opens, the stage's Z monitor on ai5 included
    assert "stage_z_signal: Dev1/ai5" in devices.stdout, devices.stdout + devices.stderr
    daq_part = devices.stdout.split("compressor:")[0]
    assert "ERROR" not in daq_part, devices.stdout
    assert "compressor: ok" in devices.stdout
    # the pressure zero needs the DAQ only: it calibrates against the standalone server
    zero = run_rig(
        "calibrate", "pressure-zero", "--config", str(config), "--calibration-dir", str(store)
    )
    assert zero.returncode == 0, zero.stdout + zero.stderr
    assert list(store.glob("pressure-sensor-*.toml"))
    # the force curve moves the stage: a `nidaqmx` config drives the real Madlib, absent
    # here; the run stops with Madlib's one line, no traceback, nothing stored
    deflection = run_rig(
        "calibrate", "deflection", "--config", str(config), "--calibration-dir", str(store)
    )
    assert deflection.returncode == 1, deflection.stdout + deflection.stderr
    assert "libmadlib" in deflection.stderr and "Traceback" not in deflection.stderr
    assert "Dev1/ai5" not in deflection.stderr  # the DAQ side is no longer what stops it
    assert not list(store.glob("deflection-*.toml"))
    # a sweep needs the free-lever gain, which only the force curve measures (issue 19)
    sweep = run_rig(
        "sweep",
        "--config",
        str(config),
        "--calibration-dir",
        str(store),
        "--stop",
        "2kPa",
        "--step",
        "1kPa",
        "--dwell",
        "0.2s",
        "--out",
        str(tmp_path / "runs"),
    )
    assert sweep.returncode != 0 and "Traceback" not in sweep.stderr
    assert "deflection" in sweep.stderr, sweep.stderr
