"""`rig envelope --measure` on the simulated rig: a ladder of real scans judged by the
contact-loss detector, beside the modelled critical speed."""

from __future__ import annotations

import json

import h5py

from rig.cli import main


def test_measured_ladder_on_the_simulated_rig(tmp_path, capsys):
    out = tmp_path / "measured.h5"
    # two rungs: 0.5 mm/s (the tuned stiff lever keeps contact: docs/model.md, Fig. 8-9a) and
    # 5 mm/s (it loses it at every fall: Fig. 9a shows it at 11.2 mm/s)
    code = main(
        [
            "envelope", "--measure", "--cantilever", "stiff", "--pressures", "0 Pa",
            "--speeds", "0.5mm/s..5mm/s", "--map-speeds", "2", "--periods", "2",
            "--workers", "1", "--seed", "3", "--out", str(out), "--json",
        ]
    )  # fmt: skip
    captured = capsys.readouterr()
    assert code == 0, captured.err
    result = json.loads(captured.out)
    (row,) = result["measured"]
    assert row["preset"] == "tuned"  # the simulated rig's tip
    verdicts = [r["contact_lost"] for r in row["rungs"]]
    assert verdicts == [False, True]  # the last rung: nothing above it to confirm a loss
    assert row["first_lost_m_per_s"] == row["rungs"][1]["speed_m_per_s"]
    assert row["measured_critical_speed_m_per_s"] == row["rungs"][0]["speed_m_per_s"]
    # each rung's verdict is the detector's, as recorded in that scan's own run file
    for rung in row["rungs"]:
        with h5py.File(rung["run_file"], "r") as f:
            assert f.attrs["status"] == "complete"
            analysis = json.loads(f.attrs["analysis_json"])
        assert analysis["passes"][0]["first_line"]["contact_lost"] == rung["contact_lost"]
    model = row["modelled_critical_speed_m_per_s"]
    assert 0.5e-3 < model < 5e-3
    assert row["agree_within_one_step"]  # a rung here is x10: the coarsest possible check
    with h5py.File(out, "r") as f:
        stored = json.loads(f["entry/comparison/measured_json"][()])
    assert stored[0]["measured_critical_speed_m_per_s"] == row["measured_critical_speed_m_per_s"]
