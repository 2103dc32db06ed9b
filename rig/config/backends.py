"""The one list of backends: name -> whether it is simulated, and its builder.

Runs and `rig devices` (rig/devices/), scans and the calibration checks all ask here, so
a new backend is its record here and its builder module in rig/devices/ (named here by
its import path: the config layer does not import the devices), and a real one is never
mistaken for a simulated one. An installed package adds backends of its own through the
`rig.backends` entry points (rig/config/plugins.py, docs/plugins.md): its record names
its builder, in its own package, the same way.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

from rig.config.plugins import BACKEND_GROUP, Plugin, plugins
from rig.errors import UsageError


@dataclass(frozen=True)
class Backend:
    name: str
    simulated: bool
    summary: str
    in_process_daq: bool
    """The DAQ is the fast in-process simulation (no NI-DAQmx client involved)."""
    builder: str
    """"module:Class" of its rig/devices/ builder (rig/devices/builder.py says what one does)."""
    madlib_stage: bool = False
    """The stage is driven through the Madlib driver (real, or the fake on the world's
    stage), with the Nano-Drive's waveform limits."""
    simulates_serial_board: bool = False
    """The backend makes its own (simulated) serial PWM board, so `[compressor] serial_port`
    is not the user's to give."""


_ALL = (
    Backend(
        "sim",
        True,
        "in-process simulated DAQ and counter PWM on one world",
        True,
        "rig.devices.sim:SimBuilder",
    ),
    Backend(
        "nidaqmx",
        False,
        "NI-DAQmx (local, or remote via [daq] grpc_address)",
        False,
        "rig.devices.nidaqmx:NidaqmxBuilder",
        madlib_stage=True,
    ),
    Backend(
        "nidaqmx-sim",
        True,
        "the nidaqmx and Madlib drivers against the simulated USB-6361 over NI gRPC "
        "(loopback) and a fake Madlib on the simulated stage",
        False,
        "rig.devices.nidaqmx_sim:NidaqmxSimBuilder",
        madlib_stage=True,
    ),
    Backend(
        "pwm-board-sim",
        True,
        "in-process simulated DAQ; the serial PWM board driver on a simulated board (pty)",
        True,
        "rig.devices.pwm_board_sim:PwmBoardSimBuilder",
        simulates_serial_board=True,
    ),
)
BACKENDS_BY_NAME = {b.name: b for b in _ALL}
"""The rig's own backends."""


def plugin_backends() -> dict[str, Plugin]:
    """Backends from installed packages (entry points of `rig.backends`), by name; a name
    the rig has is the rig's (rig/config/plugins.py)."""
    return {p.name: p for p in plugins(BACKEND_GROUP) if p.name not in BACKENDS_BY_NAME}


class _BackendNames(Sequence[str]):
    """Every backend name: the rig's, then the plugins'. The plugins' are read from the
    installed packages only when a name is not the rig's or the whole list is asked for
    (a scan of the environment's metadata: tens of ms a command need not spend)."""

    def __contains__(self, name: object) -> bool:
        return name in BACKENDS_BY_NAME or name in plugin_backends()

    def _names(self) -> tuple[str, ...]:
        return (*BACKENDS_BY_NAME, *plugin_backends())

    def __iter__(self) -> Iterator[str]:
        return iter(self._names())

    def __len__(self) -> int:
        return len(self._names())

    def __bool__(self) -> bool:
        return True  # the rig's own are always there

    def __getitem__(self, index):
        return self._names()[index]

    def __repr__(self) -> str:
        return repr(self._names())


BACKENDS: Sequence[str] = _BackendNames()
"""Every backend name: the rig's, then the plugins' (for options' choices and the config)."""


def backend(name: str) -> Backend:
    if name in BACKENDS_BY_NAME:
        return BACKENDS_BY_NAME[name]
    plugin = plugin_backends().get(name)
    if plugin is None:
        names = ", ".join((*BACKENDS_BY_NAME, *plugin_backends()))
        raise UsageError(f"unknown backend {name!r}; use one of {names}")
    return _load_backend(plugin)


def _load_backend(plugin: Plugin) -> Backend:
    try:
        record = plugin.load("BACKEND")
    except Exception as exc:  # a broken plugin: one line naming it, never a traceback
        raise UsageError(
            f"backend {plugin.name!r} from {plugin.origin} cannot be loaded "
            f"({plugin.value}): {type(exc).__name__}: {exc}"
        ) from None
    if not isinstance(record, Backend) or record.name != plugin.name:
        raise UsageError(
            f"backend {plugin.name!r} from {plugin.origin}: {plugin.value} is not a "
            f"rig.config.backends.Backend named {plugin.name!r}"
        )
    return record


def is_hardware(name: str) -> bool:
    return not backend(name).simulated
