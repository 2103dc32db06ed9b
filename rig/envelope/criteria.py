"""The criteria that define a critical speed, by name, each a verdict on one run's figures.

* `bounce-rms`: the largest tip-surface gap and the rms height error against the quasi-static
  trace *at the same pressure* both within the tolerance. The air's offset is not an error
  under it: a tip pressed 24 nm deeper may rise 34 nm above its own rest before it counts.
* `offset-aware`: the largest rise above the quasi-static trace *without air* (the lever's own
  set point) and the rms against that trace both within the tolerance: what the air does
  to the trace, its offset included, counts.
* `contact-time`: the fraction of the evaluated time out of contact within
  `out_of_contact_tolerance` (1 % by default).

The paper's own measure, the deviation ratio (rig/envelope/analysis.py), compares two runs
and defines no critical speed; it is not among these.
"""

from __future__ import annotations

from typing import Protocol


class JudgedFigures(Protocol):
    """What the criteria read of a run's figures (rig.envelope.model_run.RunFigures): the
    criteria sit below the model run, which calls them, so they name no class of it."""

    bounce_m: float
    rms_height_error_m: float
    rise_above_no_air_m: float
    rms_against_no_air_m: float
    time_out_of_contact_fraction: float


class Tolerances(Protocol):
    """What the criteria read of a study's settings (rig.envelope.model_run.RunSettings)."""

    tolerance_m: float
    out_of_contact_tolerance: float


BOUNCE_RMS = "bounce-rms"
OFFSET_AWARE = "offset-aware"
CONTACT_TIME = "contact-time"
CRITERIA: tuple[str, ...] = (BOUNCE_RMS, OFFSET_AWARE, CONTACT_TIME)
DEFAULT_SCAN_CRITERION = OFFSET_AWARE
"""What `rig scan --speed max` takes unless told otherwise."""

DESCRIPTIONS = {
    BOUNCE_RMS: "bounce and rms height error against the quasi-static trace at the same "
    "pressure, within the tolerance",
    OFFSET_AWARE: "rise above and rms against the quasi-static trace without air (the air's "
    "offset counts), within the tolerance",
    CONTACT_TIME: "fraction of the time out of contact within its tolerance",
}

_FIELDS = {
    BOUNCE_RMS: "allowed",
    OFFSET_AWARE: "allowed_offset_aware",
    CONTACT_TIME: "allowed_contact_time",
}


def verdicts(figures: JudgedFigures, settings: Tolerances) -> dict[str, bool]:
    """Every criterion's verdict on one run's figures."""
    tol = settings.tolerance_m
    return {
        BOUNCE_RMS: bool(figures.bounce_m <= tol and figures.rms_height_error_m <= tol),
        OFFSET_AWARE: bool(
            figures.rise_above_no_air_m <= tol and figures.rms_against_no_air_m <= tol
        ),
        CONTACT_TIME: bool(
            figures.time_out_of_contact_fraction <= settings.out_of_contact_tolerance
        ),
    }


def allowed(figures: object, criterion: str) -> bool:
    """The stored verdict of `criterion` on a run."""
    return bool(getattr(figures, _FIELDS[criterion]))


def parse_criteria(text: str) -> tuple[str, ...]:
    """`all` or a comma-separated list of criterion names, in the order of CRITERIA."""
    from rig.envelope.options import parse_names

    return parse_names(text, CRITERIA, everything=CRITERIA, what="criterion")


def slug(criterion: str) -> str:
    """The criterion's name where a file needs an identifier: offset_aware."""
    return criterion.replace("-", "_")
