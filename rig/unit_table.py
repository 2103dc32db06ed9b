"""The rig's own units, read without pint: a start-up shortcut, checked against pint.

Importing pint and building its registry costs 0.3 to 0.5 s, a fifth of a whole default
`rig sweep`. Every quantity the rig itself declares (options, config keys and their
defaults) is a number, an SI prefix and one of a few units, so this table answers those;
anything else (other units, unit algebra, any text it does not fully match) returns None
and goes to pint. tests/test_defaults_unit_table.py checks every entry against pint.
"""

from __future__ import annotations

import re

# base symbol -> (dimension, factor to the SI unit of that dimension). Pa and V are kept
# as dimensions of their own: the rig never converts between them and other units.
_BASES: dict[str, tuple[tuple[tuple[str, int], ...], float]] = {
    "Pa": ((("pressure", 1),), 1.0),
    "s": ((("time", 1),), 1.0),
    "m": ((("length", 1),), 1.0),
    "Hz": ((("time", -1),), 1.0),
    "V": ((("voltage", 1),), 1.0),
}
_UNPREFIXED = {"day": ((("time", 1),), 86400.0)}
_PREFIXES = {"": 0, "p": -12, "n": -9, "u": -6, "m": -3, "k": 3, "M": 6}
_NUMBER = r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
_QUANTITY = re.compile(rf"^\s*({_NUMBER})\s*([A-Za-z]*)\s*(?:/\s*([A-Za-z]+))?\s*$")


def _symbol(text: str) -> tuple[dict[str, int], int, float] | None:
    """(dimension exponents, power of ten, other factor) of one symbol such as 'kPa'."""
    if text in _UNPREFIXED:
        dims, factor = _UNPREFIXED[text]
        return dict(dims), 0, factor
    for prefix, power in _PREFIXES.items():
        base = text[len(prefix) :]
        if text.startswith(prefix) and base in _BASES:
            dims, factor = _BASES[base]
            return dict(dims), power, factor
    return None


def _unit(numerator: str, denominator: str | None) -> tuple[dict[str, int], int, float] | None:
    if numerator:
        top = _symbol(numerator)
        if top is None:
            return None
    else:
        top = ({}, 0, 1.0)
    if denominator is None:
        return top
    bottom = _symbol(denominator)
    if bottom is None:
        return None
    dims = dict(top[0])
    for name, exponent in bottom[0].items():
        dims[name] = dims.get(name, 0) - exponent
    return {k: v for k, v in dims.items() if v}, top[1] - bottom[1], top[2] / bottom[2]


def convert(text: str, unit: str) -> float | None:
    """`text` (e.g. '20kPa', '0.08/kPa', '112um/s') in `unit`, or None if the table does
    not cover both, or their dimensions differ (pint then gives the error message)."""
    match = _QUANTITY.match(text)
    if match is None or not (match.group(2) or match.group(3)):
        return None  # a bare number: pint's path says what is wrong with it
    source = _unit(match.group(2), match.group(3))
    target_match = _QUANTITY.match(f"1{unit}")
    target = _unit(target_match.group(2), target_match.group(3)) if target_match else None
    if source is None or target is None or source[0] != target[0]:
        return None
    # the ratio first, as an exact power of ten where it is one, so 112um/s in um/s is
    # 112 exactly and not 112 * 1e-6 / 1e-6
    ratio = 10.0 ** (source[1] - target[1]) * (source[2] / target[2])
    return float(match.group(1)) * ratio
