"""The serial PWM board for the micro-compressor: a PwmOutput over pyserial.

The board speaks the line protocol of docs/pwm-board-protocol.md (`*IDN?`, `PWM <duty>`,
`PWM?`, `WDT <ms>`, `STOP`, ...). Every command is answered, and every answer is checked
strictly: a reply that is not exactly what the protocol allows is a `DeviceError` naming the
command and the reply, no reply within the timeout is a `DeviceTimeoutError`.

Safety rests on the board, not on this process: `start` arms the board's watchdog, and the
board stops the pump by itself when no command arrives for that long (a crashed or hung
host). Every `set_duty` feeds the watchdog, so the control loop must write the duty every
loop period, even when it has not changed. `close` sends STOP before closing the port.

pyserial is imported when the board is opened, so this module imports without it.
"""

from __future__ import annotations

import math
import re
import time
from dataclasses import dataclass
from types import TracebackType
from typing import Any

from drivers.errors import DeviceError, DeviceNotFoundError, DeviceTimeoutError, LimitError

PRODUCT = "AFMRIG-PWM"
DEFAULT_BAUDRATE = 115_200
WATCHDOG_MIN_MS, WATCHDOG_MAX_MS = 20, 60_000  # the range the protocol lets a board accept
MAX_REPLY_BYTES = 80  # the protocol caps a reply at 64 characters; more is garbage

_IDN = re.compile(rf"{PRODUCT},([A-Za-z0-9_-]{{1,16}}),([A-Za-z0-9._+-]{{1,16}})")
_FREQ = re.compile(r"FREQ ([1-9][0-9]{0,6})")
_PWM = re.compile(r"PWM ([01]\.[0-9]{4})")
_WDT = re.compile(r"WDT ([0-9]{1,5})")
_ERR = re.compile(r"ERR ([0-9]{1,3}) ([ -~]{1,60})")

ERR_WATCHDOG_TRIPPED = 4


class PwmBoardError(DeviceError):
    """The board answered `ERR <code> <text>`. `code` is the protocol's error code."""

    def __init__(self, message: str, code: int) -> None:
        super().__init__(message)
        self.code = code


class WatchdogTrippedError(PwmBoardError):
    """The board's watchdog stopped the pump because commands stopped; STOP clears it."""


@dataclass(frozen=True)
class BoardIdentity:
    product: str
    serial: str
    firmware: str


class SerialPwmBoard:
    """The PWM board on a serial port. Use as `with SerialPwmBoard("COM5") as board: ...`.

    port: a device ("COM5", "/dev/ttyACM0") or a pyserial URL ("socket://host:4001").
    timeout_s: how long to wait for each reply.
    watchdog_ms: armed on `start`; the pump stops if no command arrives for this long.
    boot_wait_s: wait after opening before the first command (an Arduino Uno resets when
        the port opens and needs about 2 s); 0 for boards that do not reset.
    Not thread-safe: one thread (the control loop) talks to the board.
    """

    def __init__(
        self,
        port: str,
        *,
        baudrate: int = DEFAULT_BAUDRATE,
        timeout_s: float = 0.2,
        watchdog_ms: int = 500,
        boot_wait_s: float = 0.0,
    ) -> None:
        if not WATCHDOG_MIN_MS <= watchdog_ms <= WATCHDOG_MAX_MS:
            raise LimitError(
                f"PWM board: watchdog {watchdog_ms} ms is outside "
                f"{WATCHDOG_MIN_MS}..{WATCHDOG_MAX_MS} ms"
            )
        self.port_name = port
        self.baudrate = baudrate
        self.timeout_s = timeout_s
        self.watchdog_ms = int(watchdog_ms)
        self.boot_wait_s = boot_wait_s
        self._port: Any | None = None
        self._serial: Any = None  # the pyserial module, once opened
        self._port_errors: tuple[type[BaseException], ...] = ()
        self._identity: BoardIdentity | None = None
        self._frequency_hz: float | None = None
        self._running = False
        self._duty = 0.0

    # -- opening and closing -------------------------------------------------------------

    def __enter__(self) -> SerialPwmBoard:
        self.open()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    @property
    def is_open(self) -> bool:
        return self._port is not None

    def open(self) -> None:
        """Open the port, check it is our board, read its carrier, put it in the safe state."""
        if self.is_open:
            return
        import serial  # pyserial: imported here so drivers import without it

        self._serial = serial
        self._port_errors = (serial.SerialException, OSError)
        try:
            import termios  # pyserial lets termios.error through on POSIX (e.g. a dead pty)

            self._port_errors += (termios.error,)
        except ImportError:
            pass
        try:
            self._port = serial.serial_for_url(
                self.port_name,
                baudrate=self.baudrate,
                timeout=self.timeout_s,
                write_timeout=self.timeout_s,
            )
        except (serial.SerialException, ValueError) as exc:
            raise DeviceNotFoundError(f"PWM board: cannot open {self.port_name}: {exc}") from None
        try:
            if self.boot_wait_s > 0:
                time.sleep(self.boot_wait_s)  # open time only, never in the control loop
            self._identity = self._identify()
            self._frequency_hz = float(self._match(_FREQ, "FREQ?").group(1))
            self._expect_ok("STOP")
        except BaseException:
            self._close_port()
            raise

    def _identify(self) -> BoardIdentity:
        reply = self._query("*IDN?")
        found = _IDN.fullmatch(reply)
        if found is None:
            raise DeviceError(
                f"PWM board on {self.port_name}: {reply!r} is not an {PRODUCT} board "
                f"(expected '{PRODUCT},<serial>,<firmware>' in reply to '*IDN?')"
            )
        return BoardIdentity(PRODUCT, found.group(1), found.group(2))

    def close(self) -> None:
        """Send STOP, then close the port, even if STOP fails (its error is raised after)."""
        try:
            self.safe_off()
        finally:
            self._running = False
            self._close_port()

    def _close_port(self) -> None:
        port, self._port = self._port, None
        if port is not None:
            port.close()

    # -- PwmOutput interface ---------------------------------------------------------------

    @property
    def frequency_hz(self) -> float:
        """The carrier the board reports (`FREQ?`); NaN until the board has been opened.
        (Not an exception: `isinstance(board, PwmOutput)` reads every member.)"""
        return math.nan if self._frequency_hz is None else self._frequency_hz

    @property
    def duty_fraction(self) -> float:
        return self._duty

    def start(self) -> None:
        """Open if needed, stop (clearing a tripped watchdog), arm the watchdog; duty 0."""
        self.open()
        self._duty = 0.0
        self._expect_ok("STOP")
        self._expect_ok(f"WDT {self.watchdog_ms}")
        armed = int(self._match(_WDT, "WDT?").group(1))
        if armed != self.watchdog_ms:
            raise DeviceError(
                f"PWM board on {self.port_name}: watchdog reads {armed} ms after "
                f"'WDT {self.watchdog_ms}'"
            )
        self._running = True

    def set_duty(self, duty_fraction: float) -> None:
        """Set the duty and feed the watchdog (call every loop period, changed or not)."""
        if not (math.isfinite(duty_fraction) and 0.0 <= duty_fraction <= 1.0):
            raise LimitError(f"PWM board: duty {duty_fraction!r} is outside 0..1")
        if not self._running:
            raise DeviceError(f"PWM board on {self.port_name}: set_duty before start")
        self._expect_ok(f"PWM {duty_fraction:.4f}")
        self._duty = float(duty_fraction)

    def safe_off(self) -> None:
        """STOP. A board never opened is left alone: at power-up it is off, and a pump left
        running by a crashed process is stopped by the watchdog that process armed.
        Raises if the board does not confirm: then nothing is known to be off."""
        self._duty = 0.0
        if self.is_open:
            self._expect_ok("STOP")

    # -- more than the interface -----------------------------------------------------------

    @property
    def identity(self) -> BoardIdentity:
        if self._identity is None:
            raise DeviceError(f"PWM board on {self.port_name}: not open")
        return self._identity

    def read_duty(self) -> float:
        """The duty the board is outputting now (after its own quantisation, or 0 after a
        watchdog trip)."""
        return float(self._match(_PWM, "PWM?").group(1))

    def describe(self) -> dict[str, object]:
        identity = self.identity
        return {
            "product": identity.product,
            "serial": identity.serial,
            "firmware": identity.firmware,
            "port": self.port_name,
            "baudrate": self.baudrate,
            "frequency_hz": self.frequency_hz,
            "watchdog_ms": self.watchdog_ms,
        }

    # -- the line protocol -----------------------------------------------------------------

    def _expect_ok(self, command: str) -> None:
        reply = self._query(command)
        if reply != "OK":
            raise self._garbled(command, reply)

    def _match(self, pattern: re.Pattern[str], command: str) -> re.Match[str]:
        reply = self._query(command)
        found = pattern.fullmatch(reply)
        if found is None:
            raise self._garbled(command, reply)
        return found

    def _garbled(self, command: str, reply: str | bytes) -> DeviceError:
        return DeviceError(f"PWM board on {self.port_name}: garbled reply {reply!r} to {command!r}")

    def _query(self, command: str) -> str:
        """Send one command, return its reply line without the terminator; ERR raises."""
        if self._port is None:
            raise DeviceError(f"PWM board on {self.port_name}: not open")
        port = self._port
        try:
            # a late reply to an earlier, timed-out command must not pass for this one's
            port.reset_input_buffer()
            port.write(command.encode("ascii") + b"\n")
            raw = port.read_until(b"\n", MAX_REPLY_BYTES)
        except self._serial.SerialTimeoutException:
            raise DeviceTimeoutError(
                f"PWM board on {self.port_name}: could not send {command!r} within "
                f"{self.timeout_s:g} s"
            ) from None
        except self._port_errors as exc:
            raise DeviceError(
                f"PWM board on {self.port_name}: port error on {command!r}: {exc}"
            ) from None
        if not raw:
            raise DeviceTimeoutError(
                f"PWM board on {self.port_name}: no reply to {command!r} within "
                f"{self.timeout_s:g} s"
            )
        if not raw.endswith(b"\n"):
            raise self._garbled(command, raw)  # cut off, or longer than any reply can be
        try:
            reply = raw.removesuffix(b"\n").removesuffix(b"\r").decode("ascii")
        except UnicodeDecodeError:
            raise self._garbled(command, raw) from None
        if reply.startswith("ERR"):
            self._raise_board_error(command, reply)
        return reply

    def _raise_board_error(self, command: str, reply: str) -> None:
        found = _ERR.fullmatch(reply)
        if found is None:
            raise self._garbled(command, reply)
        code = int(found.group(1))
        message = f"PWM board on {self.port_name}: {command!r} refused: {reply}"
        if code == ERR_WATCHDOG_TRIPPED:
            raise WatchdogTrippedError(
                f"{message} (the pump was stopped because commands stopped for more than "
                f"{self.watchdog_ms} ms)",
                code,
            )
        raise PwmBoardError(message, code)
