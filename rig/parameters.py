"""Declared protocol parameters: a name, a unit, bounds, a default and a help text.

A protocol lists its parameters once; the command line builds its options from them and
the protocol checks a whole set of values before any output moves. Values are held as
floats in the declared unit. Bounds refuse, they never clip.
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from rig.errors import UsageError
from rig.units import display_unit, to_unit


@dataclass(frozen=True)
class QuantityParameter:
    name: str
    unit: str
    default: str
    help: str
    minimum: float | None = None
    maximum: float | None = None

    @property
    def option(self) -> str:
        return "--" + self.name.replace("_", "-")

    def parse(self, text: str | float) -> float:
        value = to_unit(text, self.unit, name=self.option)
        self.check(value)
        return value

    def check(self, value: float) -> None:
        unit = display_unit(self.unit)
        if value != value:  # NaN
            raise UsageError(f"{self.option}: not a number")
        if self.minimum is not None and value < self.minimum:
            raise UsageError(
                f"{self.option} {value:g} {unit} is below the minimum {self.minimum:g} {unit}"
            )
        if self.maximum is not None and value > self.maximum:
            raise UsageError(
                f"{self.option} {value:g} {unit} is above the maximum {self.maximum:g} {unit}"
            )


def add_options(parser: argparse.ArgumentParser, parameters: Sequence[QuantityParameter]):
    for p in parameters:
        parser.add_argument(
            p.option,
            dest=p.name,
            default=p.default,
            metavar=p.unit,
            help=f"{p.help} [default {p.default}]",
        )


def parse_all(
    parameters: Sequence[QuantityParameter], given: Mapping[str, str | float]
) -> dict[str, float]:
    """Every parameter's value in its unit; unknown names or bad values raise UsageError."""
    unknown = set(given) - {p.name for p in parameters}
    if unknown:
        raise UsageError(f"unknown parameter(s): {', '.join(sorted(unknown))}")
    return {p.name: p.parse(given.get(p.name, p.default)) for p in parameters}
