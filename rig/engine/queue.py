"""A run queue: protocol runs one after another, each through the engine's one door.

A queue file is TOML; each `[[run]]` names its protocol and gives its parameters and run
options under the names `rig.run` takes:

    name = "overnight"                  # optional: how the summary names the queue
    out = "runs/overnight"              # optional: where the runs go (--out wins)
    on_failure = "stop"                 # or "continue": what a failed run does to the rest

    [defaults]                          # optional: every run's options unless it says
    sample_name = "TGZ1"
    meta = { tip = "NSC15" }

    [[run]]
    protocol = "pressure-sweep"
    stop = "2 kPa"
    dwell = "0.2 s"

    [[run]]
    protocol = "pressure-sweep"
    config = "rig-b.toml"               # a config path, from the queue file's folder
    label = "sweep on rig b"

    [[run]]
    protocol = "grating-scan"
    lines = 8

Every entry is prepared (parsed and checked against its config) before the first run
starts, so a bad entry is refused with nothing run. Each run's file records the queue
and its place in it (`@queue_file`, `@queue_index`, `@queue_length`, `@queue_json`).
A stop (Ctrl-C, the window's Stop) ends the current run through the normal shutdown
and skips the rest; `resume` skips the entries that already have a complete run file
in the output folder (matched by the queue file, the place and the entry's own text),
so an interrupted queue is run again from where it stopped.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import tomllib
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from calibration.text_files import FileTooLarge, NotARegularFile, read_small_text
from rig.engine.protocol import PreparedRun, Protocol, RunOptions, RunOutcome
from rig.errors import UsageError

RUN_OPTION_NAMES = tuple(f.name for f in dataclasses.fields(RunOptions) if f.name != "queue")
ENTRY_KEYS = ("protocol", "label", "config")
QUEUE_KEYS = ("name", "out", "on_failure", "defaults", "run")
ON_FAILURE = ("stop", "continue")


@dataclass(frozen=True)
class QueueEntry:
    """One run of a queue: its protocol, parameter values (text, as on the command line)
    and run options."""

    protocol: str
    values: dict[str, Any]
    options: dict[str, Any] = field(default_factory=dict)
    label: str = ""
    config: str | None = None

    @property
    def title(self) -> str:
        return self.label or self.protocol

    def fingerprint(self) -> str:
        """What the entry asks for, as a short hash: a resumed queue skips an entry only
        if a complete run of exactly this entry exists."""
        text = json.dumps(
            {
                "protocol": self.protocol,
                "values": self.values,
                "options": self.options,
                "config": self.config,
            },  # fmt: skip
            sort_keys=True,
            default=str,
        )
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def as_toml_table(self) -> dict[str, Any]:
        table: dict[str, Any] = {"protocol": self.protocol}
        if self.label:
            table["label"] = self.label
        if self.config:
            table["config"] = self.config
        table.update(self.values)
        table.update(self.options)
        return table


@dataclass
class RunQueue:
    entries: list[QueueEntry]
    path: Path | None = None
    name: str = ""
    out: str | None = None
    on_failure: str = "stop"

    @property
    def uid(self) -> str:
        """The queue's identity: a hash of its entries (the same queue, the same uid)."""
        text = "".join(e.fingerprint() for e in self.entries)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def place(self, index: int) -> dict[str, Any]:
        """What entry `index` (0-based) records of the queue in its run file (1-based)."""
        entry = self.entries[index]
        return {
            "file": str(self.path.resolve()) if self.path else "",
            "name": self.name,
            "uid": self.uid,
            "index": index + 1,
            "length": len(self.entries),
            "entry": entry.title,
            "entry_sha": entry.fingerprint(),
        }

    def to_toml(self) -> str:
        import tomli_w

        doc: dict[str, Any] = {}
        if self.name:
            doc["name"] = self.name
        if self.out:
            doc["out"] = self.out
        if self.on_failure != "stop":
            doc["on_failure"] = self.on_failure
        doc["run"] = [e.as_toml_table() for e in self.entries]
        return tomli_w.dumps(doc)


MAX_QUEUE_BYTES = 10_000_000
"""A queue of thousands of runs is well below this."""


def load_queue(path: str | Path) -> RunQueue:
    """Read a queue file (UsageError with one line for anything wrong with it)."""
    path = Path(path)
    try:
        text = read_small_text(path, MAX_QUEUE_BYTES)
    except FileNotFoundError:
        raise UsageError(f"queue file {path} does not exist") from None
    except (NotARegularFile, FileTooLarge) as exc:
        raise UsageError(f"queue file: {exc}; give a TOML file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise UsageError(f"queue file {path} cannot be read: {exc}") from None
    return parse_queue(text, path=path)


def parse_queue(text: str, *, path: Path | None = None) -> RunQueue:
    where = str(path) if path else "queue"
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise UsageError(f"{where}: not valid TOML: {exc}") from None
    unknown = sorted(set(doc) - set(QUEUE_KEYS))
    if unknown:
        raise UsageError(
            f"{where}: unknown key {unknown[0]!r} (a queue has {', '.join(QUEUE_KEYS)})"
        )
    runs = doc.get("run")
    if not isinstance(runs, list) or not runs:
        raise UsageError(f"{where}: no [[run]] entries: a queue lists its runs as [[run]] tables")
    on_failure = doc.get("on_failure", "stop")
    if on_failure not in ON_FAILURE:
        raise UsageError(f"{where}: on_failure must be one of {', '.join(ON_FAILURE)}")
    defaults = doc.get("defaults", {})
    if not isinstance(defaults, dict):
        raise UsageError(f"{where}: [defaults] must be a table")
    bad = sorted(set(defaults) - set(RUN_OPTION_NAMES) - {"config"})
    if bad:
        raise UsageError(
            f"{where}: [defaults] {bad[0]!r} is not a run option ({', '.join(RUN_OPTION_NAMES)})"
        )
    entries = [_entry(where, i, table, defaults) for i, table in enumerate(runs)]
    return RunQueue(
        entries,
        path=path,
        name=str(doc.get("name", "")),
        out=str(doc["out"]) if "out" in doc else None,
        on_failure=on_failure,
    )


def _entry(where: str, index: int, table: Any, defaults: Mapping[str, Any]) -> QueueEntry:
    if not isinstance(table, dict) or "protocol" not in table:
        raise UsageError(f'{where}: run {index + 1} names no protocol (protocol = "...")')
    table = {**defaults, **table}
    values = {k: v for k, v in table.items() if k not in ENTRY_KEYS and k not in RUN_OPTION_NAMES}
    options = {k: v for k, v in table.items() if k in RUN_OPTION_NAMES}
    if "meta" in options and not isinstance(options["meta"], dict):
        raise UsageError(
            f'{where}: run {index + 1}: meta must be a table, meta = {{ tip = "NSC15" }}'
        )
    return QueueEntry(
        protocol=str(table["protocol"]),
        values=values,
        options=options,
        label=str(table.get("label", "")),
        config=str(table["config"]) if table.get("config") else None,
    )


@dataclass
class QueueResult:
    """One entry's fate: its outcome, or why it was not run."""

    index: int
    entry: QueueEntry
    status: str
    """complete, aborted, failed, skipped (after a stop or a failure), done-before (resume)."""
    path: str = ""
    error: str = ""
    simulated_time_s: float = float("nan")
    wall_s: float = float("nan")


Lookup = Callable[[str], Protocol]


def prepare_queue(
    queue: RunQueue,
    lookup: Lookup,
    *,
    out: str | Path | None = None,
    overrides: Mapping[str, Any] | None = None,
) -> list[PreparedRun]:
    """Every entry prepared through the one door's `prepare`, before anything runs:
    the first bad entry is refused with its place in the queue."""
    from rig.engine.runner import prepare

    folder = out if out is not None else (queue.out or "runs")
    base = queue.path.parent if queue.path else Path.cwd()
    prepared = []
    for i, entry in enumerate(queue.entries):
        options = {**entry.options, **(overrides or {})}
        options["out"] = Path(options.get("out") or folder)
        if options.get("calibration_dir") is not None:
            options["calibration_dir"] = Path(options["calibration_dir"])
        config = entry.config
        if config is not None and not Path(config).is_absolute():
            config = str(base / config)
        try:
            protocol = lookup(entry.protocol)
            run = prepare(
                protocol,
                entry.values,
                RunOptions(**options, queue=queue.place(i)),
                config,
            )
        except UsageError as exc:
            from rig.parameters import ParameterError

            text = exc.for_command_line() if isinstance(exc, ParameterError) else str(exc)
            raise UsageError(f"queue run {i + 1} ({entry.title}): {text}") from None
        except TypeError as exc:  # an option of the wrong kind (out = 3)
            raise UsageError(f"queue run {i + 1} ({entry.title}): {exc}") from None
        prepared.append(run)
    return prepared


def completed_before(folder: Path, queue: RunQueue) -> dict[int, str]:
    """Entries (0-based) that already have a complete run file in `folder`: index -> path."""
    from rig.runfile.reader import RunReader

    done: dict[int, str] = {}
    wanted = {queue.place(i)["entry_sha"]: i for i in range(len(queue.entries))}
    if not folder.is_dir():
        return done
    for path in sorted(folder.glob("*.h5")):
        try:
            with RunReader(path) as reader:
                if reader.status != "complete" or not reader.attr("queue_json"):
                    continue
                place = json.loads(str(reader.attr("queue_json")))
        except Exception:  # a damaged or foreign file is not a completed entry
            continue
        index = int(place.get("index", 0)) - 1
        if (
            place.get("file") == queue.place(0)["file"]
            and wanted.get(place.get("entry_sha")) == index
        ):
            done[index] = str(path)
    return done


def run_queue(
    queue: RunQueue,
    lookup: Lookup,
    *,
    out: str | Path | None = None,
    resume: bool = False,
    control=None,
    subscribers: Iterable = (),
    overrides: Mapping[str, Any] | None = None,
    on_start: Callable[[int, QueueEntry], None] | None = None,
    on_end: Callable[[QueueResult], None] | None = None,
) -> list[QueueResult]:
    """Run the queue's entries in order, each through `execute`; returns one result per
    entry. `control` is the queue's stop: once it is stopped, the current run ends
    through its shutdown and the rest are skipped."""
    import time

    from rig.engine.control import RunControl
    from rig.engine.runner import execute

    prepared = prepare_queue(queue, lookup, out=out, overrides=overrides)
    control = control or RunControl()
    folder = Path(prepared[0].options.out)
    done = completed_before(folder, queue) if resume else {}
    results: list[QueueResult] = []
    stopped_by = ""
    for i, (entry, run) in enumerate(zip(queue.entries, prepared, strict=True)):
        if i in done:
            result = QueueResult(i, entry, "done-before", path=done[i])
        elif stopped_by:
            result = QueueResult(i, entry, "skipped", error=stopped_by)
        else:
            if on_start is not None:
                on_start(i, entry)
            started = time.monotonic()
            outcome: RunOutcome = execute(run, control=control, subscribers=list(subscribers))
            result = QueueResult(
                i, entry, outcome.status, str(outcome.path), outcome.error,
                outcome.simulated_time_s, time.monotonic() - started,
            )  # fmt: skip
            if control.stop_reason is not None:
                stopped_by = f"not run: the queue was {control.stop_reason} in run {i + 1}"
            elif outcome.status != "complete" and queue.on_failure == "stop":
                stopped_by = f"not run: run {i + 1} ended {outcome.status} (on_failure = stop)"
        results.append(result)
        if on_end is not None:
            on_end(result)
    return results
