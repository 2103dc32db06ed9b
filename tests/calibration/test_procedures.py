"""Each procedure recovers the simulated world's true value within its own uncertainty.

The uncertainties are expanded (k = 3); a second seed must still fall inside, which is
what makes the uncertainty honest rather than fitted to one run.
"""

import numpy as np
import pytest

import rig
from calibration.records import CalibrationStore, store_for
from rig.analysis.fits import fit_lift_off, mean_of_blocks, on_a_stop
from rig.calibrations import aero, pressure_zero
from rig.calibrations.aero import aero_values
from rig.config import load_config
from sim_backends.cantilever.parameters import TABLE_1
from sim_backends.lever_quasistatic import QuasiStaticLeverParameters
from sim_backends.pressure_sensor import PressureSensorParameters
from tests.conftest import copy_of_shipped_records, run_protocol, run_rig, sim_config


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pressure_zero_recovers_the_sensor_offset(tmp_path, seed):
    outcome = run_protocol(
        pressure_zero.MEASUREMENT, load_config(), tmp_path, {"duration": "1s"}, seed=seed
    )
    assert outcome.status == "complete", outcome.error
    values = outcome.result
    truth = PressureSensorParameters()
    # the world's offset is 0.20 V nominal + 12 mV at the measured supply: Vout/Vs
    true_fraction = 0.04 + truth.offset_error_v / values["supply_v"]
    assert abs(values["offset_fraction"] - true_fraction) <= values["offset_uncertainty_fraction"]
    assert values["offset_uncertainty_fraction"] < 1e-4  # and it is a useful uncertainty


def test_pressure_zero_refuses_a_line_under_pressure(tmp_path):
    config = sim_config(**{"[sim.faults]\n": '[sim.faults]\npump_stuck_on_at = "0s"\n'})
    outcome = run_protocol(pressure_zero.MEASUREMENT, config, tmp_path, {"duration": "1s"})
    assert outcome.status == "failed"


@pytest.mark.parametrize("seed", [0, 5])
def test_aero_recovers_slope_and_lift_off(tmp_path, seed):
    given = {"dwell": "0.5s"}
    outcome = run_protocol(aero.MEASUREMENT, load_config(), tmp_path, given, seed=seed)
    assert outcome.status == "complete", outcome.error
    records = store_for(None).current()
    record, _ = aero_values(outcome.result, records, "stiff")
    lever = QuasiStaticLeverParameters()
    stiff_n_per_m = TABLE_1["stiff"].spring_constant_n_per_m  # the lever the world holds
    true_slope = lever.duct_effective_area_m2 / stiff_n_per_m * 1e9  # µm/kPa
    true_lift_kpa = lever.lift_onset_pressure_pa / 1e3
    assert (
        abs(record["rise_slope_um_per_kpa"] - true_slope)
        <= record["rise_slope_uncertainty_um_per_kpa"]
    )
    assert (
        abs(record["lift_off_pressure_kpa"] - true_lift_kpa) <= record["lift_off_uncertainty_kpa"]
    )
    # effective factor: the duct's effective area over the Table 1 plan area of the lever
    true_factor = lever.duct_effective_area_m2 / (117e-6 * 33e-6)
    assert (
        abs(record["effective_pressure_factor"] - true_factor)
        <= record["effective_pressure_factor_uncertainty"]
    )


def test_calibrate_commands_store_records_that_the_next_run_uses(tmp_path):
    folder = copy_of_shipped_records(tmp_path / "cal")
    done = run_rig(
        "calibrate",
        "pressure-zero",
        "--duration",
        "0.5s",
        "--out",
        str(tmp_path),
        "--calibration-dir",
        str(folder),
        "--json",
    )
    assert done.returncode == 0, done.stderr
    import json

    new = json.loads(done.stdout)
    assert new["record"]["supersedes"] == "pressure-sensor-sim-0001"
    with rig.open_run(new["run_file"]) as f:  # the run file says what the procedure was given
        assert f.parameters["duration_s"] == 0.5
    shown = run_rig("calibrate", "show", "--calibration-dir", str(folder), "--json")
    current = {r["kind"]: r["id"] for r in json.loads(shown.stdout)["records"]}
    assert current["pressure-sensor"] == new["record"]["id"]
    history = run_rig("calibrate", "show", "--calibration-dir", str(folder), "--history")
    listed = [line for line in history.stdout.splitlines() if line.startswith("pressure-sensor:")]
    assert len(listed) == 2  # one line per record; the chain below is indented


def test_block_mean_uncertainty_on_known_noise():
    # 400 blocks of N(0, 1) means: the standard uncertainty is 1/sqrt(400) = 0.05 (±10 %)
    rng = np.random.default_rng(4)
    estimate = mean_of_blocks(rng.standard_normal(400))
    assert estimate.standard_uncertainty == pytest.approx(0.05, rel=0.1)
    with pytest.raises(ValueError):
        mean_of_blocks(np.array([1.0, 2.0]))


def test_lift_off_fit_on_a_known_hinge():
    p = np.linspace(0, 20, 41)
    x = (p - 12.5) / 0.3
    d = 0.2 * p - (0.2 + 0.1) * 0.3 * (np.maximum(x, 0) + np.log1p(np.exp(-np.abs(x))))
    d += np.random.default_rng(1).normal(0, 0.003, p.size)
    fit = fit_lift_off(p, d)
    assert fit.rise_slope == pytest.approx(0.2, abs=3 * fit.rise_slope_u + 1e-9)
    assert fit.fall_slope == pytest.approx(-0.1, abs=3 * fit.fall_slope_u + 1e-9)
    assert fit.lift_off == pytest.approx(12.5, abs=3 * fit.lift_off_u + 1e-9)
    assert fit.lift_off_u < 0.1


def test_lift_off_fit_refuses_data_without_a_knee():
    p = np.linspace(0, 10, 11)
    with pytest.raises(ValueError, match="no lift-off"):
        fit_lift_off(p, 0.3 * p)


SOFT_RANGE = ("--stop", "0.08kPa", "--step", "0.005kPa")


def soft_world_factor() -> float:
    """The simulated world's own factor for the soft lever: duct area / its plan area."""
    row = TABLE_1["soft"]
    return QuasiStaticLeverParameters().duct_effective_area_m2 / (row.length_m * row.width_m)


def copy_of_shipped(tmp_path):
    return copy_of_shipped_records(tmp_path / "cal")


def calibrate_aero(tmp_path, folder, *args: str):
    import json

    done = run_rig(
        "calibrate", "aero", *args, "--dwell", "0.5s",
        "--out", str(tmp_path / "runs"), "--calibration-dir", str(folder), "--json",
    )  # fmt: skip
    return done, (json.loads(done.stdout) if done.returncode == 0 else None)


@pytest.mark.parametrize("backend", ["sim", "nidaqmx-sim"])
def test_aero_on_the_soft_lever_recovers_the_worlds_factor(tmp_path, backend):
    import h5py

    folder = copy_of_shipped(tmp_path)
    done, new = calibrate_aero(
        tmp_path, folder, "--cantilever", "soft", *SOFT_RANGE, "--backend", backend
    )
    assert done.returncode == 0, done.stderr
    values, record = new["values"], new["record"]
    truth = soft_world_factor()  # 0.593
    assert values["effective_pressure_factor"] == pytest.approx(truth, rel=0.02)
    assert (
        abs(values["effective_pressure_factor"] - truth)
        <= values["effective_pressure_factor_uncertainty"]
    )
    assert values["spring_constant_n_per_m"] == 0.2
    assert "lift_off_pressure_kpa" not in values  # the soft lever has none below the glass
    assert values["lift_off_not_reached_below_kpa"] == pytest.approx(0.08, abs=0.002)
    assert record["components"]["cantilever"] == "sim-CONTR-soft"  # the lever the world held
    with h5py.File(record["source_run"], "r") as f:  # the run file it came from
        assert f.attrs["status"] == "complete"
        assert f.attrs["run_uid"] == record["source_run_uid"]
    stored = CalibrationStore(folder).by_id()[record["id"]]
    assert stored.values["effective_pressure_factor"] == values["effective_pressure_factor"]


def test_a_soft_sweep_past_its_stop_leaves_the_stopped_steps_out(tmp_path):
    given = {"stop": "0.2kPa", "step": "0.01kPa", "dwell": "0.5s", "cantilever": "soft"}
    outcome = run_protocol(aero.MEASUREMENT, load_config(), tmp_path, given, seed=3)
    assert outcome.status == "complete", outcome.error
    record, fit = aero_values(outcome.result, store_for(None).current(), "soft")
    # 67 µm/kPa: past the pickup's 6 µm from 0.09 kPa, on the glass from 0.12 kPa
    assert record["steps_on_stop"] >= 11 and record["stop_from_kpa"] <= 0.1
    assert fit.pressure_kpa.max() < 0.095
    assert record["effective_pressure_factor"] == pytest.approx(soft_world_factor(), rel=0.02)


def test_the_default_aero_sweep_on_the_soft_lever_is_one_clear_error(tmp_path):
    folder = copy_of_shipped(tmp_path)
    before = sorted(p.name for p in folder.glob("*.toml"))
    done, _ = calibrate_aero(tmp_path, folder, "--cantilever", "soft")
    assert done.returncode != 0
    failed = [line for line in done.stderr.splitlines() if "run failed" in line]
    assert len(failed) == 1, done.stderr
    assert "no aero calibration stored" in failed[0] and "on a stop" in failed[0]
    assert "--cantilever soft --stop 0.08kPa --step 0.005kPa" in failed[0]
    assert sorted(p.name for p in folder.glob("*.toml")) == before  # no record written


def test_steps_on_a_stop_are_a_plateau_at_the_top_not_a_knee():
    p = np.linspace(0, 0.2, 21)
    d = np.minimum(66.7 * p, 6.0)
    assert on_a_stop(p, d, 0.005).tolist() == (p >= 0.09 - 1e-12).tolist()
    assert not on_a_stop(p, 66.7 * p, 0.005).any()  # a straight rise: its top is no stop
    x = (p * 100 - 12.5) / 0.3  # the stiff lever's knee, on a 0..20 kPa scale
    knee = 0.2 * p * 100 - 0.3 * 0.3 * (np.maximum(x, 0) + np.log1p(np.exp(-np.abs(x))))
    assert not on_a_stop(p, knee, 0.005).any()
