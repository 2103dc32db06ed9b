"""What surrounds a run without being one of its parameters, in one place.

Two things:

* What the process says about every run it makes. The command line sets it once from its
  options (`--pace`, `--sample-name`, `--operator`, `--note`) and installs the stop
  control its signal handlers feed (rig/engine/signals.py); `prepare` applies it, once,
  to every run the command makes (a calibration's run, each scan of an envelope ladder),
  and an option a run was given itself wins. The API and the window set nothing here.
* The procedure this thread is running, if any: a run a procedure makes (a calibration's
  sweep) is steered and watched as the procedure is, through the procedure's control and
  event bus.
"""

from __future__ import annotations

import dataclasses
import re
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rig.engine.control import RunControl
    from rig.engine.delivery import EventBus
    from rig.engine.protocol import RunOptions

PACES = {"realtime": 1.0, "fast": 0.0}
"""--pace: the simulated world's wall-clock pacing factor."""
METADATA = ("sample_name", "operator", "note")


@dataclasses.dataclass
class ProcessDefaults:
    pace: str | None = None
    metadata: dict[str, str] = dataclasses.field(default_factory=dict)
    meta: dict[str, str] = dataclasses.field(default_factory=dict)


_PROCESS = ProcessDefaults()


def set_process_defaults(
    *, pace: str | None = None, meta: dict[str, str] | None = None, **metadata: str
) -> None:
    """The command line's word on every run it makes (called once, from its options);
    `meta` is the free-form `--meta key=value` metadata."""
    _PROCESS.pace = pace
    _PROCESS.metadata = {k: str(v) for k, v in metadata.items() if k in METADATA and v}
    _PROCESS.meta = {str(k): str(v) for k, v in (meta or {}).items()}


def clear_process_defaults() -> None:
    _PROCESS.pace = None
    _PROCESS.metadata = {}
    _PROCESS.meta = {}


def with_process_defaults(options: RunOptions) -> RunOptions:
    """`options` with what the process says filled in where the run said nothing (for
    `meta`, key by key: a run's own value of a key wins)."""
    changes: dict = {k: v for k, v in _PROCESS.metadata.items() if not getattr(options, k)}
    if options.pace is None and _PROCESS.pace is not None:
        changes["pace"] = _PROCESS.pace
    if _PROCESS.meta:
        changes["meta"] = {**_PROCESS.meta, **options.meta}
    return dataclasses.replace(options, **changes) if changes else options


META_KEY = re.compile(r"^[A-Za-z][A-Za-z0-9_.-]{0,63}$")
RESERVED_META = frozenset({"sample", "status", "protocol", "operator", "note", "backend"})
"""Names the catalogue's search means otherwise (`--where sample=...` is the sample)."""


MAX_METADATA_CHARS = 100_000
"""A sample name, operator, note or --meta value: a page of text is 3000 characters. Far
below the readers' bound on an attribute (rig/runfile/reader.py), so every file the rig
writes, every reader reads alike."""


def check_metadata(options: RunOptions) -> None:
    """The run's words about itself fit in its file (UsageError before anything opens)."""
    from rig.parameters import ParameterError

    given = [(k, "", getattr(options, k)) for k in METADATA]
    given += [("meta", f"{k}: ", v) for k, v in options.meta.items()]
    for option, key, text in given:
        if len(str(text)) > MAX_METADATA_CHARS:
            raise ParameterError(  # "--note ..." on the command line, "note ..." from the API
                option,
                f"{key}{len(str(text))} characters is more than the {MAX_METADATA_CHARS} a "
                "run file keeps; put a long text in a file beside the run and name it",
            )


def check_meta(meta: dict[str, str]) -> dict[str, str]:
    """Free-form metadata keys are short names (letters, digits, `_.-`, a letter first),
    not the catalogue's own fields; values are text. UsageError otherwise."""
    from rig.errors import UsageError

    checked = {}
    for key, value in meta.items():
        key = str(key)
        if not META_KEY.match(key):
            raise UsageError(
                f"--meta {key!r}: a key is a name of letters, digits and _ . - (a letter "
                "first, at most 64), e.g. --meta tip=NSC15"
            )
        if key in RESERVED_META:
            raise UsageError(
                f"--meta {key}: that name is the catalogue's own field; "
                + ("use --sample-name" if key == "sample" else "choose another key")
            )
        checked[key] = str(value)
    return checked


def process_control() -> RunControl | None:
    """The stop control the command line installed (its signal handlers feed it)."""
    from rig.engine.signals import process_control as installed

    return installed()


@dataclasses.dataclass(frozen=True)
class Procedure:
    control: RunControl | None
    bus: EventBus


_PROCEDURE = threading.local()


def procedure() -> Procedure | None:
    """The control and events of the procedure this thread is running, if any."""
    return getattr(_PROCEDURE, "value", None)


@contextmanager
def running_procedure(control: RunControl | None, bus: EventBus) -> Iterator[None]:
    outer = procedure()
    _PROCEDURE.value = Procedure(control, bus)
    try:
        yield
    finally:
        _PROCEDURE.value = outer
