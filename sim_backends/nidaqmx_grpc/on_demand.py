"""Software-timed (on-demand) analog input: a task with no sample clock.

Each read converts every channel once per requested sample, back to back, at the moment
the read arrives. The world has no clock of its own (docs/simulated-world.md: the DAQ's sample clock
drives it), so an on-demand task moves it on itself:

- realtime: up to the wall clock (`SimulatedDaq.world_lag_samples`), so a program that
  sets a duty, sleeps and reads sees the line after that sleep. At most `MAX_CATCH_UP_S`
  is simulated per read: the pneumatic line settles within ~0.1 s, so a longer pause
  would only cost simulation time, not change what is read;
- fast: by one world sample per conversion (there is no other clock to follow).

It has the attributes the read path asks of an acquisition (sync, acquired, read_position,
capacity, done), all of them as DAQmx reports them for a task without a buffer.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from sim_backends.adc import Adc
from sim_backends.nidaqmx_grpc.acquisition import AdvanceFn, world_pieces

MAX_CATCH_UP_S = 2.0


class OnDemandAi:
    realtime = False  # never waits for samples: a read converts at once
    done = False
    capacity = 0
    error = None

    def __init__(
        self,
        advance: AdvanceFn,
        signals: Sequence[str],
        half_ranges_v: list[float],
        catch_up: Callable[[], int],
    ) -> None:
        """`catch_up()`: world samples to move on before a read's first conversion."""
        self._advance = advance
        self._signals = tuple(signals)
        self._adc = Adc(half_ranges_v)
        self._catch_up = catch_up
        self.n_channels = len(self._signals)
        self.acquired = 0
        self.read_position = 0

    def sync(self) -> int:
        return 0  # nothing waits in a buffer: there is none

    def samples_wanted(self, requested: int) -> int:
        return 1 if requested < 0 else requested

    def take(self, n: int) -> np.ndarray:
        out = np.empty((self.n_channels, n))
        for i in range(n):
            count = max(1, self._catch_up()) if i == 0 else 1
            for piece in world_pieces(count):
                fine = np.empty((self.n_channels, piece))
                self._advance(fine, self._signals)
            out[:, i] = fine[:, -1]  # the conversion happens at the newest world sample
        self._adc.quantise(out)
        self.acquired += n
        self.read_position += n
        return out
