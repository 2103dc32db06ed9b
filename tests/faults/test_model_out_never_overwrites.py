"""`rig model run --out` never overwrites a file, also not through a symlink (issue 13).

Before the fix a 59.5 MB run file given as --out was replaced by a 35 kB model file.
"""

from __future__ import annotations

import os

import pytest

from tests.conftest import run_rig

MODEL = ("model", "run", "--cantilever", "stiff", "--speed", "112um/s", "--periods", "1")


def _refused(result, name):
    assert result.returncode == 2, result.stderr
    line = result.stderr.strip()
    assert "\n" not in line and name in line and "never overwrites" in line


@pytest.mark.parametrize("how", ["file", "symlink", "dangling-symlink"])
def test_model_run_out_never_replaces_anything(tmp_path, how):
    precious = tmp_path / "run-of-the-day.h5"
    out = tmp_path / "model.h5"
    if how == "file":
        out.write_bytes(b"precious run data")
        precious = out
    elif how == "symlink":
        precious.write_bytes(b"precious run data")
        os.symlink(precious, out)
    else:
        os.symlink(precious, out)  # the target does not exist yet: it must not be created
    result = run_rig(*MODEL, "--out", str(out))
    _refused(result, str(out))
    if how == "dangling-symlink":
        assert not precious.exists()
    else:
        assert precious.read_bytes() == b"precious run data"


def test_model_figures_refuse_a_folder_holding_their_files(tmp_path):
    (tmp_path / "table.md").write_text("my notes")
    result = run_rig("model", "figures", "--out", str(tmp_path))
    _refused(result, "table.md")
    assert (tmp_path / "table.md").read_text() == "my notes"
