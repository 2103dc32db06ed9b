"""Reading a run file: typed access for `rig show`, the window, tests and notebooks.

    f = rig.open_run("runs/pressure-sweep-....h5")
    f.status, f.protocol, f.steps["mean_displacement_um"], f.raw_volts("deflection_signal")

Files are opened read-only in SWMR mode, so a run still being written can be read (and
followed: `refresh()` reopens it and sees everything flushed since), and without HDF5's
file lock, so a reader never stops the writer from recording the final status. What is
not an afm-rig run file, or is damaged, raises `RunFileError` with one line.
"""

from __future__ import annotations

import functools
import json
import struct
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rig.errors import UsageError
from rig.runfile.swmr_access import LIVE_ATTEMPTS, SETTLED_ATTEMPTS, open_swmr_reader

FORMAT = "afm-rig-run"
HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
GROWTH_WAIT_S = 1.0
"""How long a short file is watched for growth: a live writer flushes every 0.15 s."""
WRITER_BUSY_WAIT_S = 2.0
"""How long a reader waits for a writer that is recording the run's final status."""
SETTLED_AFTER_S = 5.0
"""A file unchanged for this long has no writer flushing it (a live one flushes every
0.15 s): a metadata checksum that fails there is damage, not a race, and is not retried."""
STALE_AFTER_S = 30.0
"""A file still marked running that has not changed for this long has lost its writer
(the writer flushes at least every 0.15 s of wall time while it runs)."""


class RunFileError(UsageError):
    """Not a readable afm-rig run file; the message says why, in one line."""


class DamagedRunFile(RunFileError):
    """The file cannot be read at all (truncated, not HDF5, writer gone)."""


@dataclass(frozen=True)
class ScanLine:
    pass_index: int
    line_index: int
    retrace: bool
    y_um: float
    time_s: np.ndarray
    x_um: np.ndarray
    height_nm: np.ndarray
    in_contact_truth: np.ndarray | None


def _first_line(exc: BaseException) -> str:
    """HDF5's reason in one line, without h5py's wrapping ("Unable to synchronously ...",
    the quotes of a KeyError)."""
    lines = str(exc).strip().strip("'\"").splitlines()
    text = lines[0] if lines else type(exc).__name__
    return text.replace("Unable to synchronously ", "cannot ")


def _plain(value: Any) -> Any:
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value


def open_run_file(path: str | Path):
    """The file opened read-only and without HDF5's file lock, answering at once when it
    is damaged: every reader (`rig show`, `rig runs`, the window, `rig.open_run`) opens
    through here, so one file gets one verdict.

    HDF5 opened in SWMR-read mode retries metadata reads that fail their checksum,
    because a live writer may be half-way through a flush; on a truncated file those
    retries ran for more than 20 minutes. So a file is first opened the ordinary way,
    which checks the stored end of file against the real size and fails at once on a
    truncated file. Only a file that HDF5 reports as still open for writing (a live
    writer, or a writer that died) is opened in SWMR mode, and only after checking the
    superblock's end-of-file address against the size on disk: a file that is shorter
    than it says and does not grow is damaged, not live. A writer recording the final
    status (after its SWMR session, ADR 0003) is waited for, a few milliseconds.

    In SWMR mode HDF5 retries a metadata read whose checksum fails (a live writer may be
    mid-flush), by default 100 times with sleeps growing to a second: on damaged metadata
    that is minutes per read. The opener bounds it (rig/runfile/swmr_access.py): a few
    milliseconds of tries while a writer may be at work, one try once the file has not
    changed for SETTLED_AFTER_S."""
    import h5py

    from rig.runfile.compression import load_filters

    load_filters()  # compressed raw streams (Bitshuffle-LZ4) read as any other dataset
    path = Path(path)
    if not path.is_file():
        raise RunFileError(f"{path} is not a file")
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
    attempts = SETTLED_ATTEMPTS if _settled(path) else LIVE_ATTEMPTS
    deadline = time.monotonic() + WRITER_BUSY_WAIT_S
    while True:
        try:
            return open_swmr_reader(path, attempts)
        except OSError as exc:
            text = str(exc)
            if "not already open for SWMR writing" not in text:
                raise DamagedRunFile(_unreadable(path, text)) from None
            if time.monotonic() > deadline:
                raise DamagedRunFile(
                    f"{path} is marked open for writing by a writer that is gone (killed "
                    "while it recorded the final status); `h5clear -s` on a copy clears it"
                ) from None
            time.sleep(0.02)


def _child(group, name: str):
    """`group[name]`, or None when there is no such link; unlike h5py's `get`, a child
    that is there but cannot be opened (damaged) raises instead of reading as absent."""
    if not group.id.links.exists(name.encode()):
        return None
    return group[name]


def _settled(path: Path) -> bool:
    try:
        return time.time() - path.stat().st_mtime > SETTLED_AFTER_S
    except OSError:
        return False


def _unreadable(path: Path, reason: str) -> str:
    reason = reason.splitlines()[0] if reason else "(no reason given)"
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


MAX_ATTRIBUTE_BYTES = 16_000_000
"""The largest attribute the reader reads: a run file's own are at most a few hundred kB
(its config and calibration records as JSON); a bigger one is not a run file's value."""
_HDF5_ERRORS = (OSError, RuntimeError, KeyError, ValueError, TypeError, AttributeError, IndexError)
"""What h5py raises for metadata it cannot read or a layout that is not a run file's."""


def _reads_the_file(method):
    """A reader method whose HDF5 error (damaged metadata, a missing group) becomes one
    line, DamagedRunFile, naming the file: never a KeyError or a RuntimeError."""

    @functools.wraps(method)
    def reading(self, *args, **kwargs):
        try:
            return method(self, *args, **kwargs)
        except RunFileError:
            raise
        except _HDF5_ERRORS as exc:
            raise DamagedRunFile(f"{self.path} is damaged: {_first_line(exc)}") from None

    return reading


class RunReader:
    def __init__(self, path: str | Path, *, follow: bool = False) -> None:
        self.path = Path(path)
        self.follow = follow
        self._file = None
        self._open()

    def _open(self) -> None:
        f = open_run_file(self.path)
        self._file = f
        try:
            if self.attr("format") != FORMAT:
                raise RunFileError(f"{self.path} is not an afm-rig run file (no format = {FORMAT})")
            if "entry" not in f:
                raise RunFileError(f"{self.path} is damaged: it has no entry group")
            self.status  # noqa: B018 - read: text, or the file is not what it says
        except RunFileError:
            self.close()
            raise
        except Exception as exc:  # HDF5 opened it, but its metadata cannot be read
            self.close()
            raise DamagedRunFile(f"{self.path} is damaged: {_first_line(exc)}") from None

    # -- life ------------------------------------------------------------------------
    def refresh(self) -> None:
        """See what the writer has flushed since (and its final status, once written)."""
        self.close()
        self._open()

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None

    def __enter__(self) -> RunReader:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def h5(self):
        if self._file is None:
            raise RunFileError(f"{self.path} is closed")
        return self._file

    # -- what the run was ------------------------------------------------------------
    @property
    @_reads_the_file
    def attrs(self) -> dict[str, Any]:
        return {k: self.attr(k) for k in self.h5.attrs}

    @_reads_the_file
    def attr(self, name: str, default: Any = None) -> Any:
        """One root attribute as a plain value; one larger than MAX_ATTRIBUTE_BYTES in the
        file is refused before it is read (a variable-length string's size is known only
        once read: it is read, then refused)."""
        attrs = self.h5.attrs
        if name not in attrs:
            return default
        if attrs.get_id(name).get_storage_size() > MAX_ATTRIBUTE_BYTES:
            raise DamagedRunFile(f"{self.path} is damaged: its attribute {name} is too large")
        value = _plain(attrs[name])
        if isinstance(value, str) and len(value) > MAX_ATTRIBUTE_BYTES:
            raise DamagedRunFile(f"{self.path} is damaged: its attribute {name} is too large")
        return value

    def _text(self, name: str, default: str) -> str:
        value = self.attr(name, default)
        if not isinstance(value, str):
            raise DamagedRunFile(
                f"{self.path} is a malformed afm-rig run file: its {name} is not text "
                f"({type(value).__name__})"
            )
        return value

    @property
    def status(self) -> str:
        return self._text("status", "unknown")

    @property
    def error(self) -> str:
        return self._text("error", "")

    @property
    def protocol(self) -> str:
        return self._text("protocol", "")

    @property
    @_reads_the_file
    def shape(self) -> str:
        """How to present the run: "sweep", "ramp", "scan" or "trace", as the engine
        wrote it from the protocol's declaration (for older files, from their layout)."""
        declared = self.attr("protocol_shape")
        if declared:
            return str(declared)
        entry = self.h5["entry"]
        for group, shape in (("scan", "scan"), ("bins", "ramp"), ("steps", "sweep")):
            if group in entry:
                return shape
        return "trace"

    @property
    def run_uid(self) -> str:
        return str(self.attr("run_uid", ""))

    @property
    def interrupted(self) -> bool:
        """Marked running, but nothing has been written for a long time: the writer died."""
        if self.status != "running":
            return False
        return time.time() - self.path.stat().st_mtime > STALE_AFTER_S

    @property
    def parameters(self) -> dict[str, Any]:
        return self._json_attr("protocol_parameters_json")

    @property
    def config(self) -> dict[str, Any]:
        return self._json_attr("config_json")

    @property
    def analysis(self) -> dict[str, Any]:
        return self._json_attr("analysis_json")

    def _json_attr(self, name: str) -> dict[str, Any]:
        text = self.attr(name)
        if not text:
            return {}
        try:
            return json.loads(text)
        except ValueError:
            raise RunFileError(f"{self.path}: attribute {name} is not valid JSON") from None

    # -- tables ----------------------------------------------------------------------
    @_reads_the_file
    def table(self, name: str) -> dict[str, np.ndarray]:
        """Columns of entry/<name> (control, steps, bins, ...), trimmed to a common length
        (a reader may catch a flush between two columns)."""
        group = _child(self.h5["entry"], name)
        if group is None:
            return {}
        columns = {}
        for key in group:
            d = group[key]  # raises on a damaged column (h5py's items() would skip it)
            if hasattr(d, "shape") and len(d.shape) == 1:
                d.id.refresh()
                columns[key] = d[()]
        if columns:
            n = min(len(v) for v in columns.values())
            columns = {k: v[:n] for k, v in columns.items()}
        return columns

    @property
    def steps(self) -> dict[str, np.ndarray]:
        return self.table("steps")

    @property
    def control(self) -> dict[str, np.ndarray]:
        return self.table("control")

    @property
    def bins(self) -> dict[str, np.ndarray]:
        return self.table("bins")

    def rows(self, name: str) -> list[dict[str, Any]]:
        columns = self.table(name)
        if not columns:
            return []
        n = len(next(iter(columns.values())))
        return [{k: _plain(v[i]) for k, v in columns.items()} for i in range(n)]

    @property
    def events(self) -> list[dict[str, Any]]:
        """The event log: time_s (sample clock), wall_time, kind, message."""
        return self.rows("events")

    # -- raw streams -----------------------------------------------------------------
    @property
    @_reads_the_file
    def sample_rate_hz(self) -> float:
        return float(self.h5["entry/daq"].attrs["sample_rate_hz"])

    @property
    @_reads_the_file
    def channels(self) -> list[str]:
        return list(self.h5["entry/daq"].keys())

    @_reads_the_file
    def raw_samples(self, channel: str) -> int:
        return int(self._raw_stream(channel).shape[0])

    def _raw_stream(self, channel: str):
        """One channel's dataset, refreshed; every reader of the file says the same of a
        missing channel and of a malformed one (a group where a stream should be)."""
        import h5py

        d = _child(self.h5["entry/daq"], channel)
        if d is None:
            raise RunFileError(f"{self.path} has no raw channel {channel!r}: {self.channels}")
        if not isinstance(d, h5py.Dataset):
            raise DamagedRunFile(
                f"{self.path} is a malformed afm-rig run file: entry/daq/{channel} is a "
                f"{type(d).__name__.lower()}, not a raw stream"
            )
        d.id.refresh()
        return d

    @_reads_the_file
    def raw_volts(self, channel: str, start: int = 0, stop: int | None = None) -> np.ndarray:
        """Samples of one channel in volts (codes x scale_factor + add_offset)."""
        d = self._raw_stream(channel)
        codes = d[start:stop]
        return codes * float(d.attrs["scale_factor"]) + float(d.attrs.get("add_offset", 0.0))

    # -- scans -----------------------------------------------------------------------
    @_reads_the_file
    def scan_lines(self) -> list[ScanLine]:
        scan = _child(self.h5["entry"], "scan")
        if scan is None:
            return []
        lines = []
        for pass_name in sorted(k for k in scan if k.startswith("pass")):
            group = scan[pass_name]
            for line_name in sorted(k for k in group if k.startswith("line")):
                line = group[line_name]
                if line["height_nm"].shape[0] == 0:
                    continue  # not scanned yet (or the run stopped before it)
                truth = _child(line, "tip_in_contact_truth")
                lines.append(
                    ScanLine(
                        int(pass_name[4:]),
                        int(line_name[4:7]),
                        line_name.endswith("_retrace"),
                        float(line.attrs.get("y_um", np.nan)),
                        line["time_s"][()],
                        line["x_um"][()],
                        line["height_nm"][()],
                        truth[()].astype(bool) if truth is not None else None,
                    )
                )
        return lines

    @_reads_the_file
    def images(self) -> dict[str, dict[str, Any]]:
        """Per pass (and retrace): the raster image (nm, NaN where not scanned) and axes."""
        scan = _child(self.h5["entry"], "scan")
        out: dict[str, dict[str, Any]] = {}
        if scan is None:
            return out
        for pass_name in sorted(k for k in scan if k.startswith("pass")):
            group = scan[pass_name]
            for image_name in ("image_nm", "image_retrace_nm"):
                if image_name in group:
                    key = pass_name + ("_retrace" if "retrace" in image_name else "")
                    out[key] = {
                        "image_nm": group[image_name][()],
                        "x_um": group["x_um"][()],
                        "y_um": group["y_um"][()],
                        "effective_pressure_pa": float(group.attrs.get("effective_pressure_pa", 0)),
                    }
        return out
