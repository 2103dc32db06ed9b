"""A record's standing in its store: rejected, pinned, or neither.

Nothing in a store is deleted or overwritten, so a judgement on a record is itself a new
file:

* a record a procedure stored although its fit failed its own checks (`--keep-anyway`)
  says so from the start: `[record] status = "rejected"` and `rejected_reason`;
* `rig calibrate reject ID --reason TEXT`, `pin ID` and `unpin ID` each write one action
  file into the store's `actions/` folder (opened exclusively, dated, with the reason).

The newest action on a record decides its standing. A rejected record is never current
and never used by a run. A pinned record is current for its slot (and the components it
was made with) even when newer records of that slot exist, until it is unpinned or
another record of the same slot is pinned after it.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import tomli_w

from calibration.text_files import read_small_text

ACTIONS_FOLDER = "actions"
MAX_ACTION_BYTES = 100_000
"""An action is a few lines of TOML (a FIFO or a device named like one is refused)."""
ACTIONS = ("reject", "pin", "unpin")
REJECTED = "rejected"
"""The one value a record's own [record] status may have ("" or absent: none)."""
HEADER = "# written by `rig calibrate reject|pin|unpin`; do not edit: a newer action decides\n"


class StandingError(Exception):
    """An action file is unreadable or names what the store does not hold."""


@dataclass(frozen=True)
class StoreAction:
    action: str
    record_id: str
    reason: str
    date: datetime
    path: str


@dataclass(frozen=True)
class Standing:
    """By record id: why it is rejected, and why (and since when) it is pinned."""

    rejected: dict[str, str] = field(default_factory=dict)
    pinned: dict[str, tuple[datetime, str]] = field(default_factory=dict)

    def of(self, record_id: str) -> str:
        """ "rejected", "pinned" or ""."""
        if record_id in self.rejected:
            return "rejected"
        return "pinned" if record_id in self.pinned else ""


def record_status_problem(record: dict[str, Any]) -> str | None:
    """What is wrong with a record's own [record] status, if anything."""
    status = record.get("status", "")
    if status not in ("", REJECTED):
        return f"[record] status must be {REJECTED!r} or absent, not {status!r}"
    if status == REJECTED and not isinstance(record.get("rejected_reason"), str):
        return "[record] rejected_reason is missing (a rejected record says why)"
    return None


def actions_folder(store_folder: Path) -> Path:
    return Path(store_folder) / ACTIONS_FOLDER


def read_actions(store_folder: Path, known_ids: set[str]) -> list[StoreAction]:
    """Every action in the store, oldest first; one naming an unknown record is an error."""
    folder = actions_folder(store_folder)
    if not folder.is_dir():
        return []
    actions = []
    for path in sorted(folder.glob("*.toml")):
        where = f"calibration store action {path}"
        try:
            raw = tomllib.loads(read_small_text(path, MAX_ACTION_BYTES)).get("action")
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            raise StandingError(f"{where}: cannot be read ({exc})") from None
        if not isinstance(raw, dict):
            raise StandingError(f"{where}: missing [action] table")
        kind, record_id = raw.get("action"), raw.get("record")
        if kind not in ACTIONS:
            raise StandingError(f"{where}: action must be one of {', '.join(ACTIONS)}")
        if record_id not in known_ids:
            raise StandingError(f"{where}: names record {record_id!r}, not in the store")
        try:
            date = datetime.fromisoformat(str(raw.get("date", "")).replace("Z", "+00:00"))
        except ValueError:
            raise StandingError(f"{where}: date is not an ISO 8601 time") from None
        actions.append(StoreAction(kind, record_id, str(raw.get("reason", "")), date, str(path)))
    return sorted(actions, key=lambda a: (a.date, a.path))


def write_action(
    store_folder: Path, action: str, record_id: str, reason: str, *, now: datetime | None = None
) -> StoreAction:
    """A new action file (never overwriting one)."""
    if action not in ACTIONS:
        raise StandingError(f"unknown store action {action!r}")
    now = now or datetime.now(UTC)
    folder = actions_folder(store_folder)
    folder.mkdir(parents=True, exist_ok=True)
    date = now.isoformat(timespec="microseconds").replace("+00:00", "Z")
    body = {"action": {"action": action, "record": record_id, "reason": reason, "date": date}}
    path = folder / f"{now.strftime('%Y%m%dT%H%M%S%fZ')}-{action}-{record_id}.toml"
    with open(path, "x", encoding="utf-8") as f:
        f.write(HEADER + tomli_w.dumps(body))
    return StoreAction(action, record_id, reason, now, str(path))


def standing_of(records: list, actions: list[StoreAction]) -> Standing:
    """Each record's standing from its own status and the actions on it (newest wins)."""
    rejected = {
        r.id: r.record.get("rejected_reason", "")
        for r in records
        if r.record.get("status", "") == REJECTED
    }
    pinned: dict[str, tuple[datetime, str]] = {}
    for action in actions:  # oldest first: the newest on each record decides
        if action.action == "reject":
            rejected[action.record_id] = action.reason
            pinned.pop(action.record_id, None)
        elif action.action == "pin":
            pinned[action.record_id] = (action.date, action.reason)
        else:
            pinned.pop(action.record_id, None)
    return Standing(rejected, pinned)


def usable(records: list, standing: Standing) -> list:
    """The records a run may use (not rejected), with each group's pinned record moved to
    the end of its group's order so that "the newest" picks it."""
    kept = [r for r in records if r.id not in standing.rejected]
    pinned = sorted(
        (r for r in kept if r.id in standing.pinned), key=lambda r: standing.pinned[r.id][0]
    )
    return [r for r in kept if r.id not in standing.pinned] + pinned
