"""The rig configuration: a TOML file, validated as a whole before anything moves.

The schema below is the one description of every key: its type, unit, bounds and default.
Loading collects every problem (unknown key, missing section, wrong unit, out of range)
and reports them together in one line, each naming its key, so a config is fixed in one
pass. The result is a `RigConfig` of plain floats in the units their names say.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from calibration.text_files import FileTooLarge, NotARegularFile, read_small_text
from drivers.interfaces import AnalogChannel
from rig.config.backends import BACKENDS, backend
from rig.errors import UsageError
from rig.units import to_unit

REQUIRED = object()
CHANNEL_NAMES = ("pressure_sensor_output", "sensor_supply", "deflection_signal")
"""The channels every run acquires."""
OPTIONAL_CHANNEL_NAMES = ("stage_x_signal", "stage_y_signal", "stage_z_signal")
RAW_COMPRESSIONS = ("lz4", "gzip", "none")
"""How the run file's raw streams are compressed (rig/runfile/compression.py): Bitshuffle-
LZ4, gzip with the byte shuffle, or not at all."""
"""The stage controller's sensor monitor outputs: acquired by scans, where wired."""


@dataclass(frozen=True)
class Key:
    """One config key: `unit` for quantities (value given as text with a unit)."""

    kind: type = float
    unit: str | None = None
    minimum: float | None = None
    maximum: float | None = None
    choices: tuple[str, ...] | None = None
    default: Any = REQUIRED


SCHEMA: dict[str, dict[str, Key]] = {
    "rig": {
        "name": Key(str),
        "backend": Key(str, choices=BACKENDS, default="sim"),
        "calibration_dir": Key(str, default=""),
        "calibration_max_age": Key(float, "s", 0.0, math.inf, default="90 day"),
    },
    "components": {
        "cantilever": Key(str),
        "holder": Key(str),
        "pressure_sensor": Key(str),
        "stage": Key(str),
    },
    "daq": {
        "device": Key(str),
        "grpc_address": Key(str, default=""),
        "sample_rate": Key(float, "Hz", 1_000.0, 500_000.0),
    },
    "compressor": {
        "pwm": Key(str, choices=("counter", "serial-board")),
        "counter": Key(str, default="Dev1/ctr0"),
        "pwm_frequency": Key(float, "Hz", 100.0, 100_000.0),
        "stall_duty": Key(float, None, 0.0, 0.9),
        "max_duty": Key(float, None, 0.05, 1.0),
        "serial_port": Key(str, default=""),
    },
    "control": {
        "loop_rate": Key(float, "Hz", 1.0, 5_000.0),
        "gain": Key(float, "1/kPa", 1e-6, 100.0),
        "integral_time": Key(float, "s", 1e-4, math.inf),
        "derivative_time": Key(float, "s", 0.0, 10.0, default="0s"),
        "derivative_filter": Key(float, None, 1.0, 100.0, default=10.0),
        "rate_limit": Key(float, "1/s", 1e-3, 1e6),
        "setpoint_weight": Key(float, None, 0.0, 1.0, default=1.0),
    },
    "sweep": {
        "settle_band": Key(float, "kPa", 1e-4, 5.0),
        "settle_hold": Key(float, "s", 0.0, 60.0),
        "max_settle": Key(float, "s", 0.1, 600.0),
        "zero_time": Key(float, "s", 0.01, 10.0),
    },
    "stage": {
        "library_path": Key(str, default=""),
        "serial_number": Key(float, None, 0.0, 1e9, default=0.0),
        "park_z": Key(float, "um", 0.0, 1000.0, default="0um"),
    },
    "safety": {
        "max_pressure": Key(float, "kPa", 0.5, 50.0),
        "watchdog_timeout": Key(float, "s", 0.05, 60.0),
        "max_pause": Key(float, "s", 1.0, 7 * 86400.0, default="600s"),
    },
    "runfile": {  # optional section: how run files are written
        "compression": Key(str, choices=RAW_COMPRESSIONS, default="lz4"),
    },
    "selftest": {  # optional section: the bands `rig selftest` holds the line to
        "line_time_constant_min": Key(float, "s", 1e-3, 10.0, default="40ms"),
        "line_time_constant_max": Key(float, "s", 1e-3, 10.0, default="120ms"),
        "pump_test_drive": Key(float, None, 0.01, 0.5, default=0.2),
        "pump_rise_min": Key(float, "kPa", 0.05, 20.0, default="1kPa"),
        "pump_rise_time_max": Key(float, "s", 0.005, 5.0, default="0.25s"),
    },
}
OPTIONAL_SCHEMA_SECTIONS = {"selftest", "runfile"}
"""Schema sections that may be left out: every key then takes its default."""
CHANNEL_SCHEMA = {
    "physical": Key(str),
    "min": Key(float, "V", -10.0, 10.0),
    "max": Key(float, "V", -10.0, 10.0),
    "terminal": Key(str, choices=("RSE", "NRSE", "DIFF"), default="RSE"),
}
OPTIONAL_SECTIONS = {"sim"}
SIM_KEYS = {"seed", "faults", "pace", "wiring_faults"}
FAULT_KEYS = (
    "sensor_wire_open_at",
    "sensor_output_shorted_at",
    "pump_stuck_on_at",
    "daq_overflow_at",
)


@dataclass(frozen=True)
class RigConfig:
    source: str
    """Where it was read from (a path, or 'shipped:sim.toml')."""
    text: str
    """The TOML exactly as read: stored in every run file."""
    values: dict[str, dict[str, Any]]
    """Resolved values, floats in the schema's units (Hz, kPa, s, V, 1/kPa, 1/s)."""
    channels: tuple[AnalogChannel, ...]
    sim_seed: int
    sim_faults_s: dict[str, float]
    sim_pace: float = 0.0
    """Simulated DAQ speed as a multiple of real time; 0 = as fast as the host can."""
    sim_wiring_faults: tuple[str, ...] = ()
    """Wiring and plumbing faults built into the simulated rig (rig/config/causes.py)."""

    def __getitem__(self, section: str) -> dict[str, Any]:
        return self.values[section]

    def channels_named(self, names: tuple[str, ...]) -> tuple[AnalogChannel, ...]:
        """The wired channels among `names`, in that order (UsageError for one not wired)."""
        by_name = {c.name: c for c in self.channels}
        missing = [n for n in names if n not in by_name]
        if missing:
            raise UsageError(
                f"config {self.source}: this run needs [daq.channels.{missing[0]}], which is "
                "not wired in the config"
            )
        return tuple(by_name[n] for n in names)

    @property
    def block_samples(self) -> int:
        """Samples per channel per control-loop iteration."""
        return max(1, round(self["daq"]["sample_rate"] / self["control"]["loop_rate"]))

    def resolved(self) -> dict[str, Any]:
        """A JSON-ready view of every resolved value, with units in the key names."""
        out: dict[str, Any] = {}
        for section, keys in self.values.items():
            out[section] = {}
            for name, value in keys.items():
                unit = SCHEMA[section][name].unit
                out[section][f"{name}_{_unit_suffix(unit)}" if unit else name] = value
        out["daq"]["channels"] = [
            {
                "name": c.name,
                "physical": c.physical_channel,
                "min_v": c.min_v,
                "max_v": c.max_v,
                "terminal": c.terminal,
            }
            for c in self.channels
        ]
        out["sim"] = {
            "seed": self.sim_seed,
            "faults_s": dict(self.sim_faults_s),
            "pace": self.sim_pace,
            "wiring_faults": list(self.sim_wiring_faults),
        }
        return out


def _unit_suffix(unit: str) -> str:
    return unit.replace("1/", "per_").replace("/", "_per_")


def shipped_config_text(name: str = "sim.toml") -> str:
    return resources.files("rig.config.shipped").joinpath(name).read_text(encoding="utf-8")


MAX_CONFIG_BYTES = 1_000_000
"""A rig config is a few kB; anything much larger is not one."""


def load_config(path: str | Path | None = None) -> RigConfig:
    """Read and validate a rig config; None means the shipped simulated rig."""
    if path is None:
        return parse_config(shipped_config_text(), source="shipped:sim.toml")
    path = Path(path)
    try:
        text = read_small_text(path, MAX_CONFIG_BYTES)
    except FileNotFoundError:
        raise UsageError(f"config file {path} does not exist") from None
    except (NotARegularFile, FileTooLarge) as exc:
        raise UsageError(f"config file: {exc}; give a TOML file") from None
    except UnicodeDecodeError as exc:
        # a binary file or another encoding (UTF-16 from some Windows editors): TOML is UTF-8
        raise UsageError(
            f"config file {path} is not UTF-8 text (byte {exc.start}: {exc.reason}); "
            "save it as UTF-8 TOML"
        ) from None
    except OSError as exc:
        raise UsageError(f"config file {path} cannot be read: {exc.strerror}") from None
    return parse_config(text, source=str(path))


def parse_config(text: str, *, source: str) -> RigConfig:
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise UsageError(f"config {source}: not valid TOML: {exc}") from None
    problems: list[str] = []
    values: dict[str, dict[str, Any]] = {}
    for section in raw:
        if section not in SCHEMA and section not in OPTIONAL_SECTIONS:
            problems.append(f"unknown section [{section}]")
    for section, keys in SCHEMA.items():
        given = raw.get(section)
        if given is None and section in OPTIONAL_SCHEMA_SECTIONS:
            given = {}
        if given is None:
            problems.append(f"missing section [{section}]")
            continue
        if not isinstance(given, dict):
            problems.append(f"[{section}] must be a table")
            continue
        extra = {"channels"} if section == "daq" else set()
        values[section] = _read_table(section, given, keys, problems, extra)
    channels = _read_channels(raw.get("daq", {}), problems)
    seed, faults = _read_sim(raw.get("sim", {}), problems)
    pace = 0.0
    sim = raw.get("sim", {})
    if isinstance(sim, dict) and "pace" in sim:
        try:
            pace = _read_value("[sim] pace", sim["pace"], Key(float, None, 0.0, 1000.0))
        except UsageError as exc:
            problems.append(str(exc))
    wiring_faults = _read_wiring_faults(sim, problems)
    if not problems:
        _cross_checks(values, channels, problems)
    if problems:
        raise UsageError(f"config {source}: " + "; ".join(problems))
    return RigConfig(source, text, values, channels, seed, faults, pace, wiring_faults)


def _read_wiring_faults(sim: Any, problems: list[str]) -> tuple[str, ...]:
    """`[sim] wiring_faults = ["leak", ...]`: faults the simulated rig is built with."""
    from rig.config.causes import INJECTABLE_CAUSES

    given = sim.get("wiring_faults", []) if isinstance(sim, dict) else []
    if not isinstance(given, list) or not all(isinstance(g, str) for g in given):
        problems.append("[sim] wiring_faults must be a list of fault names")
        return ()
    for name in given:
        if name not in INJECTABLE_CAUSES:
            known = ", ".join(INJECTABLE_CAUSES)
            problems.append(f"[sim] wiring_faults: unknown fault {name!r} (known: {known})")
    return tuple(given)


def _read_table(section, given, keys, problems, extra=frozenset()) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name in given:
        if name not in keys and name not in extra:
            problems.append(f"unknown key [{section}] {name}")
    for name, key in keys.items():
        where = f"[{section}] {name}"
        if name not in given:
            if key.default is REQUIRED:
                problems.append(f"missing key {where}")
                continue
            raw_value = key.default
        else:
            raw_value = given[name]
        try:
            out[name] = _read_value(where, raw_value, key)
        except UsageError as exc:
            problems.append(str(exc))
    return out


def _read_value(where: str, raw_value: Any, key: Key) -> Any:
    if isinstance(raw_value, str) and raw_value.strip().upper().startswith("FILL IN"):
        raise UsageError(f"{where} still says {raw_value!r}: fill it in")
    if key.kind is str:
        if not isinstance(raw_value, str):
            raise UsageError(f"{where} must be text, got {raw_value!r}")
        if key.choices and raw_value not in key.choices:
            raise UsageError(f"{where} = {raw_value!r} is not one of {', '.join(key.choices)}")
        return raw_value
    if key.unit is None:
        if isinstance(raw_value, bool) or not isinstance(raw_value, int | float):
            raise UsageError(f"{where} must be a plain number, got {raw_value!r}")
        value = float(raw_value)
    else:
        value = to_unit(raw_value, key.unit, name=where)
    if not math.isfinite(value) and not (math.isinf(value) and key.maximum == math.inf):
        raise UsageError(f"{where} must be finite, got {raw_value!r}")
    unit = f" {key.unit}" if key.unit else ""
    if key.minimum is not None and value < key.minimum:
        raise UsageError(f"{where} = {raw_value!r} is below the minimum {key.minimum:g}{unit}")
    if key.maximum is not None and value > key.maximum:
        raise UsageError(f"{where} = {raw_value!r} is above the maximum {key.maximum:g}{unit}")
    return value


def _read_channels(daq: dict, problems: list[str]) -> tuple[AnalogChannel, ...]:
    given = daq.get("channels") if isinstance(daq, dict) else None
    if not isinstance(given, dict):
        problems.append("missing section [daq.channels]")
        return ()
    channels = []
    known = CHANNEL_NAMES + OPTIONAL_CHANNEL_NAMES
    for name in given:
        if name not in known:
            problems.append(f"unknown channel [daq.channels.{name}] (known: {', '.join(known)})")
    for name in known:
        table = given.get(name)
        if table is None and name in OPTIONAL_CHANNEL_NAMES:
            continue
        if not isinstance(table, dict):
            problems.append(f"missing section [daq.channels.{name}]")
            continue
        before = len(problems)
        v = _read_table(f"daq.channels.{name}", table, CHANNEL_SCHEMA, problems)
        if len(problems) > before:
            continue
        if v["min"] >= v["max"]:
            problems.append(f"[daq.channels.{name}] min must be below max")
            continue
        channels.append(AnalogChannel(name, v["physical"], v["min"], v["max"], v["terminal"]))
    return tuple(channels)


def _read_sim(sim: Any, problems: list[str]) -> tuple[int, dict[str, float]]:
    if not isinstance(sim, dict):
        problems.append("[sim] must be a table")
        return 0, {}
    for name in sim:
        if name not in SIM_KEYS:
            problems.append(f"unknown key [sim] {name}")
    seed = sim.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        problems.append(f"[sim] seed must be a whole number >= 0, got {seed!r}")
        seed = 0
    faults: dict[str, float] = {}
    given_faults = sim.get("faults") or {}
    if not isinstance(given_faults, dict):
        problems.append("[sim.faults] must be a table of fault times")
        given_faults = {}
    for name, value in given_faults.items():
        if name not in FAULT_KEYS:
            problems.append(f"unknown key [sim.faults] {name} (known: {', '.join(FAULT_KEYS)})")
            continue
        try:
            faults[name] = _read_value(f"[sim.faults] {name}", value, Key(float, "s", 0.0))
        except UsageError as exc:
            problems.append(str(exc))
    return seed, faults


def _cross_checks(values, channels, problems) -> None:
    selftest = values["selftest"]
    if selftest["line_time_constant_min"] >= selftest["line_time_constant_max"]:
        problems.append("[selftest] line_time_constant_min must be below line_time_constant_max")
    compressor = values["compressor"]
    if compressor["stall_duty"] >= compressor["max_duty"]:
        problems.append("[compressor] stall_duty must be below max_duty")
    if compressor["pwm"] == "serial-board" and not compressor["serial_port"]:
        if not backend(values["rig"]["backend"]).simulates_serial_board:
            problems.append('[compressor] serial_port is needed when pwm = "serial-board"')
    daq, control = values["daq"], values["control"]
    loop_period_s = 1.0 / control["loop_rate"]
    if values["safety"]["watchdog_timeout"] < 5 * loop_period_s:
        problems.append(
            f"[safety] watchdog_timeout must be at least 5 loop periods "
            f"({5 * loop_period_s:g} s at [control] loop_rate {control['loop_rate']:g} Hz)"
        )
    if control["loop_rate"] > daq["sample_rate"] / 10:
        problems.append("[control] loop_rate must be at most a tenth of [daq] sample_rate")
    # a run acquires the core channels and at most one stage monitor signal
    largest = len(CHANNEL_NAMES) + min(1, len(channels) - len(CHANNEL_NAMES))
    aggregate = daq["sample_rate"] * largest
    if aggregate > 1.0e6:
        problems.append(
            f"[daq] sample_rate x {largest} channels = {aggregate:g} S/s exceeds the "
            "USB-6361's 1 MS/s aggregate"
        )
