"""The one list of protocols: name -> the module that declares it.

Adding a protocol is one module with a `PROTOCOL` and one line here. The command line,
the Python API (`rig.run`, `rig.start`) and the window all look protocols up here, so
they offer the same parameters with the same units, bounds and defaults.
"""

from __future__ import annotations

import importlib

from rig.engine.protocol import Protocol
from rig.errors import UsageError

PROTOCOL_MODULES = {
    "pressure-sweep": "rig.protocols.pressure_sweep",
    "pressure-sweep-up-down": "rig.protocols.hysteresis_sweep",
    "pressure-setpoints": "rig.protocols.setpoint_list",
    "pressure-ramp": "rig.protocols.pressure_ramp",
    "grating-scan": "rig.scan_run",
    "calibrate-pressure-zero": "rig.protocols.calibrate_pressure_zero",
    "calibrate-deflection": "rig.protocols.calibrate_deflection",
    "calibrate-aero": "rig.protocols.calibrate_aero",
    "calibrate-stage": "rig.protocols.calibrate_stage",
}


def protocol(name: str) -> Protocol:
    try:
        module = PROTOCOL_MODULES[name]
    except KeyError:
        raise UsageError(
            f"unknown protocol {name!r}; the rig has {', '.join(PROTOCOL_MODULES)}"
        ) from None
    return importlib.import_module(module).PROTOCOL


def protocols() -> dict[str, Protocol]:
    return {name: protocol(name) for name in PROTOCOL_MODULES}
