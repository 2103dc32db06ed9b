"""Hostile calibration records are refused before anything moves (issue 13).

Before the fix a record dated 2099 was accepted and shadowed every newer one, a
`supersedes` id that names nothing was accepted, and a pressure record with
sensitivity_per_kpa = -0.018 was used by the loop and defeated the overpressure trip.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from calibration.records import CalibrationError, CalibrationStore, read_record
from tests.conftest import copy_of_shipped_records, run_rig


@pytest.fixture
def store(tmp_path):
    return copy_of_shipped_records(tmp_path / "records")


def _edit(folder, name, old, new):
    path = folder / name
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new))
    return path


def _refused_before_anything_moves(store, tmp_path, *must_contain):
    runs = tmp_path / "runs"
    done = run_rig("sweep", "--calibration-dir", str(store), "--out", str(runs))
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr
    for text in must_contain:
        assert text in lines[0], lines[0]
    assert not runs.exists() or not list(runs.glob("*.h5"))


def test_a_record_dated_in_the_future_is_refused_naming_the_file(store, tmp_path):
    path = _edit(
        store, "pressure-sensor-sim-0001.toml", "2026-12-14T00:00:00Z", "2099-01-01T00:00:00Z"
    )
    with pytest.raises(CalibrationError, match="in the future"):
        read_record(path)
    _refused_before_anything_moves(store, tmp_path, str(path), "in the future")


def test_a_supersedes_id_that_does_not_exist_is_an_error(store, tmp_path):
    path = _edit(store, "aero-sim-0001.toml", 'supersedes = ""', 'supersedes = "aero-nowhere-0000"')
    with pytest.raises(CalibrationError, match="aero-nowhere-0000"):
        CalibrationStore(store).current()
    _refused_before_anything_moves(store, tmp_path, str(path), "supersedes", "aero-nowhere-0000")


@pytest.mark.parametrize("bad", ["0.0", "-0.018", "0.036144"], ids=["zero", "negative", "2x"])
def test_an_implausible_pressure_sensitivity_is_refused_with_field_and_band(store, tmp_path, bad):
    _edit(
        store,
        "pressure-sensor-sim-0001.toml",
        "sensitivity_per_kpa = 0.018072",
        f"sensitivity_per_kpa = {bad}",
    )
    _refused_before_anything_moves(
        store, tmp_path, "pressure-sensor-sim-0001.toml", "sensitivity_per_kpa", "0.0171..0.0189"
    )


@pytest.mark.parametrize(
    ("name", "old", "new", "field"),
    [
        ("pressure-sensor-sim-0001.toml", "offset_fraction = 0.0424", "offset_fraction = 0.2",
         "offset_fraction"),
        ("deflection-sim-0001.toml", "sensitivity_nm_per_v = 666.6667",
         "sensitivity_nm_per_v = -666.6667", "sensitivity_nm_per_v"),
        ("aero-sim-0001.toml", "rise_slope_um_per_kpa = 0.333333",
         "rise_slope_um_per_kpa = -0.333333", "rise_slope_um_per_kpa"),
        ("stage-sim-0001.toml", "x_scale = 1.0\n", "x_scale = 2.0\n", "x_scale"),
        ("deflection-sim-0001.toml", "uncertainty_nm_per_v = 0.5", "uncertainty_nm_per_v = -0.5",
         "uncertainty_nm_per_v"),
    ],
)  # fmt: skip
def test_every_kind_is_checked_against_its_band(store, name, old, new, field):
    path = _edit(store, name, old, new)
    with pytest.raises(CalibrationError) as caught:
        read_record(path)
    assert str(path) in str(caught.value) and field in str(caught.value)


@pytest.mark.skipif(not hasattr(__import__("os"), "mkfifo"), reason="needs FIFOs (POSIX)")
def test_a_fifo_named_like_a_record_is_refused_not_read_for_ever(store, tmp_path):
    """A FIFO blocks whoever opens it for reading until a writer comes: `rig sweep` hung
    before it started, and SIGTERM could not end it."""
    import os

    from tests.conftest import run_rig

    os.mkfifo(store / "zz-not-a-record.toml")
    done = run_rig(
        "sweep", "--stop", "1kPa", "--calibration-dir", str(store), "--out", str(tmp_path),
        timeout=60,  # answered in about a second; before, never
    )  # fmt: skip
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("\n") == 1, done.stderr
    assert "zz-not-a-record.toml: not a regular file" in done.stderr
    assert not list(tmp_path.glob("*.h5"))


@pytest.mark.skipif(not hasattr(__import__("os"), "mkfifo"), reason="needs FIFOs (POSIX)")
@pytest.mark.parametrize("command", [("sweep", "--config"), ("queue",)])
def test_a_fifo_or_a_device_given_as_the_config_or_queue_is_refused(tmp_path, command):
    """The same read, by another way in: `--config x.toml` and `rig queue x.toml` blocked
    in open() for good on a FIFO, and read /dev/zero until the memory ran out."""
    import os

    from tests.conftest import run_rig

    fifo = tmp_path / "x.toml"
    os.mkfifo(fifo)
    for given in (fifo, Path("/dev/zero")):
        done = run_rig(*command, str(given), "--out", str(tmp_path), timeout=60)
        assert done.returncode == 2, done.stderr
        assert done.stderr.count("\n") == 1, done.stderr
        assert f"{given} is not a regular file" in done.stderr
    assert not list(tmp_path.glob("*.h5"))


def test_a_record_file_too_large_to_be_one_is_refused(store):
    path = store / "zz-huge.toml"
    path.write_text("# padding\n" * 200_000)
    with pytest.raises(CalibrationError, match="too large for a record"):
        read_record(path)
