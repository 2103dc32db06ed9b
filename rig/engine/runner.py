"""Running a protocol: in the caller's thread (`execute`) or in a worker (`RunHandle`).

Both go through the same steps: the protocol's parameters are parsed and the whole plan
is checked against the config before anything opens; then the run session assembles the
rig and runs the body with the run's control and event bus; the bus is drained (for a
bounded time) before the outcome is handed back, so every subscriber has seen the
run-finished event by then.
"""

from __future__ import annotations

import dataclasses
import threading
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from rig.config import RigConfig, load_config
from rig.engine.control import RunControl
from rig.engine.delivery import EventBus, Subscriber
from rig.engine.events import Event, RunStarted
from rig.engine.protocol import Prepared, Protocol, RunOptions, parameters_record
from rig.errors import UsageError
from rig.parameters import parse_all

PACES = {"realtime": 1.0, "fast": 0.0}


@dataclasses.dataclass
class PreparedRun:
    protocol: Protocol
    values: dict[str, Any]
    config: RigConfig
    options: RunOptions
    prepared: Prepared


def prepare(
    protocol: Protocol,
    given: Mapping[str, Any],
    options: RunOptions,
    config: RigConfig | str | Path | None = None,
) -> PreparedRun:
    """Parse and check everything a run needs before it opens a device (UsageError)."""
    values = parse_all(protocol.parameters, given)
    if not isinstance(config, RigConfig):
        config = load_config(None if config is None else str(config))
    if options.pace is not None:
        if options.pace not in PACES:
            raise UsageError(f"pace must be one of {', '.join(PACES)}, got {options.pace!r}")
        config = dataclasses.replace(config, sim_pace=PACES[options.pace])
    return PreparedRun(protocol, values, config, options, protocol.prepare(config, values, options))


@dataclasses.dataclass(frozen=True)
class Ambient:
    control: RunControl | None
    bus: EventBus


_AMBIENT = threading.local()


def ambient() -> Ambient | None:
    """The control and events of the procedure this thread is running, if any: a run a
    procedure makes (a calibration's sweep) is steered and watched as the procedure is."""
    return getattr(_AMBIENT, "value", None)


def execute(
    run: PreparedRun,
    *,
    control: RunControl | None = None,
    subscribers: Iterable[Subscriber] = (),
    bus: EventBus | None = None,
):
    """Run a prepared protocol to its end in this thread; returns the RunOutcome."""
    from rig.run_session import run_procedure

    outer = ambient()
    owns_bus = outer is None  # a top-level run closes its bus; a nested one leaves it
    if bus is None and outer is not None:  # a run inside a procedure: the procedure's bus
        bus = outer.bus
        for subscriber in subscribers:
            bus.subscribe(subscriber)
    bus = bus or EventBus(subscribers)
    control = control or (outer.control if outer is not None else None)
    o = run.options
    if run.prepared.run is not None:
        _AMBIENT.value = Ambient(control, bus)
        try:
            return run.prepared.run()
        finally:
            _AMBIENT.value = outer
            if owns_bus:
                bus.close()
    try:
        return run_procedure(
            run.config,
            run.prepared.spec,
            o.out,
            run.prepared.body,
            seed=o.seed,
            backend=o.backend,
            calibration_dir=o.calibration_dir,
            accept_calibration=o.accept_calibration,
            control=control,
            bus=bus,
            metadata={
                "sample_name": o.sample_name,
                "operator": o.operator,
                "note": o.note,
                **run.prepared.plan,
            },
            parameters=parameters_record(run.protocol.parameters, run.values),
        )
    finally:
        if owns_bus:
            bus.close()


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
        self.path: Path | None = None
        self.run_uid = ""
        self.outcome = None
        self._error: BaseException | None = None
        self._bus = EventBus(subscribers)
        self._bus.record_with(self._note_start)
        self._thread = threading.Thread(
            target=self._run, args=(run,), name=f"rig run {self.protocol}", daemon=False
        )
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
        return not self._thread.is_alive()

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
        self._thread.join(timeout)
        if self._thread.is_alive():
            raise TimeoutError(f"the run is still going after {timeout} s")
        if self._error is not None:
            raise self._error
        return self.outcome
