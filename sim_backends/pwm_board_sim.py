"""A simulated PWM board on a pseudo-terminal, so the real pyserial driver opens a real tty.

The board serves docs/pwm-board-protocol.md on the master side of a pty pair, on its own
thread, and drives a callback with the duty it outputs (the rig passes the world's
`set_compressor_duty`). Its watchdog runs on the wall clock, because it emulates a piece of
hardware that runs on its own: if no valid command arrives within the armed time, the duty
goes to 0 and the board latches "tripped" until STOP.

Scripted faults: `go_silent` (the link is dead: nothing arrives, nothing is answered),
`garble_replies` (commands are obeyed, replies are corrupted), `heal`.

POSIX only (os.openpty). On Windows use a com0com virtual port pair and a board emulator on
the other end; this class says so instead of failing obscurely.
"""

from __future__ import annotations

import os
import re
import select
import threading
import time
from collections.abc import Callable
from types import TracebackType

from drivers.errors import DeviceNotFoundError

MAX_LINE = 64  # characters per command line, as the protocol allows
WATCHDOG_MIN_MS, WATCHDOG_MAX_MS = 20, 60_000
_POLL_S = 0.002  # how often the board thread looks at its watchdog

_DUTY = re.compile(r"(0|1|0\.[0-9]{1,4}|1\.0{1,4})")
_MS = re.compile(r"[0-9]{1,5}")


class PwmBoardSim:
    """Use as `with PwmBoardSim(world.set_compressor_duty) as tty_path: ...`."""

    def __init__(
        self,
        set_duty: Callable[[float], None] | None = None,
        *,
        serial: str = "SIM0001",
        firmware: str = "1.0-sim",
        frequency_hz: int = 20_000,
        counts_per_period: int = 800,  # a 16 MHz timer at 20 kHz: 800 counts per period
    ) -> None:
        self._output = set_duty or (lambda duty: None)
        self.serial = serial
        self.firmware = firmware
        self.frequency_hz = frequency_hz
        self.counts_per_period = counts_per_period
        self._lock = threading.Lock()
        self._duty = 0.0
        self._watchdog_ms = 0  # power-up: disarmed
        self._tripped = False
        self._last_feed = time.monotonic()
        self._silent = False
        self._garbled = False
        self.commands: list[str] = []  # every line received, for tests
        self._master: int | None = None
        self._slave: int | None = None
        self._thread: threading.Thread | None = None
        self._stopping = threading.Event()
        self.tty_path = ""

    # -- life cycle ------------------------------------------------------------------------

    def __enter__(self) -> str:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()

    def start(self) -> str:
        """Power the board up on a new pty; return the tty path a serial driver opens."""
        if not hasattr(os, "openpty"):
            raise DeviceNotFoundError(
                "the simulated PWM board needs a POSIX pseudo-terminal (os.openpty); on "
                "Windows pair two ports with com0com and serve the protocol on one of them"
            )
        import tty  # POSIX-only module

        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)  # no echo, no line editing, before any client opens it
        self.tty_path = os.ttyname(self._slave)
        self._apply(0.0)
        self._stopping.clear()
        self._thread = threading.Thread(target=self._serve, name="pwm-board-sim", daemon=True)
        self._thread.start()
        return self.tty_path

    def stop(self) -> None:
        """Power the board off: the output goes low and the pty closes."""
        self._stopping.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        for fd in (self._master, self._slave):
            if fd is not None:
                os.close(fd)
        self._master = self._slave = None
        self._apply(0.0)

    # -- what the board is doing (for tests and the rig) ------------------------------------

    @property
    def duty(self) -> float:
        with self._lock:
            return self._duty

    @property
    def watchdog_ms(self) -> int:
        with self._lock:
            return self._watchdog_ms

    @property
    def tripped(self) -> bool:
        with self._lock:
            return self._tripped

    def go_silent(self) -> None:
        with self._lock:
            self._silent = True

    def garble_replies(self) -> None:
        with self._lock:
            self._garbled = True

    def heal(self) -> None:
        with self._lock:
            self._silent = self._garbled = False

    # -- the board's firmware ----------------------------------------------------------------

    def _apply(self, duty: float) -> None:
        counts = round(duty * self.counts_per_period)
        self._duty = counts / self.counts_per_period
        self._output(self._duty)

    def _serve(self) -> None:
        pending = b""
        assert self._master is not None
        while not self._stopping.is_set():
            ready, _, _ = select.select([self._master], [], [], _POLL_S)
            if ready:
                try:
                    data = os.read(self._master, 1024)
                except OSError:
                    break
                with self._lock:
                    silent = self._silent
                if not silent:
                    pending += data
                    while b"\n" in pending:
                        line, pending = pending.split(b"\n", 1)
                        self._reply(self._handle_line(line))
                    if len(pending) > MAX_LINE:  # no newline in sight: discard, as firmware
                        pending = b""
                        self._reply("ERR 3 line too long")
            self._check_watchdog()

    def _check_watchdog(self) -> None:
        with self._lock:
            armed = self._watchdog_ms
            late = (time.monotonic() - self._last_feed) * 1e3 > armed
            if armed and late and not self._tripped:
                self._tripped = True
                self._apply(0.0)

    def _reply(self, text: str) -> None:
        with self._lock:
            garbled = self._garbled
        data = (text + "\r\n").encode("ascii")  # CR LF, as Arduino's println sends
        if garbled:
            data = b"\x15" + bytes(reversed(data[:-2])) + b"\xfe\r\n"
        assert self._master is not None
        os.write(self._master, data)

    def _handle_line(self, raw: bytes) -> str:
        text = raw.removesuffix(b"\r").decode("ascii", errors="replace")
        with self._lock:
            self.commands.append(text)
            if len(raw) > MAX_LINE:
                return "ERR 3 line too long"
            reply = self._execute(text)
            if not reply.startswith("ERR"):
                self._last_feed = time.monotonic()  # only valid commands feed the watchdog
            return reply

    def _execute(self, text: str) -> str:
        command, _, argument = text.partition(" ")
        if text == "*IDN?":
            return f"AFMRIG-PWM,{self.serial},{self.firmware}"
        if text == "FREQ?":
            return f"FREQ {self.frequency_hz}"
        if text == "PWM?":
            return f"PWM {self._duty:.4f}"
        if text == "WDT?":
            return f"WDT {self._watchdog_ms}"
        if text == "STAT?":
            state = "TRIPPED" if self._tripped else ("RUN" if self._duty > 0 else "IDLE")
            return f"STAT {state}"
        if text == "STOP":
            self._tripped = False
            self._apply(0.0)
            return "OK"
        if command == "PWM" and argument:
            if not _DUTY.fullmatch(argument):
                return "ERR 2 duty must be 0..1 with at most 4 decimals"
            duty = float(argument)
            if duty > 0 and self._tripped:
                return "ERR 4 watchdog tripped, send STOP"
            if duty > 0 and not self._watchdog_ms:
                return "ERR 5 watchdog not armed, send WDT first"
            self._apply(duty)
            return "OK"
        if command == "WDT" and argument:
            if not _MS.fullmatch(argument):
                return "ERR 2 watchdog must be whole milliseconds"
            ms = int(argument)
            if ms != 0 and not WATCHDOG_MIN_MS <= ms <= WATCHDOG_MAX_MS:
                return f"ERR 2 watchdog must be 0 or {WATCHDOG_MIN_MS}..{WATCHDOG_MAX_MS} ms"
            if ms == 0 and self._duty > 0:
                return "ERR 2 cannot disarm the watchdog while the pump runs"
            self._watchdog_ms = ms
            return "OK"
        return "ERR 1 unknown command"
