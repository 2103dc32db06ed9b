"""Reading the small text files a rig is set up by: configs, queues, calibration records.

A FIFO or a device named like one (`x.toml`) would block a plain read for ever, and
`/dev/zero` would fill the memory; so a file is read only if it is a regular file of a
bounded size. It is opened without blocking and checked on the open descriptor, so
nothing can swap it between the check and the read.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path


class NotARegularFile(OSError):
    """A FIFO, a device or a folder where a text file was expected."""


class FileTooLarge(OSError):
    """Larger than any file of its kind could be."""


def read_small_text(path: Path, max_bytes: int) -> str:
    """The file's UTF-8 text (UnicodeDecodeError if it is not UTF-8)."""
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0)
    fd = os.open(path, flags)
    with os.fdopen(fd, "rb") as f:
        info = os.fstat(f.fileno())
        if not stat.S_ISREG(info.st_mode):
            raise NotARegularFile(f"{path} is not a regular file")
        if info.st_size > max_bytes:
            raise FileTooLarge(f"{path} is {info.st_size} bytes, more than {max_bytes}")
        data = f.read(max_bytes + 1)
    if len(data) > max_bytes:  # it grew after the check
        raise FileTooLarge(f"{path} is more than {max_bytes} bytes")
    # as a text-mode read would: Windows' line ends become "\n" (TOML takes both)
    return data.decode("utf-8").replace("\r\n", "\n")
