"""Calibration records: reading, supersession, history, and errors naming file and field."""

from datetime import UTC, datetime, timedelta

import pytest

from calibration.records import (
    IN_CONTACT,
    KINDS,
    CalibrationError,
    CalibrationStore,
    read_record,
    shipped_dir,
    store_for,
)

COMPONENTS = {
    "pressure_sensor": "MPXV5050GP #1",
    "cantilever": "NCHV 12345",
    "holder": "holder #2",
    "stage": "Nano-M350 2701",
}
DEFLECTION = {"sensitivity_nm_per_v": 650.0, "uncertainty_nm_per_v": 2.0}


def write(store, kind="deflection", values=DEFLECTION, when=None, **kw):
    if kind == "deflection":
        kw.setdefault("sensitivity", "free-lever")
    return store.write(
        kind, values, rig="test rig", components=COMPONENTS, method="test", now=when, **kw
    )


def test_shipped_records_cover_every_kind_and_are_valid():
    current = CalibrationStore(shipped_dir(), read_only=True).current()
    # both deflection sensitivities: the free-lever gain (sweeps) and in contact (scans);
    # no thermal tune: the simulated rig holds the stiff lever, whose ~300 kHz resonance
    # the 200 kS/s input cannot resolve (the lab makes one for a soft lever)
    assert set(current) == (set(KINDS) - {"thermal"}) | {IN_CONTACT}
    for record in current.values():
        assert record.components  # each says what it was made with


def test_a_new_record_supersedes_and_the_history_stays(tmp_path):
    store = CalibrationStore(tmp_path)
    t0 = datetime(2026, 12, 1, tzinfo=UTC)
    first = write(store, when=t0)
    second = write(
        store, values={**DEFLECTION, "sensitivity_nm_per_v": 655.0}, when=t0 + timedelta(days=1)
    )
    assert second.record["supersedes"] == first.id
    assert store.current()["deflection"].id == second.id
    assert [r.id for r in store.history("deflection")] == [first.id, second.id]
    assert read_record(tmp_path / f"{first.id}.toml").values["sensitivity_nm_per_v"] == 650.0


def test_records_are_never_overwritten(tmp_path):
    store = CalibrationStore(tmp_path)
    when = datetime(2026, 12, 1, tzinfo=UTC)
    write(store, when=when)
    with pytest.raises(FileExistsError):
        write(store, when=when)  # same instant, same file name: refused, not replaced


def test_the_shipped_folder_is_read_only():
    with pytest.raises(CalibrationError, match="read-only"):
        write(CalibrationStore(shipped_dir(), read_only=True))
    with pytest.raises(CalibrationError, match="installed shipped records"):
        store_for(shipped_dir())


def test_writing_without_a_folder_starts_from_the_shipped_history(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    store = store_for(None)
    assert store.current()["deflection"].id == "deflection-sim-0001"  # read before any write
    assert not (tmp_path / "calibration-records").exists()
    shipped = store.current()["deflection"]
    new = store.write(
        "deflection", DEFLECTION, rig="test rig", components=shipped.components,
        method="test", sensitivity="free-lever",
    )  # fmt: skip
    assert new.record["supersedes"] == "deflection-sim-0001"
    assert len(store.history("deflection")) == 2
    other_lever = write(store)  # made with another lever: that lever's first, it supersedes none
    assert other_lever.record["supersedes"] == ""
    assert store.current(components=shipped.components)["deflection"].id == new.id


@pytest.mark.parametrize(
    ("damage", "message"),
    [
        (lambda t: t.replace("[values]", "[valuez]"), "missing [values] table"),
        (lambda t: t.replace('method = "test"', ""), "missing field [record] method"),
        (
            lambda t: t.replace("sensitivity_nm_per_v = 650.0", ""),
            "missing number [values] sensitivity_nm_per_v",
        ),
        (
            lambda t: t.replace("sensitivity_nm_per_v = 650.0", 'sensitivity_nm_per_v = "650"'),
            "missing number [values] sensitivity_nm_per_v",
        ),
        (
            lambda t: t.replace('cantilever = "NCHV 12345"', ""),
            "missing field [record.components] cantilever",
        ),
        (lambda t: t.replace('kind = "deflection"', 'kind = "magic"'), "kind 'magic'"),
        (lambda t: t[: len(t) // 2] + "= = =", "not valid TOML"),
    ],
)
def test_a_corrupt_or_incomplete_record_names_the_file_and_field(tmp_path, damage, message):
    record = write(CalibrationStore(tmp_path / "good"))
    bad = tmp_path / "bad.toml"
    bad.write_text(damage(record.text))
    with pytest.raises(CalibrationError) as caught:
        read_record(bad)
    assert str(bad) in str(caught.value) and message in str(caught.value)


def test_a_folder_with_a_broken_record_is_an_error_not_a_silent_skip(tmp_path):
    store = CalibrationStore(tmp_path)
    write(store)
    (tmp_path / "zz-broken.toml").write_text("[record]\nkind = 'deflection'\n")
    with pytest.raises(CalibrationError, match="zz-broken.toml"):
        store.current()
