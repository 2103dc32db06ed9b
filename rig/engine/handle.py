"""A run going on in its own thread, steered from any other (`rig.start`, the window).

A script's run must end through the normal shutdown however the script ends. Ctrl-C
goes to the main thread only: the run would go on regulating, and a second Ctrl-C would
end the process mid-run, the pump at its last duty. So, for every handle alive: Ctrl-C
(while the main thread runs: the script gets its KeyboardInterrupt as always) stops the
run; the main thread's end (an exception, or the script's last line) stops it; and a
Ctrl-C while the interpreter waits for the run's shutdown only says so. The run's thread
is a daemon and the wait is the handle's own, at exit, with its own Ctrl-C handler: a
Ctrl-C that interrupts threading's `join()` on Python 3.11 leaves the thread marked as
finished, and the interpreter would not wait for it at all.
"""

from __future__ import annotations

import atexit
import signal
import threading
import time
from collections.abc import Iterable
from pathlib import Path

from rig.engine.control import RunControl
from rig.engine.delivery import EventBus, Subscriber
from rig.engine.events import Event, RunStarted
from rig.engine.protocol import PreparedRun
from rig.engine.runner import execute


class RunHandle:
    """A run going on in its own thread, steered from any other.

    `pause()` holds the current setpoint (acquiring and logging go on, the protocol's
    timeline stops); `resume()` goes on; `stop()` ends the run through the shutdown a
    Ctrl-C gets, status aborted. `wait()` returns the outcome, or raises what stopped
    the run from starting (a UsageError found once devices were asked for).
    """

    def __init__(self, run: PreparedRun, subscribers: Iterable[Subscriber] = ()) -> None:
        self.protocol = run.protocol.name
        self.control = RunControl()
        self._started = threading.Event()
        self._finished = threading.Event()
        self.path: Path | None = None
        self.run_uid = ""
        self.outcome = None
        self._error: BaseException | None = None
        self._bus = EventBus(subscribers)
        self._bus.record_with(self._note_start)
        self._thread = threading.Thread(
            # a daemon, so that the interpreter's exit waits for it in _finish_runs_at_exit,
            # where a Ctrl-C cannot end the wait (threading's own join at exit would let the
            # first one through, with a traceback, and the next ones tear the run down)
            target=self._run,
            args=(run,),
            name=f"rig run {self.protocol}",
            daemon=True,
        )
        _LIVE.append(self)
        _stop_with_the_interpreter()
        self._thread.start()

    def _note_start(self, event: Event) -> None:
        if isinstance(event, RunStarted):
            self.path = Path(event.path)
            self.run_uid = event.run_uid
            self._started.set()

    def _run(self, run: PreparedRun) -> None:
        try:
            self.outcome = execute(run, control=self.control, bus=self._bus)
        except BaseException as exc:  # handed to wait(); the session already made it safe
            self._error = exc
        finally:
            self._started.set()
            _LIVE.remove(self)
            self._finished.set()

    # -- steering --------------------------------------------------------------------
    def pause(self) -> None:
        self.control.pause()

    def resume(self) -> None:
        self.control.resume()

    def stop(self, reason: str = "stopped by the operator") -> None:
        self.control.stop(reason)

    # -- watching --------------------------------------------------------------------
    @property
    def done(self) -> bool:
        return self._finished.is_set()

    @property
    def status(self) -> str:
        if self.outcome is not None:
            return self.outcome.status
        if self._error is not None:
            return "refused"
        if self.done:
            return "failed"
        if self.control.stop_reason is not None:
            return "stopping"
        return "paused" if self.control.pause_wanted else "running"

    def wait_started(self, timeout: float | None = None) -> bool:
        """Until the run file exists (or the run could not start)."""
        return self._started.wait(timeout)

    def wait(self, timeout: float | None = None):
        self._finished.wait(timeout)
        if not self._finished.is_set():
            raise TimeoutError(f"the run is still going after {timeout} s")
        if self._error is not None:
            raise self._error
        return self.outcome


_LIVE: list[RunHandle] = []
"""Handles whose run is going on (appends and removals only: a signal handler reads it)."""
_WATCHED: list[bool] = []
INTERPRETER_EXIT = "stopped: the script ended (the interpreter is exiting)"


EXIT_WAIT_S = 60.0
"""How long the interpreter's exit waits for the runs' shutdowns (each takes about a
second once stopped)."""


def _finish_runs_at_exit() -> None:
    from rig.engine.signals import say_from_handler

    def only_say_so(signum, frame) -> None:
        say_from_handler(b"rig: Ctrl-C noted; the run is stopping (pump off)\n")

    if _LIVE and threading.current_thread() is threading.main_thread():
        # from here on a Ctrl-C cannot end this wait, whichever thread started the runs
        signal.signal(signal.SIGINT, only_say_so)
    _stop_all(INTERPRETER_EXIT)
    deadline = time.monotonic() + EXIT_WAIT_S
    for handle in list(_LIVE):
        while time.monotonic() < deadline:
            try:
                if handle._finished.wait(0.1):
                    break
            except KeyboardInterrupt:  # one that came before the handler above was in
                only_say_so(signal.SIGINT, None)
    if any(not h._finished.is_set() for h in _LIVE):
        say_from_handler(
            f"rig: error: a run's shutdown did not end within {EXIT_WAIT_S:g} s of the "
            "interpreter's exit; check that the pump is off\n".encode()
        )


def _stop_all(reason: str) -> None:
    for handle in list(_LIVE):
        handle.control.stop(reason)


def _stop_with_the_interpreter() -> None:
    """Once per process: Ctrl-C and the main thread's end stop every live handle's run."""
    if _WATCHED:
        return
    _WATCHED.append(True)

    def when_the_main_thread_ends() -> None:
        threading.main_thread().join()
        _stop_all(INTERPRETER_EXIT)

    threading.Thread(target=when_the_main_thread_ends, name="rig runs", daemon=True).start()
    atexit.register(_finish_runs_at_exit)
    if threading.current_thread() is not threading.main_thread():
        return  # signals are the main thread's to take; its end still stops the runs
    previous = signal.getsignal(signal.SIGINT)

    def on_ctrl_c(signum, frame) -> None:
        from rig.engine.signals import say_from_handler

        running = bool(_LIVE)
        _stop_all("stopped by Ctrl-C")  # lock-free: a list append per run
        if not threading.main_thread().is_alive():  # the interpreter waits for the runs
            if running:
                say_from_handler(b"rig: Ctrl-C noted; the run is stopping (pump off)\n")
            return
        if callable(previous):
            previous(signum, frame)  # the script's own Ctrl-C (KeyboardInterrupt)
        elif previous != signal.SIG_IGN:
            raise KeyboardInterrupt

    signal.signal(signal.SIGINT, on_ctrl_c)
