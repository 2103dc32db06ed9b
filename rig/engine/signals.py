"""Ctrl-C, SIGTERM (and Ctrl-Break on Windows) as stop requests, never as exceptions.

The handler only records the request on a RunControl; the control loop acts on it at
its next block and the run ends through its shutdown, status aborted. Raising from a
handler instead lands wherever the interpreter happens to be (inside a weakref callback,
say) and can be swallowed there; a recorded request cannot.

The command line installs a handler for its whole life (`process_control`), so a signal
that arrives before the run has started, or after it ended (while the plot is drawn),
is kept too and ends the command with exit 1 and one line, not a traceback or -15.
Commands that run no protocol (a server, a model study) are interrupted as usual
(`interrupt_instead`): for them a recorded request would never be looked at.
Outside the main thread (a run started from a window or a notebook) signals are not
ours to take.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from collections.abc import Iterator

from rig.engine.control import RunControl

STOP_SIGNALS = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGBREAK") if hasattr(signal, name)
)
_PROCESS_CONTROL: RunControl | None = None
_INTERRUPT = False
_PREVIOUS: dict = {}


def _reason(signum: int) -> str:
    name = signal.Signals(signum).name
    return "stopped by Ctrl-C" if name == "SIGINT" else f"stopped by {name}"


def _handler_for(control: RunControl, *, process_wide: bool = False):
    def handler(signum, frame):
        if process_wide and _INTERRUPT:
            raise KeyboardInterrupt
        first = control.stop_reason is None
        control.stop(_reason(signum))
        if not first:
            name = signal.Signals(signum).name
            print(f"rig: {name} noted; the run is already stopping", file=sys.stderr)

    return handler


def install_process_handlers() -> RunControl:
    """The command's own control, taking every stop signal from now on (main thread)."""
    global _PROCESS_CONTROL, _INTERRUPT
    _PROCESS_CONTROL = RunControl()
    _INTERRUPT = False
    if threading.current_thread() is threading.main_thread():
        for sig in STOP_SIGNALS:
            _PREVIOUS[sig] = signal.signal(sig, _handler_for(_PROCESS_CONTROL, process_wide=True))
    return _PROCESS_CONTROL


def release_process_handlers(*, restore: bool) -> None:
    """The command is over: its control goes, so a process that goes on (main() called
    from a script or a test) does not hand its stop request to later runs. `restore`
    puts the previous handlers back; a process about to exit keeps ours, so that a late
    signal still cannot turn its exit into a traceback or -15."""
    global _PROCESS_CONTROL, _INTERRUPT
    _PROCESS_CONTROL = None
    _INTERRUPT = False
    if restore and threading.current_thread() is threading.main_thread():
        for sig, previous in _PREVIOUS.items():
            signal.signal(sig, previous)
    _PREVIOUS.clear()


def interrupt_instead() -> None:
    """From now on a stop signal interrupts (KeyboardInterrupt): for commands whose work
    is not a run with a control loop to act on the request."""
    global _INTERRUPT
    _INTERRUPT = True


def process_control() -> RunControl | None:
    """The control the command line installed, or None (the API, tests, a window)."""
    return _PROCESS_CONTROL


@contextlib.contextmanager
def stop_on_signals(control: RunControl) -> Iterator[None]:
    """During a run: stop signals become stop requests on the run's control."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {sig: signal.signal(sig, _handler_for(control)) for sig in STOP_SIGNALS}
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
