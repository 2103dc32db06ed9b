"""Bad input ends with exit 2 and one line naming the input, never a traceback (issue 13).

Before the fix: `--step 1e-320kPa` ended in an OverflowError (the step count became
infinite) and a binary or UTF-16 config in a UnicodeDecodeError, both as exit 1.
"""

from __future__ import annotations

import pytest

from rig.errors import UsageError
from rig.units import to_unit
from tests.conftest import run_rig


@pytest.mark.parametrize("text", ["1e-320kPa", "1e400kPa", "nan kPa", "inf kPa"])
def test_unusable_magnitudes_are_refused_by_the_unit_parser(text):
    with pytest.raises(UsageError, match=r"^--step: "):
        to_unit(text, "kPa", name="--step")


def test_ordinary_small_values_still_read():
    # 1 mPa is 1e-6 kPa: far above the subnormal range, must stay accepted
    assert to_unit("1mPa", "kPa", name="--step") == pytest.approx(1e-6)
    assert to_unit("0kPa", "kPa", name="--start") == 0.0


def _one_line_exit_2(result, *must_contain):
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2, result.stderr
    assert len(lines) == 1, result.stderr
    assert "Traceback" not in result.stderr
    for text in must_contain:
        assert text in lines[0]
    return lines[0]


def test_subnormal_step_on_the_command_line(tmp_path):
    result = run_rig("sweep", "--step", "1e-320kPa", "--out", str(tmp_path))
    _one_line_exit_2(result, "--step", "1e-320kPa")
    assert not list(tmp_path.iterdir()), "nothing may be written for bad input"


@pytest.mark.parametrize(
    "payload",
    [
        "[rig]\nname = 'x'\n".encode("utf-16"),  # a Windows editor's "Unicode" save
        bytes(range(256)) * 2,  # a binary file given by mistake
    ],
    ids=["utf-16", "binary"],
)
def test_config_that_is_not_utf8_text(tmp_path, payload):
    config = tmp_path / "rig.toml"
    config.write_bytes(payload)
    result = run_rig("sweep", "--config", str(config), "--out", str(tmp_path / "runs"))
    line = _one_line_exit_2(result, str(config), "UTF-8")
    assert "UnicodeDecodeError" not in line
    assert not (tmp_path / "runs").exists()
