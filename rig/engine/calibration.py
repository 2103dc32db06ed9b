"""Which calibration records a run may use: the staleness rules.

A run names the slots it needs: a kind, or for the deflection sensitivity which one
("deflection" is the free-lever gain a sweep needs, "deflection:in-contact" the force-curve
sensitivity a scan's heights need). For each:
* missing: refused (there is nothing to compute with);
* the run takes, per slot, the newest record made with the installed components (the rig
  config's [components]; on a simulated rig whose world holds the soft lever, that lever:
  `installed_components`), so a soft-lever record never stands in for the stiff lever's
  or the other way round;
* only where no record was made with them, the newest of the slot, and then: refused
  unless the user overrides it (`--accept-calibration`), and the override is recorded in
  the run file. Only a simulated rig takes a shipped record (the simulated world's
  starting point, made by no procedure of this rig) with a warning: a record made by a
  procedure is held to a real rig's rule on every backend, so a rehearsal from an empty
  store refuses what the real rig would (another lever's aero record would blow several
  times the air asked);
* older than `[rig] calibration_max_age`: a warning, recorded in the run file.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from datetime import UTC, datetime
from functools import cache
from pathlib import Path

from calibration.records import (
    KINDS,
    CalibrationError,
    CalibrationRecord,
    CalibrationStore,
    made_with,
    shipped_dir,
    slot_kind,
    slot_procedure,
    store_for,
)
from rig.config import RigConfig
from rig.config.backends import is_hardware
from rig.errors import UsageError


@dataclass
class CalibrationUse:
    records: dict[str, CalibrationRecord]
    """By kind: the one record of each kind the run uses."""
    directory: str
    warnings: list[str] = field(default_factory=list)
    overrides: list[str] = field(default_factory=list)

    def embedded(self) -> dict:
        return {kind: r.embedded() for kind, r in self.records.items()}


def calibration_directory(config: RigConfig, given: Path | None) -> Path | None:
    if given is not None:
        return Path(given)
    configured = config["rig"]["calibration_dir"]
    return Path(configured) if configured else None


def is_simulated(backend: str) -> bool:
    return not is_hardware(backend)


def sim_cantilever_name(lever: str) -> str:
    """The component name of a Table 1 lever in the simulated world: "sim-CONTR-soft"."""
    from sim_backends.cantilever.parameters import TABLE_1

    return f"sim-{TABLE_1[lever].type_name}-{lever}"


def installed_components(
    config: RigConfig, backend: str, world_overrides: dict | None = None
) -> dict[str, str]:
    """The components a run or procedure works with, by role.

    The rig config's [components]; on a simulated rig whose world holds another lever
    than its default (`world_overrides` {"cantilever": "soft"}), that lever's name in place
    of the config's cantilever. On hardware the config alone says what is installed.
    """
    from sim_backends.tip import TipParameters  # the lever the world holds by default

    components = dict(config["components"])
    default_lever = TipParameters().cantilever
    lever = (world_overrides or {}).get("cantilever", default_lever)
    if is_simulated(backend) and lever != default_lever:
        components["cantilever"] = sim_cantilever_name(lever)
    return components


@cache
def _shipped_record_ids() -> frozenset[str]:
    """The ids of the installed shipped records (read once: they never change)."""
    return frozenset(CalibrationStore(shipped_dir()).by_id())


def run_store(config: RigConfig, given: Path | None, backend: str) -> CalibrationStore:
    """The store a run or procedure reads (and a procedure writes): see `store_for`."""
    try:
        return store_for(calibration_directory(config, given), simulated=is_simulated(backend))
    except CalibrationError as exc:
        raise UsageError(str(exc)) from None


def select_records(
    config: RigConfig,
    needed: tuple[str, ...],
    *,
    backend: str,
    calibration_dir: Path | None = None,
    accept_calibration: bool = False,
    now: datetime | None = None,
    optional: tuple[str, ...] = (),
    world_overrides: dict | None = None,
) -> CalibrationUse:
    """The records a run uses (see the module's rules); `world_overrides`: the run's
    simulated world (which lever it holds), for `installed_components`."""
    store = run_store(config, calibration_dir, backend)
    now = now or datetime.now(UTC)
    if store.seed is None and not store.directory.is_dir():
        raise UsageError(
            f"no calibration records in {store.directory}: a real rig's records are made by "
            "its procedures; start with `rig calibrate pressure-zero`"
        )
    try:
        installed_now = installed_components(config, backend, world_overrides)
        current = store.current(now=now, components=installed_now)
    except CalibrationError as exc:
        raise UsageError(str(exc)) from None
    use = CalibrationUse({}, str(store.reading_directory))
    hardware = is_hardware(backend)
    max_age_s = config["rig"]["calibration_max_age"]
    # an optional record (one a procedure shows its signals with) is used only if it was
    # made with what is installed: another lever's gain is no part of a new record
    optional = tuple(
        k
        for k in optional
        if k in current and k not in needed and made_with(current[k], installed_now)
    )
    for slot in needed + optional:
        record = current.get(slot)
        kind = slot_kind(slot)
        if record is None:
            what = "in-contact deflection" if slot != kind else kind
            raise UsageError(
                f"no {what} calibration record in {store.reading_directory}: {slot_procedure(slot)}"
            )
        for role in KINDS[kind].components:
            installed = installed_now[role]
            made_with_role = record.components.get(role, "")
            if made_with_role == installed:
                continue
            named_by = (
                "the rig config names"
                if installed == config["components"][role]
                else "the simulated world holds"
            )
            problem = (
                f"{kind} record {record.id} was made with {role} {made_with_role!r}, "
                f"but {named_by} {installed!r}"
            )
            stands_in = not hardware and record.id in _shipped_record_ids()
            if not stands_in and not accept_calibration:
                raise UsageError(
                    f"{problem}: recalibrate (`{KINDS[kind].procedure}`) or pass "
                    "--accept-calibration to use it anyway (recorded in the run file)"
                )
            if accept_calibration:
                use.overrides.append(problem)
            else:
                use.warnings.append(f"{problem} (a shipped record of the simulated rig stands in)")
        age_s = record.age_s(now)
        if age_s > max_age_s:
            use.warnings.append(
                f"{kind} record {record.id} is {age_s / 86400:.0f} days old "
                f"(older than the {max_age_s / 86400:g} days of [rig] calibration_max_age)"
            )
        use.records[kind] = record
    return use
