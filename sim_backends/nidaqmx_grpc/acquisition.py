"""One running analog-input task: its sample clock, its input buffer, and overflow.

Two pacing modes (docs/nidaqmx-sim.md):
- "fast": the sample clock runs exactly as far as the reader asks. A read of n samples
  moves the world on by n samples and returns at once, so a simulated run goes as fast as
  the client can read; nothing is ever waiting in the buffer, and a read never times out.
- "realtime": the sample clock is the wall clock since StartTask. Samples accumulate in a
  buffer of the configured size; a read waits for them (up to its timeout: -200284) and a
  reader that falls behind by more than the buffer gets -200279, as on the real device.

A scripted world overflow (`world.overflow_due`) latches -200279 in either mode: the read
that would have crossed it fails, and so does every read after it until the task stops.
"""

from __future__ import annotations

import datetime
import time
from collections.abc import Callable, Iterator, Sequence

import numpy as np
from nidaqmx.error_codes import DAQmxErrors

from sim_backends.adc import Adc
from sim_backends.nidaqmx_grpc.errors import DaqmxStatus
from sim_backends.nidaqmx_grpc.sample_clock import SampleClock

AdvanceFn = Callable[[np.ndarray, Sequence[str]], None]
"""Moves the world on by out.shape[1] world samples, filling one row per signal."""


def world_pieces(n: int, largest: int = 4096) -> Iterator[int]:
    """Split n into pieces from a small fixed set of sizes.

    The world caches scratch arrays per block size; realtime reads come in every size, so
    feeding them straight through would grow that cache without bound.
    """
    while n >= largest:
        yield largest
        n -= largest
    bit = largest >> 1
    while n:
        if n & bit:
            yield bit
            n -= bit
        bit >>= 1


def default_buffer_samples(rate_hz: float) -> int:
    """DAQmx's default continuous input buffer per channel for a sample rate."""
    if rate_hz <= 100:
        return 1_000
    if rate_hz <= 10_000:
        return 10_000
    if rate_hz <= 1_000_000:
        return 100_000
    return 1_000_000


class AiAcquisition:
    def __init__(
        self,
        advance: AdvanceFn,
        overflow_due: Callable[[int], bool],
        signals: Sequence[str],
        half_ranges_v: list[float],
        clock: SampleClock,
        buffer_samples: int,
        finite_samples: int | None,
        realtime: bool,
        quantise: bool = True,
    ) -> None:
        self._advance = advance
        self._overflow_due = overflow_due
        self._signals = tuple(signals)
        self._adc = Adc(half_ranges_v)
        self._quantise = quantise  # False: digital lines, already 0 or 1
        self.clock = clock
        self.rate_hz = clock.rate_hz
        self._decimation = clock.decimation
        self._step = clock.world_samples_per_sample
        self._world_consumed = 0  # world samples advanced since start (uneven clocks)
        self._last_world = np.zeros(len(self._signals))  # the newest of them
        self.started_at_utc = datetime.datetime.now(datetime.UTC)
        self.n_channels = len(self._signals)
        self.capacity = buffer_samples
        self.finite_samples = finite_samples
        self.realtime = realtime
        self.acquired = 0  # per channel, since start
        self.read_position = 0  # per channel, since start
        self.error: DaqmxStatus | None = None
        self.overwrite = False  # waiting for a reference trigger: keep only the newest
        self._started_at = time.monotonic()
        self._record_base = 0  # samples acquired before the current record (retriggering)
        self._ring = np.empty((self.n_channels, buffer_samples)) if realtime else None
        self._pending: np.ndarray | None = None  # fast: a finished finite run's unread samples

    # -- the sample clock ---------------------------------------------------------------
    def _due(self) -> int:
        """Samples per channel the hardware has acquired by now (realtime mode)."""
        due = self._record_base + int((time.monotonic() - self._started_at) * self.rate_hz)
        if self.finite_samples is not None:
            due = min(due, self.finite_samples)
        return due

    def seconds_until(self, samples: int) -> float:
        ahead = (samples - self._record_base) / self.rate_hz
        return max(0.0, self._started_at + ahead - time.monotonic())

    def retrigger(self, record_samples: int) -> bool:
        """A retriggerable finite acquisition's next start trigger: another record of
        `record_samples` from now, if the last one is complete (else the edge is ignored)."""
        assert self.finite_samples is not None
        self.complete_finite()  # fast pace: a record waited on by nobody is acquired now
        self.sync()
        if self.acquired < self.finite_samples:
            return False
        self._record_base = self.acquired
        self._started_at = time.monotonic()
        self.finite_samples += record_samples
        return True

    @property
    def done(self) -> bool:
        return self.finite_samples is not None and self.acquired >= self.finite_samples

    def sync(self) -> int:
        """Realtime: bring the buffer up to now; return samples available to read."""
        if self.realtime and self.error is None:
            due = self._due()
            if self.overwrite:
                self.read_position = max(self.read_position, due - self.capacity)
            if due - self.read_position > self.capacity:
                self.error = DaqmxStatus(
                    DAQmxErrors.SAMPLES_NO_LONGER_AVAILABLE,
                    f"{due - self.read_position} samples per channel were waiting in a "
                    f"{self.capacity}-sample buffer.",
                    samps_per_chan_read=0,
                )
            else:
                self._fill_ring(due - self.acquired)
        return self.acquired - self.read_position

    # -- acquiring ----------------------------------------------------------------------
    def _overflowed(self, world_samples: int) -> bool:
        if self._overflow_due(world_samples):
            self.error = DaqmxStatus(
                DAQmxErrors.SAMPLES_NO_LONGER_AVAILABLE,
                "The simulated world scripted a DAQ buffer overflow here.",
                samps_per_chan_read=0,
            )
            return True
        return False

    def _acquire_into(self, out: np.ndarray) -> bool:
        """Acquire out.shape[1] samples from the world into `out`; False on overflow."""
        if self._decimation is None:
            return self._acquire_uneven(out)
        world_samples = out.shape[1] * self._decimation
        if self._overflowed(world_samples):
            return False
        if self._decimation == 1:
            self._advance(out, self._signals)
        else:
            fine = np.empty((self.n_channels, world_samples))
            self._advance(fine, self._signals)
            out[:] = fine[:, :: self._decimation]  # an ADC samples, it does not average
        if self._quantise:
            self._adc.quantise(out)
        self.acquired += out.shape[1]
        return True

    def _acquire_uneven(self, out: np.ndarray) -> bool:
        """A clock that does not divide the world's rate: sample k is world sample
        floor(k * step); a clock faster than the world sees a world sample more than once."""
        n = out.shape[1]
        p, q = self._step.numerator, self._step.denominator
        first = self.acquired
        indices = (np.arange(first, first + n, dtype=np.int64) * p) // q
        target = max(int(indices[-1]) + 1, ((first + n) * p) // q)
        count = target - self._world_consumed
        if self._overflowed(count):
            return False
        fine = np.empty((self.n_channels, count + 1))
        fine[:, 0] = self._last_world
        done = 1
        for piece in world_pieces(count):
            self._advance(fine[:, done : done + piece], self._signals)
            done += piece
        out[:] = fine[:, indices - self._world_consumed + 1]
        self._last_world = fine[:, -1].copy()
        self._world_consumed = target
        if self._quantise:
            self._adc.quantise(out)
        self.acquired += n
        return True

    def _fill_ring(self, count: int) -> None:
        assert self._ring is not None
        for piece in world_pieces(count):
            start = self.acquired % self.capacity
            first = min(piece, self.capacity - start)
            if not self._acquire_into(self._ring[:, start : start + first]):
                return
            if first < piece and not self._acquire_into(self._ring[:, : piece - first]):
                return

    # -- reading ------------------------------------------------------------------------
    def take(self, n: int) -> np.ndarray:
        """The next n samples of every channel, (n_channels, n), consumed from the buffer.

        Fast mode acquires them now; realtime mode expects `sync` to have made them
        available (the caller waited for that).
        """
        if self.error is not None:
            raise self.error
        if n == 0:  # READ_ALL_AVAILABLE with nothing waiting: the world does not move
            return np.empty((self.n_channels, 0))
        if self.finite_samples is not None and self.read_position + n > self.finite_samples:
            raise DaqmxStatus(
                DAQmxErrors.SAMPLES_NOT_YET_AVAILABLE,
                f"A finite acquisition of {self.finite_samples} samples per channel has "
                f"{self.finite_samples - self.read_position} left; {n} were requested.",
                samps_per_chan_read=0,
            )
        if not self.realtime:
            if self._pending is not None:
                return self._take_pending(n)
            out = np.empty((self.n_channels, n))
            if not self._acquire_into(out):
                raise self.error  # type: ignore[misc]
            self.read_position += n
            return out
        assert self._ring is not None
        if self.sync() < n:  # only a second reader of the same task can get here
            raise DaqmxStatus(
                DAQmxErrors.SAMPLES_NOT_YET_AVAILABLE,
                f"{n} samples per channel requested, fewer acquired.",
                samps_per_chan_read=0,
            )
        if self.error is not None:
            raise self.error
        start = self.read_position % self.capacity
        first = min(n, self.capacity - start)
        out = np.empty((self.n_channels, n))
        out[:, :first] = self._ring[:, start : start + first]
        out[:, first:] = self._ring[:, : n - first]
        self.read_position += n
        return out

    def complete_finite(self) -> None:
        """Fast pace: whoever waits for a finite acquisition to be done (WaitUntilTaskDone,
        IsTaskDone, a done event) gets its clock run to the end at once; the samples then
        wait in the buffer, as on the device once it is done."""
        if self.realtime or self.finite_samples is None or self.error is not None:
            return
        missing = self.finite_samples - self.acquired
        if missing <= 0:
            return
        block = np.empty((self.n_channels, missing))
        if not self._acquire_into(block):
            return
        self._pending = block if self._pending is None else np.hstack([self._pending, block])

    def _take_pending(self, n: int) -> np.ndarray:
        """Fast pace: the samples waiting first, then newly acquired ones for the rest."""
        assert self._pending is not None
        out, rest = self._pending[:, :n], self._pending[:, n:]
        self._pending = rest if rest.shape[1] else None
        self.read_position += out.shape[1]
        if out.shape[1] < n:
            more = np.empty((self.n_channels, n - out.shape[1]))
            if not self._acquire_into(more):
                raise self.error  # type: ignore[misc]
            self.read_position += more.shape[1]
            out = np.hstack([out, more])
        return np.ascontiguousarray(out)

    def reference_triggered(self, pretrigger: int, total: int) -> bool:
        """A reference trigger now: the record is the `pretrigger` samples before it and
        `total - pretrigger` after. False if fewer than `pretrigger` are in yet (ignored).
        Fast pace acquires the pre-trigger samples now: only reads move its clock."""
        if self.realtime:
            self.sync()
            if self.acquired - self.read_position < pretrigger:
                return False
        else:
            block = np.empty((self.n_channels, pretrigger))
            if not self._acquire_into(block):
                return True  # the error is reported by the read
            self._pending = block
        self.overwrite = False
        self.read_position = self.acquired - pretrigger
        self.finite_samples = self.read_position + total
        return True

    def samples_wanted(self, requested: int) -> int:
        """Resolve READ_ALL_AVAILABLE (-1) to a count: what is in the buffer now."""
        if requested >= 0:
            return requested
        return self.sync()

    def wait_seconds(self, n: int) -> float:
        """How long a realtime read of n samples still has to wait."""
        return self.seconds_until(self.read_position + n) if self.realtime else 0.0
