"""Opening a run file to read, answering at once when the file is damaged.

HDF5 opened in SWMR-read mode retries metadata reads that fail their checksum, because a
live writer may be half-way through a flush; on a truncated file those retries ran for
more than 20 minutes. So a file is first opened the ordinary way, which checks the stored
end of file against the real size and fails at once on a truncated file. Only a file that
HDF5 reports as still open for writing (a live writer, or a writer that died) is opened in
SWMR mode, and only after checking the superblock's end-of-file address against the size
on disk: a file that is shorter than it says and does not grow is damaged, not live.
"""

from __future__ import annotations

import struct
import time
from pathlib import Path

import h5py

from rig.errors import UsageError

HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
GROWTH_WAIT_S = 1.0
"""How long a short file is watched for growth: a live writer flushes every 0.15 s."""


class DamagedRunFile(UsageError):
    """The file cannot be read as a run file; the message says why, in one line."""


def open_run_file(path: Path) -> h5py.File:
    """The file opened read-only: plainly if it was closed, in SWMR mode if a writer has
    it (or had it when it died). Raises DamagedRunFile for anything unreadable."""
    path = Path(path)
    if not path.is_file():
        raise UsageError(f"{path} is not a file")
    try:
        return h5py.File(path, "r", locking=False)
    except OSError as exc:
        text = str(exc)
        if "truncated file" in text:
            raise DamagedRunFile(_truncated(path)) from None
        if "already open for write" not in text:
            raise DamagedRunFile(_unreadable(path, text)) from None
    short = _stored_end(path)
    if short is not None and short > path.stat().st_size:
        size = path.stat().st_size
        time.sleep(GROWTH_WAIT_S)
        if path.stat().st_size == size:
            raise DamagedRunFile(_truncated(path, short))
    try:
        return h5py.File(path, "r", libver="latest", swmr=True, locking=False)
    except OSError as exc:
        raise DamagedRunFile(_unreadable(path, str(exc))) from None


def _unreadable(path: Path, reason: str) -> str:
    reason = reason.replace("Unable to synchronously open file ", "")
    with open(path, "rb") as f:
        if f.read(8) == HDF5_SIGNATURE:
            return f"{path} is damaged: HDF5 cannot open it {reason}"
    return f"{path} is not an HDF5 file {reason}"


def _truncated(path: Path, stored_end: int | None = None) -> str:
    stored_end = stored_end if stored_end is not None else _stored_end(path)
    of = f" of the {stored_end} it should have" if stored_end else ""
    return (
        f"{path} is damaged: the file is truncated ({path.stat().st_size} bytes{of}); "
        "the data after the cut is lost"
    )


def _stored_end(path: Path) -> int | None:
    """The end-of-file address a version 2/3 superblock stores (libver 'latest' files)."""
    with open(path, "rb") as f:
        head = f.read(48)
    if len(head) < 12 or head[:8] != HDF5_SIGNATURE or head[8] not in (2, 3):
        return None
    offsets = head[9]
    if offsets != 8 or len(head) < 12 + 4 * 8:
        return None
    # signature 8, version, size of offsets, size of lengths, flags; then base address,
    # superblock extension address, end-of-file address (each `offsets` bytes)
    (end,) = struct.unpack_from("<Q", head, 12 + 2 * offsets)
    return end
