"""The `rig` command's entry point: it takes the stop signals before anything is imported.

Between Python's start and the command line's own handlers (rig.engine.signals, put in
by `rig.cli.main`) the command line's imports take about 0.1 s, more on a loaded machine.
A Ctrl-C there met Python's default, a KeyboardInterrupt traceback out of the middle of an
import, and SIGTERM ended the process with -15. Nothing is open or energised that early,
so this handler ends the process at once, with one line and exit 130 (a command stopped
before it started). It is the first thing the `rig` command and `python -m rig` run.
"""

from __future__ import annotations

import os
import signal

BEFORE_THE_START_EXIT = 130


_ENDING: list[bool] = []


def _before_the_start(signum, frame) -> None:
    if not _ENDING:  # a burst: the next signal may run this again before the exit
        _ENDING.append(True)
        try:
            os.write(2, b"rig: interrupted before it started\n")
        except OSError:  # no stderr to say it on: the exit code says it
            pass
    os._exit(BEFORE_THE_START_EXIT)  # nothing to close: nothing has been opened yet


def take_the_stop_signals() -> None:
    """Every stop signal ends the process with one line until the command's own handlers
    replace these (the same signals as rig.engine.signals.STOP_SIGNALS)."""
    for name in ("SIGINT", "SIGTERM", "SIGBREAK"):
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), _before_the_start)


def main() -> int:
    """The `rig` console script."""
    take_the_stop_signals()
    from rig.cli import main as command_line

    return command_line()
