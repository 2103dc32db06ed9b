"""Each procedure recovers the simulated world's true value within its own uncertainty.

The uncertainties are expanded (k = 3); a second seed must still fall inside, which is
what makes the uncertainty honest rather than fitted to one run.
"""

import numpy as np
import pytest

from calibration.records import shipped_dir, store_for
from rig.calibrations.aero import aero_values, run_aero
from rig.calibrations.fits import fit_lift_off, mean_of_blocks
from rig.calibrations.pressure_zero import run_pressure_zero
from rig.commands.calibrate import AERO_PARAMETERS
from rig.config import load_config
from rig.parameters import parse_all
from sim_backends.cantilever.parameters import TABLE_1
from sim_backends.lever_quasistatic import QuasiStaticLeverParameters
from sim_backends.pressure_sensor import PressureSensorParameters
from tests.conftest import run_rig, sim_config


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pressure_zero_recovers_the_sensor_offset(tmp_path, seed):
    outcome = run_pressure_zero(load_config(), 1.0, tmp_path, seed=seed)
    assert outcome.status == "complete", outcome.error
    values = outcome.result
    truth = PressureSensorParameters()
    # the world's offset is 0.20 V nominal + 12 mV at the measured supply: Vout/Vs
    true_fraction = 0.04 + truth.offset_error_v / values["supply_v"]
    assert abs(values["offset_fraction"] - true_fraction) <= values["offset_uncertainty_fraction"]
    assert values["offset_uncertainty_fraction"] < 1e-4  # and it is a useful uncertainty


def test_pressure_zero_refuses_a_line_under_pressure(tmp_path):
    config = sim_config(**{"[sim.faults]\n": '[sim.faults]\npump_stuck_on_at = "0s"\n'})
    outcome = run_pressure_zero(config, 1.0, tmp_path)
    assert outcome.status == "failed"


@pytest.mark.parametrize("seed", [0, 5])
def test_aero_recovers_slope_and_lift_off(tmp_path, seed):
    values = parse_all(AERO_PARAMETERS, {"dwell": "0.5s"})
    outcome = run_aero(load_config(), values, tmp_path, seed=seed)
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
    folder = tmp_path / "cal"
    for path in shipped_dir().glob("*.toml"):
        folder.mkdir(exist_ok=True)
        (folder / path.name).write_text(path.read_text())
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
