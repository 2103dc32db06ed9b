"""One process drives one rig: a lock per DAQ device and per serial port.

Taken before any device is opened and held until every device is closed again. The
operating system releases the lock when its holder dies (filelock: flock on POSIX,
LockFileEx on Windows), so a crashed run never leaves a rig locked; the holder's pid,
host and start time are kept beside the lock so a refusal can say who has the rig.
Simulated rigs take no lock: each run has its own simulated world.

The locks live in a folder private to the user (0700, owned by them: checked, not
assumed), and the owner file is created exclusively and never through a symbolic link:
in a shared temporary folder another local user could otherwise plant a link there and
have the rig's user overwrite any file they can write.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import socket
import stat
import sys
import tempfile
from collections.abc import Iterator
from datetime import UTC, datetime
from pathlib import Path

from rig.errors import UsageError


def lock_folder() -> Path:
    """`<temp>/afm-rig-locks-<uid>`, made private; refused (UsageError) when what is
    there is not a folder of this user's that nobody else may write to."""
    uid = os.getuid() if hasattr(os, "getuid") else None
    name = "afm-rig-locks" if uid is None else f"afm-rig-locks-{uid}"
    folder = Path(tempfile.gettempdir()) / name
    try:
        folder.mkdir(mode=0o700, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"cannot make the rig's lock folder {folder}: {exc.strerror}") from None
    if uid is not None:  # POSIX; on Windows the temporary folder is the user's own
        _check_private(folder, uid)
    return folder


def _check_private(folder: Path, uid: int) -> None:
    info = folder.lstat()
    problem = ""
    if not stat.S_ISDIR(info.st_mode):
        problem = "is not a folder (a symbolic link?)"
    elif info.st_uid != uid:
        problem = f"belongs to another user (uid {info.st_uid})"
    elif info.st_mode & 0o022:
        problem = f"may be written by others (mode {stat.S_IMODE(info.st_mode):04o})"
    elif info.st_mode & 0o055:
        problem = f"is open to others (mode {stat.S_IMODE(info.st_mode):04o}, not 0700)"
    if problem:
        raise UsageError(
            f"the rig's lock folder {folder} {problem}: remove it, and the rig makes a private one"
        )


def _key(resource: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", resource).strip("_")


@contextlib.contextmanager
def holding(resources: list[str]) -> Iterator[None]:
    """Hold a lock on every named resource ("daq 127.0.0.1:31763 Dev1", "serial COM3")."""
    from filelock import FileLock, Timeout

    with contextlib.ExitStack() as stack:
        for resource in resources:
            key = _key(resource)
            lock = FileLock(str(lock_folder() / f"{key}.lock"))
            owner = lock_folder() / f"{key}.owner.json"
            try:
                lock.acquire(timeout=0)
            except Timeout:
                raise UsageError(f"{resource} is in use: {_holder(owner)}") from None
            stack.callback(lock.release)
            _write_owner(owner)
        yield


def _write_owner(owner: Path) -> None:
    """Who holds the lock, in a file made anew: the last holder's is removed (an unlink
    removes a link itself, never what it points to), then the file is created exclusively
    and not through a link, readable by this user only."""
    text = json.dumps(
        {
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "started_at": datetime.now(UTC).isoformat(timespec="seconds"),
            "command": " ".join(sys.argv[:3]),
        }
    )
    owner.unlink(missing_ok=True)
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0)
    fd = os.open(owner, flags, 0o600)
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        f.write(text)


def _holder(owner: Path) -> str:
    try:
        fd = os.open(owner, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
        with os.fdopen(fd, "r", encoding="utf-8") as f:
            info = json.loads(f.read(4096))
    except (OSError, ValueError):
        return "another process holds its lock"
    if not isinstance(info, dict):
        return "another process holds its lock"
    return (
        f"held by pid {info.get('pid')} on {info.get('host')} since {info.get('started_at')} "
        f"({info.get('command', '')}); two processes must never drive one rig"
    )
