"""Which records a run may use: missing, other components, too old, and the override."""

from datetime import UTC, datetime, timedelta

import h5py
import pytest

from calibration.records import CalibrationStore
from rig.engine.calibration import select_records
from rig.errors import UsageError
from rig.parameters import parse_all
from rig.protocols import pressure_sweep
from tests.conftest import copy_of_shipped_records, run_sweep, sim_config

NEEDED = ("pressure-sensor", "deflection")
OTHER_LEVER = {'cantilever = "sim-NCHV-stiff"': 'cantilever = "NCHV serial 999"'}


def copy_of_shipped(tmp_path):
    return copy_of_shipped_records(tmp_path / "cal")


def test_matching_records_are_used_without_warnings():
    use = select_records(sim_config(), NEEDED, backend="sim")
    assert set(use.records) == set(NEEDED) and not use.warnings


def test_a_missing_record_is_refused(tmp_path):
    folder = copy_of_shipped(tmp_path)
    for path in folder.glob("*.toml"):
        if not path.name.startswith("pressure-sensor"):  # records built on deflection go too
            path.unlink()
    with pytest.raises(UsageError, match="no deflection calibration record.*rig calibrate"):
        select_records(sim_config(), NEEDED, backend="sim", calibration_dir=folder)


def test_other_components_refused_on_hardware(tmp_path):
    with pytest.raises(UsageError, match="made with cantilever 'sim-NCHV-stiff'.*--accept"):
        select_records(
            sim_config(**OTHER_LEVER),
            NEEDED,
            backend="nidaqmx",
            calibration_dir=copy_of_shipped(tmp_path),
        )


def test_other_components_with_override_on_hardware_is_recorded(tmp_path):
    use = select_records(
        sim_config(**OTHER_LEVER),
        NEEDED,
        backend="nidaqmx",
        accept_calibration=True,
        calibration_dir=copy_of_shipped(tmp_path),
    )
    assert use.overrides and "NCHV serial 999" in use.overrides[0]


def test_other_components_on_the_simulated_rig_warn():
    use = select_records(sim_config(**OTHER_LEVER), NEEDED, backend="sim")
    assert use.warnings and not use.overrides


def test_an_old_record_warns(tmp_path):
    config = sim_config(**{'calibration_max_age = "3650 day"': 'calibration_max_age = "30 day"'})
    later = datetime(2026, 12, 14, tzinfo=UTC) + timedelta(days=45)
    use = select_records(config, NEEDED, backend="sim", now=later)
    assert any("45 days old" in w for w in use.warnings)
    store = CalibrationStore(copy_of_shipped(tmp_path))
    store.write(
        "deflection",
        {"sensitivity_nm_per_v": 666.7, "uncertainty_nm_per_v": 1.0},
        rig="sim",
        components=config["components"],
        method="fresh",
        sensitivity="free-lever",
        now=later,
    )
    use = select_records(config, NEEDED, backend="sim", calibration_dir=store.directory, now=later)
    assert not any("deflection" in w for w in use.warnings)  # the new record is current


def test_the_run_file_records_the_override_and_embeds_the_records(tmp_path):
    values = parse_all(pressure_sweep.PARAMETERS, {"stop": "1kPa", "dwell": "0.2s"})
    outcome = run_sweep(
        sim_config(**OTHER_LEVER), values, tmp_path / "run.h5", accept_calibration=True
    )
    assert outcome.status == "complete"
    with h5py.File(outcome.path, "r") as f:
        assert "NCHV serial 999" in f.attrs["calibration_overrides"]
        assert "deflection-sim-0001" in f.attrs["calibration_json"]
        assert "sensitivity_nm_per_v" in f.attrs["calibration_json"]


STIFF_AERO, SOFT_AERO = "aero-sim-0001", "aero-20261216T051507230497Z"  # both shipped
AERO = ("pressure-sensor", "aero")


def aero_record(folder, lever, *, backend="sim", now=None):
    use = select_records(
        sim_config(),
        AERO,
        backend=backend,
        calibration_dir=folder,
        world_overrides={"cantilever": lever},
        now=now,
    )
    assert not any("aero" in w for w in use.warnings + use.overrides)
    return use.records["aero"]


def test_each_lever_takes_the_newest_aero_record_made_with_it(tmp_path):
    folder = copy_of_shipped(tmp_path)
    assert aero_record(folder, "stiff").id == STIFF_AERO
    assert aero_record(folder, "soft").id == SOFT_AERO  # newer, but not the stiff lever's
    store = CalibrationStore(folder)
    later = datetime.now(UTC)
    values = {"rise_slope_um_per_kpa": 0.33, "rise_slope_uncertainty_um_per_kpa": 0.002}
    stiff = store.write(
        "aero", {**values, "effective_pressure_factor": 3.40}, rig="sim",
        components=sim_config()["components"], method="newer stiff", now=later,
    )  # fmt: skip
    assert stiff.record["supersedes"] == STIFF_AERO  # the stiff lever's, not the soft one
    assert aero_record(folder, "stiff", now=later).id == stiff.id
    assert aero_record(folder, "soft", now=later).id == SOFT_AERO
    soft_components = {**sim_config()["components"], "cantilever": "sim-CONTR-soft"}
    soft = store.write(
        "aero", {**values, "effective_pressure_factor": 0.60}, rig="sim",
        components=soft_components, method="newer soft", now=later + timedelta(seconds=1),
    )  # fmt: skip
    assert soft.record["supersedes"] == SOFT_AERO
    assert aero_record(folder, "soft", now=later + timedelta(seconds=2)).id == soft.id
    assert aero_record(folder, "stiff", now=later + timedelta(seconds=2)).id == stiff.id


def test_on_hardware_the_config_says_which_lever_is_installed(tmp_path):
    # a world override means nothing on a real rig: the config names sim-NCHV-stiff
    assert aero_record(copy_of_shipped(tmp_path), "soft", backend="nidaqmx").id == STIFF_AERO


def test_a_lever_without_its_own_record_falls_back_with_the_mismatch_rules(tmp_path):
    folder = copy_of_shipped(tmp_path)
    (folder / f"{SOFT_AERO}.toml").unlink()
    use = select_records(
        sim_config(), AERO, backend="sim", calibration_dir=folder,
        world_overrides={"cantilever": "soft"},
    )  # fmt: skip
    assert use.records["aero"].id == STIFF_AERO
    assert any("simulated world holds 'sim-CONTR-soft'" in w for w in use.warnings)


PRESSURE_SENSOR_VALUES = {
    "offset_fraction": 0.0424,
    "sensitivity_per_kpa": 0.018072,
    "offset_uncertainty_fraction": 1e-5,
    "span_uncertainty_fraction": 0.001,
    "supply_v": 5.0,
}


def test_a_record_made_by_a_procedure_never_stands_in_for_another_lever(tmp_path):
    """The rehearsal's case: the stiff lever's aero record rejected, the soft lever's (0.65
    against 3.44) would blow 5x the air asked. A simulated rig refuses it as a real one does;
    only the shipped records (no procedure made them) stand in, with a warning."""
    store = CalibrationStore(tmp_path / "own")
    soft = {**sim_config()["components"], "cantilever": "sim-CONTR-soft"}
    values = {"rise_slope_um_per_kpa": 66.8, "rise_slope_uncertainty_um_per_kpa": 0.3}
    for kind, record_values in (
        ("pressure-sensor", PRESSURE_SENSOR_VALUES),
        ("aero", {**values, "effective_pressure_factor": 0.65}),
    ):
        store.write(kind, record_values, rig="sim", components=soft, method="procedure")
    for backend in ("sim", "nidaqmx-sim"):
        with pytest.raises(UsageError, match="made with cantilever 'sim-CONTR-soft'.*recalibrate"):
            select_records(
                sim_config(), AERO, backend=backend, calibration_dir=store.directory,
                world_overrides={"cantilever": "stiff"},
            )  # fmt: skip
    use = select_records(
        sim_config(), AERO, backend="sim", calibration_dir=store.directory,
        world_overrides={"cantilever": "stiff"}, accept_calibration=True,
    )  # fmt: skip
    assert "sim-CONTR-soft" in use.overrides[0]  # the override is the user's, and recorded


@pytest.mark.parametrize(("lever", "record_id"), [("stiff", STIFF_AERO), ("soft", SOFT_AERO)])
def test_a_scan_uses_the_aero_record_of_its_lever(tmp_path, lever, record_id):
    import json

    from rig.protocols import grating_scan
    from tests.conftest import run_scan

    folder = copy_of_shipped(tmp_path)
    values = parse_all(grating_scan.PARAMETERS, {"pressure": "60Pa"})
    outcome = run_scan(
        sim_config(), values, tmp_path / "scan.h5", cantilever=lever, calibration_dir=folder
    )
    assert outcome.status == "complete", outcome.error
    factor = CalibrationStore(folder).by_id()[record_id].values["effective_pressure_factor"]
    with h5py.File(outcome.path, "r") as f:
        embedded = json.loads(f.attrs["calibration_json"])
        assert embedded["aero"]["record"]["id"] == record_id
        # 60 Pa at the lever: the line pressure its own factor asks for (soft 0.593)
        line_kpa = f["entry/scan/pass0"].attrs["line_pressure_kpa"]
        assert line_kpa == pytest.approx(60.0 / factor / 1e3, rel=1e-9)


def test_a_calibration_warning_is_printed_once(tmp_path):
    from tests.conftest import run_rig

    done = run_rig(
        "sweep", "--cantilever", "soft", "--stop", "0.02kPa", "--step", "0.01kPa",
        "--dwell", "0.2s", "--pace", "fast", "--out", str(tmp_path),
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    warned = [line for line in done.stderr.splitlines() if "warning: calibration:" in line]
    assert len(warned) == 1, done.stderr  # the shipped stiff-lever gain standing in
    assert "a shipped record of the simulated rig stands in" in warned[0]
