"""Bad input: one line that names it and says what is wrong, before anything opens.

Before: `--stop -5kPa` got argparse's "expected one argument", `--out result.txt` made a
folder of that name, a bare "nan" was told to be written 'nankPa', `rig.run(seed=-1)`
opened the devices before numpy refused the seed, and the API's errors spoke of `--out`.
"""

from __future__ import annotations

import pytest

import rig
from rig.errors import UsageError
from tests.conftest import run_rig


def _one_line_exit_2(result) -> str:
    assert result.returncode == 2, result.stderr
    assert result.stderr.count("\n") == 1 and "Traceback" not in result.stderr, result.stderr
    return result.stderr.strip()


@pytest.mark.parametrize(
    ("args", "said"),
    [
        (["--stop", "-5kPa"], "rig: error: --stop -5 kPa is below the minimum 0 kPa"),
        (["--setpoints", "-5, 0 kPa"], "rig: error: --setpoints -5 kPa is below the minimum 0 kPa"),
        (["--stop", "nan"], "rig: error: --stop: 'nan' is not a number; expected a quantity like"),
    ],
)
def test_a_bad_value_is_named_with_what_is_wrong_with_it(tmp_path, args, said):
    line = _one_line_exit_2(run_rig("sweep", *args, "--out", str(tmp_path / "runs")))
    assert line.startswith(said), line
    assert not (tmp_path / "runs").exists()


def test_out_naming_a_file_that_is_not_a_run_file_is_refused(tmp_path):
    line = _one_line_exit_2(run_rig("sweep", "--out", str(tmp_path / "result.txt")))
    assert line.startswith(f"rig: error: --out {tmp_path / 'result.txt'} names a .txt file")
    assert not (tmp_path / "result.txt").exists()
    done = run_rig("sweep", "--stop", "1kPa", "--dwell", "0.1s", "--out", str(tmp_path / "r.2026"))
    assert done.returncode == 0, done.stderr  # a folder name with a dot in it is a folder
    assert list((tmp_path / "r.2026").glob("*.h5"))


def test_a_negative_seed_is_refused_before_anything_opens(tmp_path):
    with pytest.raises(UsageError, match=r"^seed must be a whole number from 0"):
        rig.run("pressure-sweep", stop="1 kPa", seed=-1, out=tmp_path / "runs")
    assert not (tmp_path / "runs").exists()


def test_the_api_speaks_of_out_not_of_the_command_line_option(tmp_path):
    done = rig.run("pressure-sweep", stop="1 kPa", dwell="100 ms", out=tmp_path / "a.h5")
    with pytest.raises(UsageError) as caught:
        rig.run("pressure-sweep", stop="1 kPa", out=done.path)
    assert str(caught.value) == f"out {done.path} already exists; run files are never overwritten"
    line = _one_line_exit_2(run_rig("sweep", "--out", str(done.path)))
    assert line == f"rig: error: --out {done.path} already exists; run files are never overwritten"


def test_a_note_too_long_for_a_run_file_is_refused_before_anything_opens(tmp_path):
    """A 17 MB note made a file that `rig show` read and `rig runs` called unreadable
    (the readers' bound on an attribute): the rig no longer writes what it cannot read."""
    with pytest.raises(UsageError, match=r"^note 100001 characters is more than the 100000"):
        rig.run("pressure-sweep", stop="1 kPa", note="n" * 100_001, out=tmp_path / "runs")
    assert not (tmp_path / "runs").exists()
    line = _one_line_exit_2(
        run_rig("sweep", "--meta", f"tip={'x' * 100_001}", "--out", str(tmp_path / "runs"))
    )
    assert line.startswith("rig: error: --meta tip: 100001 characters is more than")
