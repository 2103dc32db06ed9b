"""Quantities with units at the edges of the rig (command line and config files).

Everything inside the rig is a plain float in a unit the name says (`_kpa`, `_s`, `_hz`);
this module is the one place where text such as "20kPa" or "112um/s" becomes such a float.
"""

from __future__ import annotations

import math
import re
import sys
from functools import lru_cache

from rig.errors import UsageError
from rig.unit_table import convert


@lru_cache(maxsize=1)
def _registry():
    import pint  # imported lazily: pint's registry takes a noticeable time to build

    return pint.UnitRegistry()


def to_unit(text: str | float | int, unit: str, *, name: str) -> float:
    """The magnitude of `text` (e.g. "20kPa", "0.2 s", "112µm/s") expressed in `unit`.

    A bare number is refused unless `unit` is dimensionless, so that "--stop 20" cannot be
    read as 20 Pa by one person and 20 kPa by another. `name` is the option or config key the
    value came from; it starts the error message.
    """
    if isinstance(text, str):
        fast = convert(text.replace("µ", "u").replace("μ", "u"), unit)
        if fast is not None:
            return _usable(fast, text, unit, name)
    registry = _registry()
    target = registry.Unit(unit)
    if isinstance(text, bool):
        raise UsageError(f"{name}: expected a quantity in {unit}, got {text!r}")
    if isinstance(text, int | float):
        if target.dimensionless:
            return _usable(float(text), text, unit, name)
        raise UsageError(f"{name}: {text!r} has no unit; write it with one, e.g. '{text}{unit}'")
    cleaned = str(text).strip().replace("µ", "u").replace("μ", "u")
    if not cleaned:
        raise UsageError(f"{name}: empty value; expected a quantity in {unit}")
    try:
        quantity = registry.Quantity(cleaned)
    except Exception as exc:  # pint raises several unrelated types for bad text
        raise UsageError(f"{name}: cannot read {text!r} as a quantity ({exc})") from None
    if not isinstance(quantity, registry.Quantity):
        quantity = registry.Quantity(quantity)
    if quantity.dimensionless and not target.dimensionless:
        raise UsageError(f"{name}: {text!r} has no unit; write it with one, e.g. '{text}{unit}'")
    try:
        value = float(quantity.to(target).magnitude)
    except Exception:
        raise UsageError(
            f"{name}: {text!r} is not a {_dimension_word(target)} (expected units like {unit})"
        ) from None
    return _usable(value, text, unit, name)


def display_unit(unit: str) -> str:
    """A unit as people read it: the micro prefix as µ ('um/s' -> 'µm/s'); typed input
    takes 'u' or 'µ' alike."""
    return re.sub(r"(?<![A-Za-z])u(?=[A-Za-z])", "µ", unit)


def _usable(value: float, text: object, unit: str, name: str) -> float:
    """Refuse what no computation can use: inf, NaN and subnormal magnitudes.

    A subnormal value (below ~2.2e-308) has lost precision already, and dividing by it
    overflows: `--step 1e-320kPa` would make an infinite number of steps.
    """
    if not math.isfinite(value):
        raise UsageError(f"{name}: {text!r} is not a finite quantity in {unit}")
    if value != 0.0 and abs(value) < sys.float_info.min:
        raise UsageError(f"{name}: {text!r} is too small to compute with (below 1e-308 {unit})")
    return value


def _dimension_word(unit) -> str:
    words = {
        "[mass] / [length] / [time] ** 2": "pressure",
        "[time]": "time",
        "[length]": "length",
        "[length] / [time]": "speed",
        "1 / [time]": "frequency",
        "[current] * [length] ** 2 * [mass] / [time] ** 3": "voltage",
    }
    return words.get(str(unit.dimensionality), f"quantity of dimension {unit.dimensionality}")
