"""The `rig` preset: the installed lever and duct from the calibration records of a store,
and the study file that names them. Records are written by CalibrationStore.write into a
fresh store, as a procedure would."""

from __future__ import annotations

import json
from datetime import UTC, datetime, timedelta

import h5py
import numpy as np
import pytest

from calibration.records import CalibrationStore
from rig.cli import main
from rig.envelope.rig_lever import rig_lever
from rig.errors import UsageError
from sim_backends.cantilever import eigen_summary, free_tip_stiffness_n_per_m
from sim_backends.cantilever.parameters import TABLE_1

STIFF = {"cantilever": "sim-NCHV-stiff", "holder": "sim-holder-duct-0.2mm"}
SOFT = {"cantilever": "sim-CONTR-soft", "holder": "sim-holder-duct-0.2mm"}
START = datetime.now(UTC) - timedelta(hours=1)  # records are refused from the future


def _aero(store, components, factor, slope, when, **extra):
    values = {
        "rise_slope_um_per_kpa": slope,
        "rise_slope_uncertainty_um_per_kpa": 0.002,
        "effective_pressure_factor": factor,
        "effective_pressure_factor_uncertainty": 0.02,
        **extra,
    }
    return store.write(
        "aero", values, rig="test rig", components=components, method="test sweep", now=when
    )


def _thermal(store, components, spring, resonance, when):
    values = {
        "resonance_hz": resonance,
        "resonance_uncertainty_hz": 200.0,
        "quality_factor": 450.0,
        "quality_factor_uncertainty": 20.0,
        "spring_constant_n_per_m": spring,
        "spring_constant_uncertainty_n_per_m": 2.0,
        "temperature_k": 296.0,
        "psd_fit_residual": 0.01,
    }
    return store.write(
        "thermal", values, rig="test rig", components={"cantilever": components["cantilever"]},
        method="thermal tune", now=when,
    )  # fmt: skip


@pytest.fixture
def store(tmp_path):
    store = CalibrationStore(tmp_path / "records")
    _aero(store, STIFF, 3.0, 0.30, START)
    _aero(store, SOFT, 0.59, 66.8, START + timedelta(minutes=1), spring_constant_n_per_m=0.2)
    _thermal(store, SOFT, 0.25, 14e3, START + timedelta(minutes=2))
    return store


def test_the_newest_records_made_with_the_lever_make_its_model(store):
    newest_aero = _aero(store, STIFF, 3.453, 0.3333, START + timedelta(minutes=5))
    thermal = _thermal(store, STIFF, 42.0, 310e3, START + timedelta(minutes=6))
    lever = rig_lever("stiff", store, STIFF)
    assert (lever.aero_record, lever.thermal_record) == (newest_aero.id, thermal.id)
    assert lever.records == [newest_aero.id, thermal.id]
    params = lever.parameters()
    # the measured lever: its spring constant is the model's tip stiffness, its resonance
    # the first free mode (A12 as printed, Table 1's geometry)
    assert free_tip_stiffness_n_per_m(params) == pytest.approx(42.0, rel=1e-9)
    assert eigen_summary(params).free_frequencies_hz[0] == pytest.approx(310e3, rel=1e-9)
    assert (params.length_m, params.width_m) == (117e-6, 33e-6)
    # the tuned preset's rules on it: k0 = 10 K_tip, F2 = k x 10 nm, alpha 9e-7 s
    assert params.contact_stiffness_n_per_m == pytest.approx(420.0)
    assert params.clamping_force_n == pytest.approx(42.0 * 10e-9)
    assert params.alpha_s == 9e-7
    # the air: force per line pascal k x slope (the sweep's displacement, the thermal k),
    # over the factor that turns line into effective pressure
    assert params.air_area_m2 == pytest.approx(42.0 * 0.3333e-9 / 3.453, rel=1e-12)
    row = TABLE_1["stiff"]
    assert lever.air_force_scale == pytest.approx(
        params.air_area_m2 / (row.width_m * row.length_m), rel=1e-12
    )


def test_without_a_thermal_tune_the_lever_is_table_1s(store):
    lever = rig_lever("stiff", store, STIFF)
    assert lever.thermal_record == ""
    assert np.isnan(lever.resonance_hz)
    params = lever.parameters()
    tuned_k_tip = free_tip_stiffness_n_per_m(params)
    assert tuned_k_tip == pytest.approx(410.8, rel=1e-3)  # A12's, as the tuned preset
    # the aero record's spring constant is Table 1's when it names none: the plan area back
    assert params.air_area_m2 == pytest.approx(40.0 * 0.30e-9 / 3.0, rel=1e-12)


def test_a_record_of_another_lever_is_not_taken(store, tmp_path):
    soft = rig_lever("soft", store, SOFT)
    assert soft.spring_constant_n_per_m == 0.25  # its own thermal tune
    empty = CalibrationStore(tmp_path / "other")
    _aero(empty, SOFT, 0.59, 66.8, START)
    with pytest.raises(UsageError, match="no aero record made with the lever 'sim-NCHV-stiff'"):
        rig_lever("stiff", empty, STIFF)


def test_the_study_file_names_the_records_it_used(store, tmp_path, capsys):
    thermal = _thermal(store, STIFF, 42.0, 310e3, START + timedelta(minutes=6))
    aero = rig_lever("stiff", store, STIFF).aero_record
    out = tmp_path / "rig.h5"
    code = main(
        [
            "envelope", "--preset", "rig", "--cantilever", "stiff",
            "--calibration-dir", str(store.directory), "--pressures", "0, 60 Pa",
            "--speeds", "1mm/s..20mm/s", "--map-speeds", "4", "--periods", "1",
            "--criteria", "bounce-rms", "--workers", "1", "--out", str(out), "--json",
        ]
    )  # fmt: skip
    captured = capsys.readouterr()
    assert code == 0, captured.err
    result = json.loads(captured.out)
    (lever,) = result["rig_levers"]
    assert (lever["aero_record"], lever["thermal_record"]) == (aero, thermal.id)
    assert {c["preset"] for c in result["cases"]} == {"rig"}
    with h5py.File(out, "r") as f:
        assert f["entry/study"].attrs["calibration_records"] == f"{aero}, {thermal.id}"
        stored = json.loads(f.attrs["study_json"])["rig_levers"][0]
        assert stored["changes"] == lever["changes"]
        assert "critical_speed_stiff_rig" in f["entry"]
    # resumed with other records current, it is another study: refused
    _thermal(store, STIFF, 45.0, 300e3, START + timedelta(minutes=7))
    code = main(
        [
            "envelope", "--preset", "rig", "--cantilever", "stiff",
            "--calibration-dir", str(store.directory), "--pressures", "0, 60 Pa",
            "--speeds", "1mm/s..20mm/s", "--map-speeds", "4", "--periods", "1",
            "--criteria", "bounce-rms", "--workers", "1", "--out", str(out), "--resume",
        ]
    )  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and "holds a different study" in err
    assert "(rig_levers: the file has " in err  # what differs, by name
    assert "pressures_pa" not in err  # and only that


def test_a_rejected_record_is_never_taken_and_the_one_before_it_is(store):
    from calibration.standing import write_action

    before = rig_lever("stiff", store, STIFF).aero_record
    newer = _aero(store, STIFF, 3.453, 0.3333, START + timedelta(minutes=5))
    assert rig_lever("stiff", store, STIFF).aero_record == newer.id
    write_action(store.directory, "reject", newer.id, "the fit was wrong")
    lever = rig_lever("stiff", store, STIFF)
    assert lever.aero_record == before  # as a run takes it: the rejected one left out
    assert lever.effective_pressure_factor == 3.0
