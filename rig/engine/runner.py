"""The one door into a run: `prepare` checks everything, `execute` runs it.

Every run goes through here: the command line, `rig.run`/`rig.start`, the window's
engine process, the calibrations and the runs they make, the selftest, the envelope's
measured ladder, benches and tests. `prepare` parses the protocol's parameters, applies
what the process says about its runs (rig/engine/ambient.py) once, and has the protocol
check the whole plan against the config before anything opens; `execute` runs it as a
`RunSession` (rig/engine/session.py) with the run's control and event bus, or, for a
procedure of several runs (a calibration), calls the procedure with that control and bus
as its ambient; the bus is drained (for a bounded time) before the outcome is handed
back, so every subscriber has seen the run-finished event by then.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from rig.config import RigConfig, load_config
from rig.engine import ambient
from rig.engine.control import RunControl
from rig.engine.delivery import EventBus, Subscriber
from rig.engine.protocol import PreparedRun, Protocol, RunOptions, RunOutcome
from rig.errors import UsageError
from rig.parameters import parse_all


def prepare(
    protocol: Protocol,
    given: Mapping[str, Any],
    options: RunOptions | None = None,
    config: RigConfig | str | Path | None = None,
) -> PreparedRun:
    """Parse and check everything a run needs before it opens a device (UsageError)."""
    values = parse_all(protocol.parameters, given)
    options = ambient.with_process_defaults(options or RunOptions())
    _check_seed(options.seed)
    if not isinstance(config, RigConfig):
        config = load_config(None if config is None else str(config))
    if options.pace is not None:
        if options.pace not in ambient.PACES:
            raise UsageError(
                f"pace must be one of {', '.join(ambient.PACES)}, got {options.pace!r}"
            )
        config = dataclasses.replace(config, sim_pace=ambient.PACES[options.pace])
    if options.meta:
        options = dataclasses.replace(options, meta=ambient.check_meta(options.meta))
    ambient.check_metadata(options)
    if options.compression is not None:
        from rig.runfile.compression import check

        check(options.compression)
    return PreparedRun(protocol, values, config, options, protocol.prepare(config, values, options))


MAX_SEED = 2**63 - 1


def _check_seed(seed) -> None:
    """The simulated world's seed: a whole number, 0 or more (numpy's generators refuse
    others, but only once the devices are open)."""
    from rig.parameters import ParameterError

    if seed is None:
        return
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
        raise ParameterError("seed", f"must be a whole number from 0 to 2**63 - 1, got {seed!r}")


def execute(
    run: PreparedRun,
    *,
    control: RunControl | None = None,
    subscribers: Iterable[Subscriber] = (),
    bus: EventBus | None = None,
) -> RunOutcome:
    """Run a prepared protocol to its end in this thread; returns the RunOutcome.

    A run made inside a procedure (a calibration's sweep) takes the procedure's control
    and bus; a top-level run takes `control`, else the command line's stop control, else
    a fresh one, and closes its bus at the end."""
    from rig.engine.session import RunSession

    outer = ambient.procedure()
    owns_bus = outer is None
    if outer is not None:
        bus = bus or outer.bus
        control = control or outer.control
    if bus is None:
        bus = EventBus(subscribers)
    else:
        for subscriber in subscribers:
            bus.subscribe(subscriber)
    control = control or ambient.process_control() or RunControl()
    try:
        if run.plan.procedure is not None:
            with ambient.running_procedure(control, bus):
                return run.plan.procedure()
        return RunSession(run, control, bus).execute()
    finally:
        if owns_bus:
            bus.close()
