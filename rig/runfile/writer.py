"""The run file: one HDF5 file per run, written while the run goes on (SWMR).

Layout (docs/run-file.md is the full description):

    /                      NXroot; format, format_version, run_uid, protocol, backend,
                           status, error, started_at, finished_at, software_version,
                           git_commit, config_toml, config_json, calibration_json, ...
    /entry                 NXentry, @default -> the protocol's main plot
    /entry/daq/<channel>   raw samples at the full rate as int16 ADC codes, units
                           "counts" (volts = code * scale_factor + add_offset)
    /entry/control/...     the control log at loop rate (NXdata: pressure vs time)
    /entry/steps/...       one row per protocol step (sweeps)
    /entry/<plot>          NXdata linking step columns (e.g. deflection vs pressure)

Every dataset exists before the file has its name (it is written under a temporary
name and moved into place); afterwards data is only appended and flushed, the first
block at once and then at least every `flush_interval_s` of wall time, so a crash loses
at most that much and another process can read the file throughout. The final status is
written after the SWMR session is closed, by reopening the file normally: attribute
writes under SWMR are fragile (h5py issue #1910). A file whose status is still "running"
with no writer alive was interrupted (power cut, SIGKILL); its data up to the last flush
is intact.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import threading
import time
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from rig.errors import RunFailed
from rig.runfile.compression import DEFAULT as DEFAULT_COMPRESSION
from rig.runfile.compression import dataset_filters
from rig.runfile.reserve import CloseReserve, free_bytes
from rig.runfile.write_behind import WriteBehind

FORMAT = "afm-rig-run"
FORMAT_VERSION = "1.1"
"""1.1: raw streams compressed (Bitshuffle-LZ4 by default), a scan pass an NXcollection
with its image NXdata, NXafm declared by scans, @meta_json, @planned_duration_s, queue."""
STATUSES = ("running", "complete", "aborted", "failed")


def utc_now_iso() -> str:
    return datetime.now(UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")


@dataclass(frozen=True)
class RawChannel:
    name: str
    physical_channel: str
    half_range_v: float
    code_width_v: float


@dataclass(frozen=True)
class Column:
    name: str
    unit: str
    description: str
    dtype: str = "f8"


@dataclass(frozen=True)
class PlotSpec:
    """An NXdata group made of links to columns of a table group."""

    group: str
    table: str
    signal: str
    axis: str
    errors: str | None = None
    title: str = ""


class RunFileWriter:
    def __init__(
        self,
        path: Path,
        *,
        root_attrs: dict[str, Any],
        raw_channels: Sequence[RawChannel],
        sample_rate_hz: float,
        tables: dict[str, Sequence[Column]],
        plots: Sequence[PlotSpec],
        default_plot: str,
        flush_interval_s: float = 0.15,
        raw_stage_samples: int = 131_072,
        layout_hook: Callable[[h5py.Group], None] | None = None,
        compression: str = DEFAULT_COMPRESSION,
        write_behind: bool = True,
    ) -> None:
        """`layout_hook(entry)` creates a protocol's own groups and datasets (per-line
        groups, images) before SWMR starts; write to them later through `dataset()`.
        `compression` is the raw streams' filter (rig/runfile/compression.py).
        `write_behind`: the writes go to the file on a helper thread, in order, while the
        run goes on (rig/runfile/write_behind.py); False writes them in this thread."""
        self.path = Path(path)
        self.root_attrs = root_attrs
        self.raw_channels = tuple(raw_channels)
        self.sample_rate_hz = sample_rate_hz
        self.tables = {name: tuple(columns) for name, columns in tables.items()}
        self.plots = tuple(plots)
        self.default_plot = default_plot
        self.flush_interval_s = flush_interval_s
        self.layout_hook = layout_hook
        self.raw_filters = dataset_filters(compression)
        self.compression = compression
        self.run_uid = uuid.uuid4().hex
        code_width = np.array([c.code_width_v for c in self.raw_channels])[:, None]
        self._codes_per_v = 1.0 / code_width
        self._stage = np.empty((len(self.raw_channels), raw_stage_samples))
        """Volts of the blocks not yet handed to the writes (made codes there)."""
        self._spare_stages: list[np.ndarray] = []
        """Staging buffers whose codes are in the file: free for the next ones."""
        self._stages_made = 1
        self._stage_returned = threading.Condition()
        self.write_behind = write_behind
        self._behind: WriteBehind | None = None
        self._unwritten: list[Callable[[], None]] = []
        """Writes the helper could not do, in order: tried again here at the close."""
        self._staged = 0
        self._raw_written = 0
        self._rows: dict[str, list[tuple]] = {name: [] for name in self.tables}
        self._table_lengths = {name: 0 for name in self.tables}
        self._file: h5py.File | None = None
        self._handles: dict[str, h5py.Dataset] = {}
        self._last_flush = time.monotonic()
        self.closed = False
        self.close_error = ""
        """Why the final status could not be written, if it could not."""
        self.broken = False
        """A write failed: nothing more is written but the final status."""
        self.created = False
        """True once this writer made the file: only then is the file ours to close."""
        self._reserve = CloseReserve(self.path)
        self.silent_write_failure = ""
        """A write HDF5 could report only while releasing an object (h5py prints those
        and goes on): seen here, it ends the run at the next flush."""

    # -- creation -------------------------------------------------------------------
    def create(self, extra_layout: Callable[[h5py.Group], None] | None = None) -> None:
        """Create the whole layout, then start SWMR. Refuses to overwrite an existing file
        (an empty file at the path is the run's own claim on the name, and is replaced).

        The layout is written under a temporary name and moved into place in one step, so
        the file is complete in layout from the moment it has its name: a crash or a
        signal at any instant leaves either the claim or a file every reader can open.
        `extra_layout(entry)` adds groups known only once the devices are open (the
        instrument's description)."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.path.exists() and self.path.stat().st_size > 0:
            raise FileExistsError(f"{self.path} exists; run files are never overwritten")
        self._take_reserve()
        partial = self.path.with_name(f".{self.path.name}.partial")
        try:
            with _collecting_hdf5_complaints():  # a disk that fills now: one error, below
                self._write_partial(partial, extra_layout)
        except BaseException as exc:
            partial.unlink(missing_ok=True)
            self._reserve.give_back()
            if isinstance(exc, OSError | RuntimeError):  # h5py's words for a failed write
                raise RunFileWriteError(
                    f"writing the layout of the run file {self.path} failed, so nothing was "
                    f"recorded and no file is kept: {_first(exc)}"
                ) from None
            raise
        os.replace(partial, self.path)  # atomic; also replaces the empty claim
        self.created = True
        _LIVE_WRITERS[str(self.path)] = self
        _watch_for_silent_write_failures()
        self._file = _open_swmr_writer(self.path)
        if self.write_behind:
            self._behind = WriteBehind()
        self._last_flush = time.monotonic()

    def _take_reserve(self) -> None:
        try:
            self._reserve.take()
        except OSError as exc:
            if exc.errno in (errno.ENOSPC, getattr(errno, "EDQUOT", errno.ENOSPC)):
                raise RunFileWriteError(
                    f"the disk holding {self.path.parent} has no room for the run file "
                    f"({exc.strerror or exc})"
                ) from None
            raise RunFileWriteError(
                f"the run file's close reserve {self._reserve.path} cannot be made "
                f"({exc.strerror or exc})"
            ) from None

    def _write_partial(self, partial: Path, extra_layout) -> None:
        f = h5py.File(partial, "x", libver="latest")
        try:
            self._write_layout(f, extra_layout)
        finally:
            f.close()

    def _write_layout(self, f: h5py.File, extra_layout) -> None:
        attrs = {
            "NX_class": "NXroot",
            "default": "entry",
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "run_uid": self.run_uid,
            "status": "running",
            "error": "",
            "started_at": utc_now_iso(),
            "finished_at": "",
            "file_name": self.path.name,
            "creator": "rig (afm-airstream-rig)",
        }
        attrs.update(self.root_attrs)
        for key, value in attrs.items():
            f.attrs[key] = value
        entry = f.create_group("entry")
        entry.attrs["NX_class"] = "NXentry"
        entry.attrs["default"] = self.default_plot
        entry.create_dataset("start_time", data=attrs["started_at"])
        daq = entry.create_group("daq")
        daq.attrs["NX_class"] = "NXcollection"
        daq.attrs["sample_rate_hz"] = self.sample_rate_hz
        daq.attrs["description"] = "raw analog input samples at the full DAQ rate, every sample"
        for channel in self.raw_channels:
            d = _raw_stream(daq, channel.name, self.raw_filters)
            _raw_code_attrs(d, channel, self.sample_rate_hz)
            d.attrs["compression"] = self.compression
        for table, columns in self.tables.items():
            group = entry.create_group(table)
            group.attrs["NX_class"] = "NXcollection"
            for column in columns:
                d = group.create_dataset(
                    column.name,
                    shape=(0,),
                    maxshape=(None,),
                    dtype=column.dtype,
                    chunks=(_chunk_rows(column.dtype),),
                )
                d.attrs["units"] = column.unit
                d.attrs["long_name"] = f"{column.description} ({column.unit})"
        for plot in self.plots:
            group = entry.create_group(plot.group)
            group.attrs["NX_class"] = "NXdata"
            group.attrs["signal"] = plot.signal
            group.attrs["axes"] = plot.axis
            group.attrs[f"{plot.axis}_indices"] = 0
            if plot.title:
                group.create_dataset("title", data=plot.title)
            table = entry[plot.table]
            group[plot.signal] = table[plot.signal]  # hard links: one dataset, two names
            group[plot.axis] = table[plot.axis]
            if plot.errors:
                group[f"{plot.signal}_errors"] = table[plot.errors]
        if self.layout_hook is not None:
            self.layout_hook(entry)
        if extra_layout is not None:
            extra_layout(entry)
        _every_group_has_a_class(f)

    # -- appending ------------------------------------------------------------------
    def append_raw(self, block_v: np.ndarray) -> None:
        """Store a block of volts (n_channels, n) as ADC codes. The volts are staged as
        they are; the codes are made where they are written (on the helper thread)."""
        n = block_v.shape[1]
        done = 0
        while done < n:
            take = min(n - done, self._stage.shape[1] - self._staged)
            self._stage[:, self._staged : self._staged + take] = block_v[:, done : done + take]
            self._staged += take
            done += take
            if self._staged == self._stage.shape[1]:
                self._write_raw()

    def _codes(self, volts: np.ndarray) -> np.ndarray:
        """int16 ADC codes of staged volts (n_channels, n)."""
        scaled = volts * self._codes_per_v
        # a real DAQ returns volts at or past the range ends (a shorted sensor): clip to the
        # int16 codes rather than let the cast wrap +full scale round to -full scale
        np.clip(scaled, -32768.0, 32767.0, out=scaled)
        codes = np.empty(scaled.shape, dtype=np.int16)
        np.rint(scaled, out=codes, casting="unsafe")
        return codes

    def dataset(self, path: str) -> h5py.Dataset:
        """A dataset under /entry made by the layout hook, to write or extend during the run."""
        return self._handle(path)

    def append_to(self, path: str, values: np.ndarray) -> None:
        """Extend a resizable 1-D dataset under /entry by `values`."""
        d = self.dataset(path)
        start = d.shape[0]
        d.resize((start + len(values),))
        d[start:] = values

    def append_row(self, table: str, row: tuple) -> None:
        self._rows[table].append(row)

    def flush_if_due(self) -> None:
        """Flush the first block at once, then at least every `flush_interval_s` of wall
        time: checked once a block, so a crash loses at most the interval plus one block
        and one flush (0.15 + 0.01 + a few ms: under a quarter of a second)."""
        if time.monotonic() - self._last_flush >= self.flush_interval_s or self._raw_written == 0:
            self.flush()

    def flush(self) -> None:
        """Write everything staged and publish it to readers; check the disk has room.

        A write that fails (a full disk, a file-size limit, a vanished drive) is a fault
        of the run, `RunFileWriteError`, and ends it through the shutdown like any other;
        so is free space falling below `reserve_bytes`, found before HDF5 runs out."""
        self._check_room()
        self._flush()  # every write goes through `_run`, which makes its failure the run's

    def _check_room(self) -> None:
        """Stop while the file can still be closed: HDF5 that runs out of room mid-write
        leaves a file it cannot close, and a process that can crash on the way out."""
        if self.silent_write_failure:
            self.broken = True
            raise RunFileWriteError(
                f"writing the run file {self.path} failed: {self.silent_write_failure}"
            )
        if self.broken:
            raise RunFileWriteError(f"the run file {self.path} could not be written before")
        free = free_bytes(self.path.parent)
        if free is not None and free < self.reserve_bytes:
            raise RunFileWriteError(
                f"the disk holding {self.path.parent} has only {free / 1e6:.1f} MB left (the "
                f"run keeps {self.reserve_bytes / 1e6:.0f} MB free): stopped while the file "
                "can still be closed"
            )
        limit = file_size_limit_bytes()
        if limit is not None and limit - self.bytes_written < self.reserve_bytes:
            raise RunFileWriteError(
                f"the run file has reached {self.bytes_written / 1e6:.1f} MB of the "
                f"{limit / 1e6:.1f} MB a file may have here (ulimit -f): stopped while the "
                "file can still be closed"
            )

    @property
    def bytes_written(self) -> int:
        """Bytes of raw data written so far (the bulk of the file)."""
        return self._raw_written * 2 * len(self.raw_channels)

    def _flush(self) -> None:
        """Everything staged and every table row to the file, then publish it to readers
        (on the helper thread, in order, when there is one)."""
        self._require_open()
        self._write_raw()
        rows_by_table = []
        for table, rows in self._rows.items():
            if not rows:
                continue
            start = self._table_lengths[table]
            columns = list(zip(*rows, strict=True))
            values = [
                (column.name, np.asarray(values, dtype=column.dtype))
                for column, values in zip(self.tables[table], columns, strict=True)
            ]
            rows_by_table.append((table, start, len(rows), values))
            self._table_lengths[table] = start + len(rows)
            rows.clear()
        self._run(lambda: self._write_rows_and_publish(rows_by_table))
        self._last_flush = time.monotonic()

    def _write_rows_and_publish(self, rows_by_table) -> None:
        for table, start, count, values in rows_by_table:
            for name, column in values:
                d = self._handle(f"{table}/{name}")
                d.resize((start + count,))
                d[start:] = column
        self._require_open().flush()

    def _run(self, write: Callable[[], None]) -> None:
        """Do `write` on the helper thread (in order), or here when there is none. A write
        that failed (there or here) ends the run: RunFileWriteError."""
        try:
            if self._behind is None:
                self._settle()
                write()
            else:
                self._behind.submit(write)
        except RunFileWriteError:
            raise
        except Exception as exc:  # h5py raises OSError or RuntimeError for a failed write
            self.broken = True
            raise RunFileWriteError(f"writing the run file {self.path} failed: {exc}") from exc

    def _settle(self) -> None:
        """Wait for the helper's writes and end it; the writes it could not do (the failed
        one and those after it) are tried again here, in order. Raises if one fails again,
        keeping it and the rest for another try."""
        if self._behind is not None:
            self._behind.wait()
            self._unwritten.extend(self._behind.stop())
            self._behind = None
        while self._unwritten:
            self._unwritten[0]()
            self._unwritten.pop(0)

    @property
    def reserve_bytes(self) -> float:
        """Room kept free: 5 MB, one staging buffer and two seconds of raw data."""
        per_sample = 2 * len(self.raw_channels)
        return 5e6 + (self._stage.shape[1] + 2.0 * self.sample_rate_hz) * per_sample

    def _write_raw(self) -> None:
        if self._staged == 0:
            return
        if self._staged == self._stage.shape[1] and not self.closed:
            # a full buffer between two flushes; at the close what is staged is written
            # whatever the room (the reserve was given back for it)
            self._check_room()
        stage, count = self._stage, self._staged
        start, end = self._raw_written, self._raw_written + count
        self._run(lambda: self._write_codes(stage, count, start, end))
        self._raw_written = end
        self._staged = 0
        self._stage = self._free_stage()

    def _write_codes(self, stage: np.ndarray, count: int, start: int, end: int) -> None:
        codes = self._codes(stage[:, :count])
        for row, channel in enumerate(self.raw_channels):
            d = self._handle(f"daq/{channel.name}")
            d.resize((end,))
            d[start:end] = codes[row]
        with self._stage_returned:
            self._spare_stages.append(stage)
            self._stage_returned.notify()

    def _free_stage(self) -> np.ndarray:
        """A staging buffer whose codes are written: waits (bounded memory) while the
        helper still writes MAX_STAGES of them."""
        with self._stage_returned:
            while not self._spare_stages:
                failed = self._behind is None or self._behind.failure is not None
                if self._stages_made < MAX_STAGES or failed:
                    self._stages_made += 1
                    return np.empty_like(self._stage)
                self._stage_returned.wait(0.05)
            return self._spare_stages.pop()

    def _handle(self, path: str) -> h5py.Dataset:
        """A dataset under /entry, looked up once: h5py's path lookup costs more than the
        write of a block, and the writer writes the same datasets all run long."""
        d = self._handles.get(path)
        if d is None:
            d = self._handles[path] = self._require_open()["entry"][path]
        return d

    def _require_open(self) -> h5py.File:
        if self._file is None:
            raise RuntimeError("run file is not open")
        return self._file

    @property
    def raw_samples_written(self) -> int:
        return self._raw_written + self._staged

    # -- closing --------------------------------------------------------------------
    def close(self, status: str, error: str = "", extra_attrs: dict[str, Any] | None = None):
        """Write what is staged, end SWMR, and record the final status. Idempotent.

        Whatever fails here, the data already flushed stays readable; the status write is
        attempted even if the last data write failed. The room the writer kept (its close
        reserve, rig/runfile/reserve.py) is given back when the last flush fails for want
        of it (then the flush is tried again), and before the final status is written.
        HDF5's complaints while it closes a file it could not write are collected, not
        printed: they are part of the error the file and the command report.
        """
        if self.closed or not self.created:
            return
        if status not in STATUSES:
            raise ValueError(f"status must be one of {STATUSES}")
        self.closed = True
        with _collecting_hdf5_complaints() as complaints:
            write_error = self._end_swmr_session()
            self._reserve.give_back()
            self.close_error = self._write_final_status(
                status, (error or "") + write_error, extra_attrs or {}
            )
        _LIVE_WRITERS.pop(str(self.path), None)
        if complaints and not self.close_error and not write_error:
            self.close_error = f"closing the run file: {complaints[0]}"

    def _end_swmr_session(self) -> str:
        """The last flush and the end of SWMR writing; what failed, as "; ..." text."""
        write_error = ""
        if self._file is None:
            return write_error
        try:
            try:
                self._flush()
                self._settle()
            except Exception:  # the disk is full: the reserve's room is for this
                self._reserve.give_back()
                self._settle()
                self._flush()
        except Exception as exc:  # keep going: the status must still be written
            write_error = f"; the last data write failed: {_first(exc)}"
        try:
            self._file.close()
        except Exception as exc:
            write_error += f"; closing the SWMR session failed: {_first(exc)}"
        finally:
            self._file = None
            self._handles = {}
        return write_error

    def _write_final_status(self, status: str, error: str, extra: dict[str, Any]) -> str:
        """The final status (after SWMR, ADR 0003); returns why it could not be written.

        A status write that runs out of room half-way would leave the file marked open
        for writing, and no reader would open it again: with less than STATUS_ROOM_BYTES
        free it is not tried, and the file keeps its data with the status `running`."""
        free = free_bytes(self.path.parent)
        if free is not None and free < STATUS_ROOM_BYTES:
            return (
                f"the final status could not be written: the disk holding {self.path.parent} "
                "is full; the file keeps its data, marked running"
            )
        try:
            # no file lock: a viewer holding the file open (SWMR, h5web, silx) must not
            # stop the final status from being written
            with h5py.File(self.path, "r+", libver="latest", locking=False) as f:
                f.attrs["status"] = status
                f.attrs["error"] = error
                f.attrs["finished_at"] = utc_now_iso()
                for key, value in extra.items():
                    f.attrs[key] = value
                f["entry"].create_dataset("end_time", data=f.attrs["finished_at"])
        except Exception as exc:  # never crash: say so
            return f"the final status could not be written: {_first(exc)}"
        return ""


MAX_STAGES = 4
"""Staging buffers at most (3.1 MB of volts each for three channels): the loop waits for
the helper's writes beyond them, so a slow disk holds up the run, never the memory."""

STATUS_ROOM_BYTES = 2_000_000
"""Free space the final status write needs before it is tried (it takes a few kB)."""


def _first(exc: BaseException | None) -> str:
    """HDF5's error in one line (its file-write errors run over several)."""
    lines = str(exc or "").strip().splitlines()
    return lines[0] if lines else type(exc).__name__


@contextlib.contextmanager
def _collecting_hdf5_complaints():
    """h5py reports an HDF5 error met while it releases an object (a flush on a full
    disk) by printing its traceback (`sys.excepthook`, then `sys.unraisablehook`): while
    the writer closes, collect them instead."""
    import sys

    complaints: list[str] = []
    previous = sys.unraisablehook, sys.excepthook

    def unraisable(unraisable) -> None:
        if unraisable.exc_value is not None:
            complaints.append(_first(unraisable.exc_value))

    def printed(kind, value, traceback) -> None:
        complaints.append(_first(value))

    sys.unraisablehook, sys.excepthook = unraisable, printed
    try:
        yield complaints
    finally:
        sys.unraisablehook, sys.excepthook = previous


_LIVE_WRITERS: dict[str, RunFileWriter] = {}
_WATCHING: list = []


def _watch_for_silent_write_failures() -> None:
    """Once per process: an HDF5 error h5py meets while it releases an object (a chunk
    written out on eviction, on a disk that just filled) is printed with its traceback
    (through `sys.excepthook`, then `sys.unraisablehook`) while the run goes on, its
    data not written. One that names a live run file marks that writer instead (the run
    ends at its next flush); anything else goes where it went before."""
    import sys

    if _WATCHING:
        return
    previous_unraisable, previous_except = sys.unraisablehook, sys.excepthook

    def unraisable_hook(unraisable) -> None:
        if not _marked_a_writer(unraisable.exc_value):
            previous_unraisable(unraisable)

    def except_hook(kind, value, traceback) -> None:
        if not _marked_a_writer(value):
            previous_except(kind, value, traceback)

    sys.unraisablehook, sys.excepthook = unraisable_hook, except_hook
    _WATCHING.append((unraisable_hook, except_hook))


def _marked_a_writer(exc: BaseException | None) -> bool:
    text = str(exc or "")
    for name, writer in list(_LIVE_WRITERS.items()):
        if f"filename = '{name}'" in text:
            if not writer.silent_write_failure:
                writer.silent_write_failure = _first(exc)
            return True
    return False


class RunFileWriteError(RunFailed):
    """The run file could not be written: the run must end (rig.errors.RunFailed maps it)."""


def _open_swmr_writer(path: Path) -> h5py.File:
    """Reopen the finished layout straight into SWMR writing, in one call: opening it for
    writing first and switching to SWMR after would leave, for a moment, a file that a
    crash marks as open for writing and no SWMR reader can open. No file lock: readers
    (the window, `rig show`, h5web) must never be able to stop the writer."""
    from h5py import h5f, h5p

    fapl = h5p.create(h5p.FILE_ACCESS)
    fapl.set_libver_bounds(h5f.LIBVER_LATEST, h5f.LIBVER_LATEST)
    fapl.set_file_locking(False, True)
    fid = h5f.open(os.fsencode(path), h5f.ACC_RDWR | h5f.ACC_SWMR_WRITE, fapl=fapl)
    return h5py.File(fid)


def file_size_limit_bytes() -> int | None:
    """The largest file this process may write (POSIX RLIMIT_FSIZE); None: no limit."""
    try:
        import resource
    except ImportError:  # Windows has no such limit
        return None
    soft, _ = resource.getrlimit(resource.RLIMIT_FSIZE)
    return None if soft == resource.RLIM_INFINITY else int(soft)


RAW_CHUNK_SAMPLES = 8_192
"""16 KiB of codes a chunk (41 ms at 200 kS/s). A full staging buffer is written as whole
chunks, each compressed once; a flush between writes the partial last chunk, which HDF5
compresses and stores again, in new space, when it fills. Small chunks keep that space
small: at real time's flush cadence 64 Ki-sample chunks made the file twice the size of
its compressed data, 8 Ki-sample chunks 15 % more (bench/bench_compression.py, ADR 0002)."""


def _raw_stream(daq: h5py.Group, name: str, filters: dict[str, Any]) -> h5py.Dataset:
    """One raw stream: resizable int16 codes, chunked as the writer streams them."""
    return daq.create_dataset(
        name, shape=(0,), maxshape=(None,), dtype="i2", chunks=(RAW_CHUNK_SAMPLES,), **filters
    )


def _chunk_rows(dtype: str) -> int:
    """4096 rows of numbers a chunk; text columns (the event log) in chunks of ~32 kB, so
    a run with a few events does not carry a megabyte of empty strings."""
    itemsize = np.dtype(dtype).itemsize
    return 4096 if itemsize <= 8 else max(64, 32_768 // itemsize)


def _raw_code_attrs(d: h5py.Dataset, channel: RawChannel, sample_rate_hz: float) -> None:
    """Say, in the words of each kind of reader, that the values are codes, not volts.

    NeXus readers (h5web, silx, nexusformat) show `units` and `long_name`: the stored unit
    is "counts" and the name says how to get volts. CF readers (xarray, netCDF tools)
    unpack `scale_factor` and `add_offset` themselves; CF would put the unpacked unit in
    `units`, which would label raw codes "V" in every NeXus viewer, so the volts' unit is
    in `unpacked_units` instead.
    """
    volts_per_code = channel.code_width_v
    d.attrs["units"] = "counts"
    d.attrs["long_name"] = (
        f"{channel.name}: 16-bit ADC codes (volts = code x {volts_per_code:.6g} V)"
    )
    d.attrs["scale_factor"] = volts_per_code
    d.attrs["add_offset"] = 0.0
    d.attrs["unpacked_units"] = "V"
    d.attrs["volts_per_code"] = volts_per_code
    d.attrs["sample_rate_hz"] = sample_rate_hz
    d.attrs["physical_channel"] = channel.physical_channel
    d.attrs["range_v"] = [-channel.half_range_v, channel.half_range_v]
    d.attrs["description"] = (
        "raw 16-bit ADC codes, not volts: volts = code * scale_factor + add_offset"
    )


def _every_group_has_a_class(f: h5py.File) -> None:
    """NeXus needs an NX_class on every group; a protocol's own groups without one
    (e.g. entry/scan) hold other groups and tables, i.e. they are NXcollections."""

    def visit(_name: str, obj) -> None:
        if isinstance(obj, h5py.Group) and "NX_class" not in obj.attrs:
            obj.attrs["NX_class"] = "NXcollection"

    f.visititems(visit)


def json_attr(value: Any) -> str:
    return json.dumps(value, sort_keys=True, default=str)
