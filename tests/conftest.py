"""Shared fixtures: configs and short sweeps on the simulated rig."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from rig.config import parse_config, shipped_config_text

REPO = Path(__file__).resolve().parent.parent


def sim_config(**replacements: str):
    """The shipped simulated-rig config with some lines replaced (old -> new text)."""
    text = shipped_config_text()
    for old, new in replacements.items():
        assert old in text, f"{old!r} is not in the shipped config"
        text = text.replace(old, new)
    return parse_config(text, source="test")


def run_rig(*args: str, timeout: float = 120, **kwargs) -> subprocess.CompletedProcess:
    """`rig ...` in a subprocess, as a user runs it."""
    env = dict(os.environ, PYTHONPATH=str(REPO), MPLBACKEND="Agg")
    return subprocess.run(
        [sys.executable, "-m", "rig", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
        **kwargs,
    )


def copy_of_shipped_records(folder: Path) -> Path:
    """A writable copy of the shipped simulated-rig calibration records in `folder`."""
    from calibration.records import shipped_dir

    folder.mkdir(parents=True, exist_ok=True)
    for path in shipped_dir().glob("*.toml"):
        (folder / path.name).write_text(path.read_text())
    return folder


@pytest.fixture
def config_text() -> str:
    return shipped_config_text()
