"""The room a run file keeps on the disk for its close (rig/runfile/reserve.py)."""

from __future__ import annotations

import sys

import pytest


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX: the name goes while the file is open")
def test_the_close_reserve_is_real_blocks_held_by_a_descriptor_alone(tmp_path):
    """A writer killed with -9 cannot remove a file: so the reserve has no name to leave
    behind, and the disk's blocks are the descriptor's until it is closed."""
    import os

    from rig.runfile.reserve import CloseReserve

    reserve = CloseReserve(tmp_path / "run.h5", size_bytes=2_000_000)
    reserve.take()
    assert reserve.held and list(tmp_path.iterdir()) == []
    info = os.fstat(reserve._fd)
    assert info.st_nlink == 0 and info.st_size == 2_000_000
    assert info.st_blocks * 512 >= 2_000_000  # written out, not a sparse promise
    reserve.give_back()
    assert not reserve.held
    reserve.give_back()  # idempotent
