"""Reading a run file: typed access for `rig show`, the window, tests and notebooks.

    f = rig.open_run("runs/pressure-sweep-....h5")
    f.status, f.protocol, f.steps["mean_displacement_um"], f.raw_volts("deflection_signal")

Files are opened read-only in SWMR mode, so a run still being written can be read (and
followed: `refresh()` reopens it and sees everything flushed since), and without HDF5's
file lock, so a reader never stops the writer from recording the final status. What is
not an afm-rig run file, or is damaged, raises `RunFileError` with one line.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rig.errors import UsageError

FORMAT = "afm-rig-run"
WRITER_BUSY_WAIT_S = 2.0
"""How long a reader waits for a writer that is recording the run's final status."""
STALE_AFTER_S = 30.0
"""A file still marked running that has not changed for this long has lost its writer
(the writer flushes at least every 0.15 s of wall time while it runs)."""


class RunFileError(UsageError):
    """Not a readable afm-rig run file."""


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


def _plain(value: Any) -> Any:
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value


def open_h5(path: Path):
    """h5py file, read-only, SWMR, no file lock; RunFileError for what is not HDF5."""
    import h5py

    if not path.is_file():
        raise RunFileError(f"{path} is not a file")
    deadline = time.monotonic() + WRITER_BUSY_WAIT_S
    while True:
        try:
            return h5py.File(path, "r", libver="latest", swmr=True, locking=False)
        except OSError as exc:
            text = str(exc)
            first = text.splitlines()[0] if text else type(exc).__name__
            if "not already open for SWMR writing" not in text:
                raise RunFileError(f"{path} is damaged or not an HDF5 file ({first})") from None
            if time.monotonic() > deadline:
                raise RunFileError(
                    f"{path} is marked open for writing by a writer that is gone (killed "
                    "while it recorded the final status); `h5clear -s` on a copy clears it"
                ) from None
            # the writer is recording the final status (a few milliseconds): wait for it
            time.sleep(0.02)


class RunReader:
    def __init__(self, path: str | Path, *, follow: bool = False) -> None:
        self.path = Path(path)
        self.follow = follow
        self._file = None
        self._open()

    def _open(self) -> None:
        f = open_h5(self.path)
        try:
            if _plain(f.attrs.get("format")) != FORMAT:
                raise RunFileError(f"{self.path} is not an afm-rig run file (no format = {FORMAT})")
            if "entry" not in f:
                raise RunFileError(f"{self.path} is damaged: it has no entry group")
        except Exception:
            f.close()
            raise
        self._file = f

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
    def attrs(self) -> dict[str, Any]:
        return {k: _plain(v) for k, v in self.h5.attrs.items()}

    def attr(self, name: str, default: Any = None) -> Any:
        return _plain(self.h5.attrs.get(name, default))

    @property
    def status(self) -> str:
        return str(self.attr("status", "unknown"))

    @property
    def error(self) -> str:
        return str(self.attr("error", ""))

    @property
    def protocol(self) -> str:
        return str(self.attr("protocol", ""))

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
    def table(self, name: str) -> dict[str, np.ndarray]:
        """Columns of entry/<name> (control, steps, bins, ...), trimmed to a common length
        (a reader may catch a flush between two columns)."""
        group = self.h5["entry"].get(name)
        if group is None:
            return {}
        columns = {}
        for key, d in group.items():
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
    def sample_rate_hz(self) -> float:
        return float(self.h5["entry/daq"].attrs["sample_rate_hz"])

    @property
    def channels(self) -> list[str]:
        return list(self.h5["entry/daq"].keys())

    def raw_samples(self, channel: str) -> int:
        d = self.h5["entry/daq"][channel]
        d.id.refresh()
        return int(d.shape[0])

    def raw_volts(self, channel: str, start: int = 0, stop: int | None = None) -> np.ndarray:
        """Samples of one channel in volts (codes x scale_factor + add_offset)."""
        d = self.h5["entry/daq"].get(channel)
        if d is None:
            raise RunFileError(f"{self.path} has no raw channel {channel!r}: {self.channels}")
        d.id.refresh()
        codes = d[start:stop]
        return codes * float(d.attrs["scale_factor"]) + float(d.attrs.get("add_offset", 0.0))

    # -- scans -----------------------------------------------------------------------
    def scan_lines(self) -> list[ScanLine]:
        scan = self.h5["entry"].get("scan")
        if scan is None:
            return []
        lines = []
        for pass_name in sorted(k for k in scan if k.startswith("pass")):
            group = scan[pass_name]
            for line_name in sorted(k for k in group if k.startswith("line")):
                line = group[line_name]
                if line["height_nm"].shape[0] == 0:
                    continue  # not scanned yet (or the run stopped before it)
                truth = line.get("tip_in_contact_truth")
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

    def images(self) -> dict[str, dict[str, Any]]:
        """Per pass (and retrace): the raster image (nm, NaN where not scanned) and axes."""
        scan = self.h5["entry"].get("scan")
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
