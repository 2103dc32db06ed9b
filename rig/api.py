"""The rig as a Python library: run a protocol, start one and steer it, read its file.

    import rig
    outcome = rig.run("pressure-sweep", stop="4 kPa", step="1 kPa", dwell="200 ms", out="runs/")
    handle = rig.start("pressure-sweep", dwell="5 s", out="runs/", subscribers=[print])
    handle.pause(); handle.resume(); handle.stop(); outcome = handle.wait()
    f = rig.open_run(outcome.path)

Parameter values are text with units ("4 kPa"), pint quantities, or for unit-less
parameters plain values; they are checked exactly as on the command line.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

from rig.engine.delivery import Subscriber
from rig.engine.protocol import RunOptions
from rig.engine.runner import RunHandle, execute, prepare
from rig.protocols.registry import protocol as _protocol
from rig.protocols.registry import protocols as available_protocols


def _prepared(name: str, parameters: dict[str, Any], run_options: dict[str, Any], config):
    options = RunOptions(**run_options)
    return prepare(_protocol(name), parameters, options, config)


def run(
    protocol: str,
    *,
    out: str | Path = "runs",
    config=None,
    backend: str | None = None,
    seed: int | None = None,
    subscribers: Iterable[Subscriber] = (),
    pace: str | None = None,
    calibration_dir: str | Path | None = None,
    accept_calibration: bool = False,
    sample_name: str = "",
    operator: str = "",
    note: str = "",
    **parameters: Any,
):
    """Run `protocol` to its end in this thread; returns its RunOutcome.

    Bad input raises UsageError before anything moves; a run that starts always returns
    (its outcome's status says complete, aborted or failed, and the file says why)."""
    prepared = _prepared(
        protocol,
        parameters,
        dict(
            out=out,
            backend=backend,
            seed=seed,
            pace=pace,
            calibration_dir=Path(calibration_dir) if calibration_dir else None,
            accept_calibration=accept_calibration,
            sample_name=sample_name,
            operator=operator,
            note=note,
        ),
        config,
    )
    return execute(prepared, subscribers=subscribers)


def start(
    protocol: str,
    *,
    out: str | Path = "runs",
    config=None,
    backend: str | None = None,
    seed: int | None = None,
    subscribers: Iterable[Subscriber] = (),
    pace: str | None = None,
    calibration_dir: str | Path | None = None,
    accept_calibration: bool = False,
    sample_name: str = "",
    operator: str = "",
    note: str = "",
    **parameters: Any,
) -> RunHandle:
    """Start `protocol` in a worker thread and return its handle at once.

    Parameters are checked here (UsageError); pause(), resume() and stop() work from any
    thread; wait() returns the outcome."""
    prepared = _prepared(
        protocol,
        parameters,
        dict(
            out=out,
            backend=backend,
            seed=seed,
            pace=pace,
            calibration_dir=Path(calibration_dir) if calibration_dir else None,
            accept_calibration=accept_calibration,
            sample_name=sample_name,
            operator=operator,
            note=note,
        ),
        config,
    )
    return RunHandle(prepared, subscribers)


def open_run(path: str | Path, *, follow: bool = False):
    """The reader of a run file (rig/runfile_reader.py); `follow` for one still written."""
    from rig.runfile_reader import RunReader

    return RunReader(path, follow=follow)


__all__ = ["available_protocols", "open_run", "run", "start"]
