"""Room on the disk kept for closing a run file: a file of zeros beside it, given back
the moment the run file must be closed.

A disk that another program fills at once (a copy, `dd`) leaves no room between two of
the writer's free-space checks, so HDF5's next write fails half-way through a flush, and
a file whose last flush and close cannot be written is marked open for writing for good:
no reader opens it, and everything it recorded is lost to them. The writer therefore
holds this reserve from the moment its layout is written; closing gives it back first,
so the last flush, the end of the SWMR session and the final status have room to land.
"""

from __future__ import annotations

import os
from pathlib import Path

CLOSE_RESERVE_BYTES = 8_000_000
"""What a close needs, with margin: the last staging buffer of raw codes (0.8 MB for
three channels), the tables' rows, HDF5's metadata and the final attributes."""
_BLOCK = b"\0" * 1_048_576


def free_bytes(folder: Path) -> float | None:
    """Free space on the disk holding `folder`, in bytes; None if it cannot be asked."""
    import shutil

    try:
        return float(shutil.disk_usage(folder).free)
    except OSError:
        return None


class CloseReserve:
    """Blocks written out (not sparse) beside the run file NAME, so that they are really
    taken from the disk, and held by an open descriptor alone: the name `.NAME.reserve`
    is removed at once (POSIX) or the file is deleted when its handle closes (Windows,
    also when the process is killed), so a killed writer leaves no reserve behind: the
    system frees it. (A power cut on Windows can leave the file; the next run of that
    name removes it.)"""

    def __init__(self, run_path: Path, size_bytes: int = CLOSE_RESERVE_BYTES) -> None:
        self.path = run_path.with_name(f".{run_path.name}.reserve")
        self.size_bytes = size_bytes
        self._fd: int | None = None

    @property
    def held(self) -> bool:
        return self._fd is not None

    def take(self) -> None:
        """Write the reserve; OSError (no room for it) leaves nothing behind."""
        delete_on_close = getattr(os, "O_TEMPORARY", 0)  # Windows' FILE_FLAG_DELETE_ON_CLOSE
        flags = os.O_CREAT | os.O_EXCL | os.O_WRONLY | getattr(os, "O_BINARY", 0)
        try:
            fd = os.open(self.path, flags | delete_on_close, 0o600)
        except FileExistsError:  # a name left by an older version's killed writer
            self.path.unlink()
            fd = os.open(self.path, flags | delete_on_close, 0o600)
        try:
            if not delete_on_close:
                os.unlink(self.path)  # at once: the descriptor alone holds the blocks
            left = self.size_bytes
            while left > 0:
                left -= os.write(fd, _BLOCK[: min(left, len(_BLOCK))])
            os.fsync(fd)
        except BaseException:
            os.close(fd)
            self.path.unlink(missing_ok=True)
            raise
        self._fd = fd

    def give_back(self) -> None:
        """Free the room (idempotent)."""
        fd, self._fd = self._fd, None
        if fd is not None:
            try:
                os.close(fd)
            except OSError:
                pass
