"""The rig lock's folder is private and its owner file is never written through a link.

In a shared temporary folder another local user could plant a symbolic link where the
rig writes who holds the lock, and have any file the rig's user can write overwritten.
"""

from __future__ import annotations

import json
import os
import stat
import sys
import tempfile

import pytest

from rig.devices.lock import holding, lock_folder
from rig.errors import UsageError

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX owners and modes")

RESOURCE = "daq 127.0.0.1:9 Dev1"


@pytest.fixture
def temp_root(tmp_path, monkeypatch):
    """The temporary folder the lock folder is made in, for this test only."""
    root = tmp_path / "tmp"
    root.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(root))
    return root


def test_the_lock_folder_is_private_to_the_user(temp_root):
    folder = lock_folder()
    info = folder.lstat()
    assert folder.parent == temp_root and str(os.getuid()) in folder.name
    assert stat.S_ISDIR(info.st_mode) and info.st_uid == os.getuid()
    assert stat.S_IMODE(info.st_mode) == 0o700
    with holding([RESOURCE]):
        (owner,) = folder.glob("*.owner.json")
        assert stat.S_IMODE(owner.lstat().st_mode) == 0o600
        assert json.loads(owner.read_text())["pid"] == os.getpid()


def test_a_link_planted_as_the_owner_file_is_never_written_through(temp_root, tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    folder = lock_folder()
    planted = folder / "daq_127.0.0.1_9_Dev1.owner.json"
    planted.symlink_to(victim)
    with holding([RESOURCE]):
        assert victim.read_text() == "precious\n"  # untouched
        assert not planted.is_symlink() and json.loads(planted.read_text())["pid"]
    assert victim.read_text() == "precious\n"


@pytest.mark.parametrize(
    ("how", "said"),
    [
        ("open to all", r"may be written by others \(mode 0777\)"),
        ("readable by others", r"is open to others \(mode 0755, not 0700\)"),
        ("a link elsewhere", r"is not a fo"),
    ],
)
def test_a_lock_folder_that_is_not_private_is_refused(temp_root, tmp_path, how, said):
    folder = temp_root / f"afm-rig-locks-{os.getuid()}"
    if how == "a link elsewhere":
        elsewhere = tmp_path / "elsewhere"
        elsewhere.mkdir(mode=0o700)
        folder.symlink_to(elsewhere)
    else:
        folder.mkdir()
        folder.chmod(0o777 if how == "open to all" else 0o755)
    with pytest.raises(UsageError, match=rf"lock folder .* {said}"):
        with holding([RESOURCE]):
            pass


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() != 0, reason="chown needs root")
def test_a_lock_folder_of_another_user_is_refused(temp_root):
    folder = temp_root / f"afm-rig-locks-{os.getuid()}"
    folder.mkdir(mode=0o700)
    os.chown(folder, 65534, 65534)  # nobody
    with pytest.raises(UsageError, match="belongs to another user"):
        lock_folder()
