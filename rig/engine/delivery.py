"""Event delivery: the loop hands events over and never waits for a subscriber.

Each subscriber gets its own bounded queue and its own delivery thread, so a slow one
delays nobody but itself, and a full queue drops the event for that subscriber only
(counted, and recorded in the run file at the end). A subscriber that raises (anything,
KeyboardInterrupt and SystemExit too) is counted and reported once; it keeps receiving
events. Before the run file closes, `drain()` gives each subscriber a bounded time to
take what is queued, then drops what it has not taken (counted with the dropped), so
the file's counts are what each subscriber really missed; `close()` does the same for
the last event: the shutdown never waits longer than that for anyone.

Engine-owned recorders (the run file's event log) are called inline instead: they only
append to a list the loop's own thread writes out, so they cost what an append costs.
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

from rig.engine.events import Event

Subscriber = Callable[[Event], object]
DRAIN_S = 2.0
"""How long the end of a run waits for subscribers to take what is queued for them."""
QUEUE_LENGTH = 10_000
"""Events a subscriber may fall behind by before its events are dropped (100 s of block
summaries at the 100 Hz loop rate)."""


def wanted_kinds(subscriber: Subscriber) -> frozenset[str] | None:
    """The kinds a subscriber asked for with a `kinds` attribute; None: all but blocks."""
    kinds = getattr(subscriber, "kinds", None)
    return None if kinds is None else frozenset(kinds)


@dataclass
class _Channel:
    subscriber: Subscriber
    kinds: frozenset[str] | None
    name: str
    queue: queue.Queue = field(default_factory=lambda: queue.Queue(QUEUE_LENGTH))
    dropped: int = 0
    failures: int = 0
    first_failure: str = ""
    thread: threading.Thread | None = None

    def wants(self, kind: str) -> bool:
        if self.kinds is None:
            return kind != "block"  # block summaries come at 100 Hz: only on request
        return kind in self.kinds


_CLOSE = object()


class EventBus:
    def __init__(self, subscribers: Iterable[Subscriber] = ()) -> None:
        self._channels: list[_Channel] = []
        self._recorders: list[Callable[[Event], None]] = []
        for s in subscribers:
            self.subscribe(s)
        self.closed = False

    def subscribe(self, subscriber: Subscriber) -> None:
        if not callable(subscriber):
            raise TypeError(f"a subscriber must be callable, got {subscriber!r}")
        name = getattr(subscriber, "__qualname__", None) or type(subscriber).__qualname__
        channel = _Channel(subscriber, wanted_kinds(subscriber), name)
        channel.thread = threading.Thread(
            target=self._deliver, args=(channel,), name=f"rig events -> {name}", daemon=True
        )
        channel.thread.start()
        self._channels.append(channel)

    def record_with(self, recorder: Callable[[Event], None]) -> None:
        """An engine-owned, non-blocking recorder, called in the publishing thread."""
        self._recorders.append(recorder)

    @property
    def wants_blocks(self) -> bool:
        """Whether anyone listens to block summaries (the loop makes none otherwise)."""
        return self.wants("block")

    def wants(self, kind: str) -> bool:
        """Whether any subscriber listens to events of this kind."""
        return any(c.wants(kind) for c in self._channels)

    def publish(self, event: Event) -> None:
        if event.kind != "block":
            for recorder in self._recorders:
                recorder(event)
        for channel in self._channels:
            if not channel.wants(event.kind):
                continue
            try:
                channel.queue.put_nowait(event)
            except queue.Full:
                channel.dropped += 1

    def _deliver(self, channel: _Channel) -> None:
        while True:
            event = channel.queue.get()
            if event is _CLOSE:
                channel.queue.task_done()
                return
            try:
                channel.subscriber(event)
            except BaseException as exc:  # a subscriber's bug is its own, never the run's
                channel.failures += 1
                if not channel.first_failure:
                    channel.first_failure = f"{type(exc).__name__}: {exc}"
            finally:
                channel.queue.task_done()

    def drain(self, timeout_s: float = DRAIN_S) -> None:
        """Let every subscriber take what is queued for it, for up to `timeout_s` in all;
        then drop (and count) what one has still not taken."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if all(c.queue.unfinished_tasks == 0 for c in self._channels):
                return
            time.sleep(0.005)
        for channel in self._channels:
            while True:
                try:
                    channel.queue.get_nowait()
                except queue.Empty:
                    break
                channel.queue.task_done()
                channel.dropped += 1

    def close(self, timeout_s: float = 2.0) -> None:
        """Let subscribers drain for up to `timeout_s` in all; then leave them behind."""
        if self.closed:
            return
        self.closed = True
        deadline = time.monotonic() + timeout_s
        for channel in self._channels:
            try:
                channel.queue.put(_CLOSE, timeout=max(0.0, deadline - time.monotonic()))
            except queue.Full:
                channel.dropped += channel.queue.qsize()
        for channel in self._channels:
            if channel.thread is not None:
                channel.thread.join(max(0.0, deadline - time.monotonic()))

    def report(self) -> dict[str, dict[str, object]]:
        """Per subscriber: events dropped, failures and the first failure's text."""
        return {
            c.name: {"dropped": c.dropped, "failures": c.failures, "first_failure": c.first_failure}
            for c in self._channels
        }

    @property
    def dropped(self) -> int:
        return sum(c.dropped for c in self._channels)
