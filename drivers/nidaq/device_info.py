"""What an NI DAQ device says about itself, for `rig devices` and wiring checks."""

from __future__ import annotations

from collections.abc import Sequence

from drivers.errors import DeviceError
from drivers.nidaq.errors import as_device_error
from drivers.nidaq.session import NidaqSession


def describe_device(
    session: NidaqSession, *, analog_inputs: Sequence[str] = (), counters: Sequence[str] = ()
) -> dict[str, object]:
    """Product, channels, ranges and rate limits; the named channels must exist on it."""
    import nidaqmx.system

    try:
        device = nidaqmx.system.Device(session.device, grpc_options=session.grpc_options())
        ai = list(device.ai_physical_chans.channel_names)
        co = list(device.co_physical_chans.channel_names)
        ranges = list(device.ai_voltage_rngs)
        info: dict[str, object] = {
            "where": session.describe(),
            "product": device.product_type,
            "simulated": bool(device.is_simulated),
            "analog_inputs": len(ai),
            "counters": len(co),
            "ai_ranges_v": [[ranges[i], ranges[i + 1]] for i in range(0, len(ranges) - 1, 2)],
            "ai_max_single_channel_rate_hz": device.ai_max_single_chan_rate,
            "ai_max_aggregate_rate_hz": device.ai_max_multi_chan_rate,
        }
    except DeviceError:
        raise
    except Exception as exc:
        where = f"DAQ {session.describe()}"
        raise (as_device_error(exc, where) or DeviceError(f"{where}: {exc}")) from exc
    missing = [c for c in analog_inputs if session.physical(c) not in ai]
    missing += [c for c in counters if session.physical(c) not in co]
    if missing:
        raise DeviceError(
            f"DAQ {session.describe()} ({info['product']}) has no {', '.join(missing)}"
        )
    return info
