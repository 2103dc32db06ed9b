"""Every procedure judges its own fit before its record may become current.

The issue's reproduction first: `rig calibrate aero --stop 16kPa --step 2kPa` passes the
lift-off with only two steps above it; a straight line through the rise and the fall
gave a factor of 2.33 ± 1.21 (truth 3.45) that became current. Now it is refused, the run
file is kept, and the record current before stays current; `--keep-anyway` stores it as
rejected, never current. Then the store's own judgements (reject, pin, unpin), and the
force curve on the hard reference against the world's pickup gain.
"""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import pytest

from calibration.records import CalibrationError, CalibrationStore
from rig.calibrations import deflection
from rig.config import load_config
from rig.parameters import parse_all
from rig.protocols import pressure_sweep
from sim_backends.sample import HARD_REFERENCE_CONTACT_STIFFNESS_N_PER_M
from tests.conftest import copy_of_shipped_records, run_protocol, run_rig, run_sweep


def _current(folder: Path) -> dict[str, str]:
    shown = run_rig("calibrate", "show", "--calibration-dir", str(folder), "--json")
    assert shown.returncode == 0, shown.stderr
    return {r["slot"]: r["id"] for r in json.loads(shown.stdout)["records"] if r["matches_config"]}


def _aero(tmp_path, folder, *extra):
    return run_rig(
        "calibrate", "aero", "--stop", "16kPa", "--step", "2kPa", "--dwell", "0.5s", *extra,
        "--calibration-dir", str(folder), "--out", str(tmp_path / "runs"),
    )  # fmt: skip


def test_the_issues_aero_sweep_is_refused_and_the_previous_record_stays_current(tmp_path):
    folder = copy_of_shipped_records(tmp_path / "cal")
    before = _current(folder)["aero"]
    files = sorted(p.name for p in folder.glob("*.toml"))
    done = _aero(tmp_path, folder)
    assert done.returncode == 1
    failed = [line for line in done.stderr.splitlines() if "run failed" in line]
    assert len(failed) == 1, done.stderr
    assert "lift-off not resolved" in failed[0] and "12 kPa" in failed[0]
    assert "sweep to at least 18 kPa" in failed[0]
    assert "--keep-anyway" in failed[0]
    runs = list((tmp_path / "runs").glob("calibrate-aero-*.h5"))
    assert len(runs) == 1 and str(runs[0].name) in failed[0]  # the run file is kept
    with h5py.File(runs[0], "r") as f:
        assert f.attrs["status"] == "complete"  # the sweep itself was fine
    assert sorted(p.name for p in folder.glob("*.toml")) == files  # nothing stored
    assert _current(folder)["aero"] == before


def test_keep_anyway_stores_it_as_rejected_never_current(tmp_path):
    # a stage line of 6 µm holds 3 rising edges: too few for a pitch worth a record
    folder = copy_of_shipped_records(tmp_path / "cal")
    before = _current(folder)["stage"]
    done = run_rig(
        "calibrate", "stage", "--length", "6um", "--keep-anyway",
        "--calibration-dir", str(folder), "--out", str(tmp_path / "runs"),
    )  # fmt: skip
    assert done.returncode == 1
    assert "stored as rejected record" in done.stderr and "never current" in done.stderr
    store = CalibrationStore(folder)
    rejected = [r for r in store.records("stage") if r.record.get("status") == "rejected"]
    assert len(rejected) == 1
    record = rejected[0]
    assert record.record["rejected_reason"].startswith("points: 3 rising edges (at least 5)")
    assert record.tables["judgement"]["points"]["passed"] is False
    assert record.tables["judgement"]["band"]["passed"] is True
    assert record.record["supersedes"] == ""
    assert _current(folder)["stage"] == before
    assert store.standing().rejected[record.id] == record.record["rejected_reason"]
    history = run_rig("calibrate", "show", "--history", "--calibration-dir", str(folder))
    assert f"stage: {record.id}" in history.stdout and "[REJECTED]" in history.stdout


def test_reject_pin_and_unpin_are_actions_beside_the_records(tmp_path):
    folder = copy_of_shipped_records(tmp_path / "cal")
    store = CalibrationStore(folder)
    made = run_rig(
        "calibrate", "pressure-zero", "--duration", "0.5s", "--calibration-dir", str(folder),
        "--out", str(tmp_path / "runs"), "--json",
    )  # fmt: skip
    assert made.returncode == 0, made.stderr
    newest = json.loads(made.stdout)["record"]["id"]
    shipped = "pressure-sensor-sim-0001"
    files = sorted(p.name for p in folder.glob("*.toml"))

    def store_command(*args):
        return run_rig("calibrate", *args, "--calibration-dir", str(folder))

    assert store_command("pin", shipped, "--reason", "compare with the old zero").returncode == 0
    assert _current(folder)["pressure-sensor"] == shipped  # pinned, though older
    assert store_command("unpin", shipped).returncode == 0
    assert _current(folder)["pressure-sensor"] == newest

    assert store_command("reject", newest).returncode == 2  # a reason is required
    with pytest.raises(CalibrationError, match="no record 'no-such-record'"):
        store.act("reject", "no-such-record", "x")
    done = store_command("reject", newest, "--reason", "the line was not vented")
    assert done.returncode == 0, done.stderr
    assert _current(folder)["pressure-sensor"] == shipped
    assert store.standing().rejected[newest] == "the line was not vented"
    # a rejected record is never used by a run
    values = parse_all(pressure_sweep.PARAMETERS, {"stop": "1kPa", "dwell": "0.1s"})
    sweep = run_sweep(load_config(), values, tmp_path / "sweep.h5", calibration_dir=folder)
    assert sweep.status == "complete", sweep.error
    with h5py.File(sweep.path, "r") as f:
        used = json.loads(f.attrs["calibration_json"])
    assert used["pressure-sensor"]["record"]["id"] == shipped
    assert sorted(p.name for p in folder.glob("*.toml")) == files  # no record touched
    # a rejected record stays rejected: pinning or unpinning it is refused, not "done"
    for action in ("pin", "unpin", "reject"):
        again = store_command(action, newest, "--reason", "try again")
        assert again.returncode == 2
        assert f"{newest} is rejected (the line was not vented) and stays so" in again.stderr
    assert "is not pinned" in store_command("unpin", shipped).stderr
    actions = sorted(p.name for p in (folder / "actions").glob("*.toml"))
    assert [a.split("-")[1] for a in actions] == ["pin", "unpin", "reject"]
    shown = store_command("show", "--history")
    assert "store actions" in shown.stdout and "the line was not vented" in shown.stdout
    assert f"pressure-sensor: {newest}" in shown.stdout and "[REJECTED]" in shown.stdout


@pytest.mark.parametrize("seed", [0, 2])
def test_the_hard_reference_gives_the_pickups_free_lever_gain(tmp_path, seed):
    """The world's pickup: 1.5 V/µm of lever motion, 666.67 nm/V. On the hard reference
    (contact stiffness 1 MN/m against the stiff model lever's 411 N/m tip stiffness) the
    lever takes all but 0.04 % of the Z travel, below the record's uncertainty."""
    truth = 1e9 / 1.5e6
    outcome = run_protocol(deflection.MEASUREMENT, load_config(), tmp_path, seed=seed)
    assert outcome.status == "complete", outcome.error
    values = deflection.compliance_corrected(
        outcome.result, 40.0, HARD_REFERENCE_CONTACT_STIFFNESS_N_PER_M
    )
    compliance = 411.0 / HARD_REFERENCE_CONTACT_STIFFNESS_N_PER_M
    assert compliance < values["uncertainty_nm_per_v"] / values["sensitivity_nm_per_v"] / 3
    assert abs(values["sensitivity_nm_per_v"] - truth) <= values["uncertainty_nm_per_v"]
    assert values["contact_compliance_correction"] == pytest.approx(4e-5)
    checks = deflection.judge({**outcome.result, **values})
    assert all(c.passed for c in checks), checks


def test_a_curved_contact_part_fails_the_residual_check():
    good = {
        "contact_samples_extend": 20_000, "contact_samples_retract": 19_000,
        "fit_residual_rms_v": 0.0015, "pickup_noise_rms_v": 0.0015,
        "sensitivity_nm_per_v": 667.0, "uncertainty_nm_per_v": 1.8,
    }  # fmt: skip
    assert all(c.passed for c in deflection.judge(good))
    curved = {**good, "fit_residual_rms_v": 0.006}  # a pickup past its linear zone
    assert {c.name for c in deflection.judge(curved) if not c.passed} == {"residual"}
    few = {**good, "contact_samples_retract": 40}  # the tip lost contact on the way back
    assert {c.name for c in deflection.judge(few) if not c.passed} == {"points"}
