"""What the command line says about every run it makes: who, on what, at which pace.

`--sample-name`, `--operator`, `--note` and `--pace` are options of every run command
(rig/commands/sweep.py adds them with the other common run options). The command line
sets them here once; the run session takes them for every run the command makes, so a
calibration, a selftest or each scan of an envelope ladder records them too, without
each procedure passing them along. Runs from the Python API or the window give their own.
"""

from __future__ import annotations

from typing import Any

_METADATA: dict[str, str] = {}
_PACE: str | None = None


def set_from_arguments(args: Any) -> None:
    global _PACE
    for key in ("sample_name", "operator", "note"):
        value = getattr(args, key, "")
        if value:
            _METADATA[key] = str(value)
    _PACE = getattr(args, "pace", None)


def clear() -> None:
    global _PACE
    _METADATA.clear()
    _PACE = None


def metadata() -> dict[str, str]:
    return dict(_METADATA)


def pace() -> str | None:
    return _PACE
