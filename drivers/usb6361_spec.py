"""Facts about the NI USB-6361 that both its driver and its simulations must agree on.

Sources: docs/references.md §4 (X Series User Manual table 4-5, labscript capability
files). The range list and the 16-bit resolution are marked unconfirmed there: check them
against the device (`rig devices` prints what the device reports).
"""

AI_RANGES_V: tuple[float, ...] = (0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0)  # bipolar ±V
AI_RESOLUTION_BITS = 16
AI_MAX_SINGLE_CHANNEL_RATE_HZ = 2.0e6
AI_MAX_AGGREGATE_RATE_HZ = 1.0e6
AI_PHYSICAL_CHANNELS = 16
AO_RANGE_V = 10.0
AO_PHYSICAL_CHANNELS = 2
COUNTERS = 4
TIMEBASE_HZ = 100.0e6


def ai_range_for(min_v: float, max_v: float) -> float:
    """The smallest bipolar input range that holds [min_v, max_v], as DAQmx chooses it."""
    needed = max(abs(min_v), abs(max_v))
    for half_range in AI_RANGES_V:
        if needed <= half_range:
            return half_range
    raise ValueError(f"{min_v}..{max_v} V is outside the USB-6361's ±10 V input range")


def ai_code_width_v(half_range_v: float) -> float:
    """Volts per ADC code on a bipolar range."""
    return 2.0 * half_range_v / 2**AI_RESOLUTION_BITS
