"""What every calibration procedure shares: its measuring run, and the record it leaves.

A calibration is a procedure, not one run: it makes its measuring run through the
engine's one door (`measure`), judges the result, and writes a new record in the store
the run read its own records from. `calibration_protocol` declares such a procedure as a
protocol (shape "calibration"), so the command line (`rig calibrate ...`), the Python API
and the window run it alike; its outcome is the measuring run's, with the new record as
its result. A procedure whose run did not complete stores nothing.

Every procedure judges its own fit before its record may become current (`Check`,
`store_judged_record`): enough points in each regime the fit uses, the residual against
the noise, the relative uncertainty, the physical or datasheet band. A failed judgement
is refused (RunFailed: exit 1, the reasons, the run file kept) or, with `--keep-anyway`,
stored as rejected, which is never current (calibration/standing.py). Either way the
record's [judgement] table says what was checked.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from calibration.records import CalibrationError, CalibrationRecord
from rig.config import RigConfig
from rig.engine.calibration import (
    calibration_directory,
    installed_components,
    run_store,
    select_records,
)
from rig.engine.protocol import Protocol, RunOptions, RunOutcome, RunPlan
from rig.engine.runner import execute, prepare
from rig.errors import RunFailed, UsageError
from rig.parameters import FlagParameter, Parameter, as_given
from rig.runfile.provenance import software_version

Result = tuple[RunOutcome, CalibrationRecord | None]
Procedure = Callable[[RunOptions, RigConfig, dict[str, Any]], Result]

KEEP_ANYWAY = FlagParameter(
    "keep_anyway",
    "store the record even if its fit fails the procedure's checks: as rejected, never "
    "current (the run file is kept either way)",
)
"""Every calibration procedure takes it (`calibration_protocol` adds it)."""


@dataclass(frozen=True)
class Check:
    """One judgement of a procedure on its own result."""

    name: str
    """What is judged: "points", "residual", "uncertainty", "band", ..."""
    passed: bool
    detail: str
    """The figures, as a sentence: '12 steps on the rise (at least 5)'."""
    advisory: bool = False
    """A cross-check: when it fails the procedure warns and records it, but stores."""


def measure(
    protocol: Protocol, values: dict[str, Any], options: RunOptions, config: RigConfig
) -> RunOutcome:
    """The procedure's measuring run, through the engine's one door (steered and watched
    as the procedure is). `values` are parsed values (those of `protocol`'s parameters
    are passed on; the procedure's own, such as keep_anyway, are not)."""
    names = {p.name for p in protocol.parameters}
    mine = {k: v for k, v in values.items() if k in names}
    return execute(prepare(protocol, as_given(protocol.parameters, mine), options, config))


def _backend(options: RunOptions, config: RigConfig) -> str:
    return options.backend or config["rig"]["backend"]


def writable_store(options: RunOptions, config: RigConfig, *, starts_from: tuple[str, ...] = ()):
    """The store the procedure will write to, checked before anything moves; on a real
    rig's empty store, nominal records of `starts_from` are written first."""
    from rig.calibrations.nominal import write_missing

    store = run_store(config, options.calibration_dir, _backend(options, config))
    if store.read_only:
        raise UsageError(f"calibration folder {store.directory} is read-only")
    try:
        write_missing(store, config, starts_from)
    except (CalibrationError, OSError) as exc:
        raise UsageError(f"calibration store {store.directory}: {exc}") from None
    return store


def _records_used(run_path: Path) -> list[str]:
    """The ids of the calibration records the procedure's run used, from its run file."""
    from rig.runfile.reader import RunReader

    with RunReader(run_path) as reader:
        embedded = json.loads(reader.attr("calibration_json", "{}"))
    return sorted(entry["record"]["id"] for entry in embedded.values())


def store_new_record(
    options: RunOptions,
    config: RigConfig,
    kind: str,
    values: dict[str, float],
    outcome: RunOutcome,
    *,
    method: str,
    tables: dict | None = None,
    sensitivity: str = "",
    lever: str | None = None,
    also_built_on: Sequence[str] = (),
    rejected_reason: str = "",
) -> CalibrationRecord:
    """`lever`: the simulated world's lever the run held (the record is labelled with it).
    `also_built_on`: records the procedure used besides its run's (e.g. a thermal record
    for the spring constant). `rejected_reason`: store it as rejected (never current)."""
    directory = calibration_directory(config, options.calibration_dir)
    store = writable_store(options, config)
    built_on = sorted({*_records_used(outcome.path), *also_built_on})
    try:
        record = store.write(
            kind,
            values,
            rig=config["rig"]["name"],
            components=installed_components(
                config, _backend(options, config), {"cantilever": lever} if lever else None
            ),
            method=method,
            sensitivity=sensitivity,
            built_on=built_on,
            source_run=str(Path(outcome.path).resolve()),
            source_run_uid=outcome.run_uid,
            software_version=software_version(),
            tables=tables,
            rejected_reason=rejected_reason,
        )
    except (CalibrationError, OSError) as exc:
        raise RunFailed(f"the calibration ran but its record could not be stored: {exc}") from exc
    if directory is None:
        print(
            f"rig: note: no calibration folder configured; the record went to the working "
            f"store {store.directory}/, which the next run and procedure here read",
            file=sys.stderr,
        )
    return record


def judgement_table(checks: Sequence[Check]) -> dict[str, Any]:
    """The [judgement] table of a record: each check, passed or not, with its figures."""
    return {
        c.name: {"passed": c.passed, "detail": c.detail, "advisory": c.advisory} for c in checks
    }


def store_judged_record(
    options: RunOptions,
    config: RigConfig,
    values: dict[str, Any],
    kind: str,
    record_values: dict[str, float],
    outcome: RunOutcome,
    checks: Sequence[Check],
    **record: Any,
) -> CalibrationRecord:
    """The record if every check passed; else refused (RunFailed, naming every failed
    check and the kept run file) or, with `values["keep_anyway"]`, stored as rejected
    and then refused all the same (the calibration did not give a usable record).
    `record`: `store_new_record`'s keywords (method, tables, sensitivity, lever, ...)."""
    failed = [c for c in checks if not c.passed and not c.advisory]
    tables = {**(record.pop("tables", None) or {}), "judgement": judgement_table(checks)}
    if not failed:
        return store_new_record(
            options, config, kind, record_values, outcome, tables=tables, **record
        )
    reasons = "; ".join(f"{c.name}: {c.detail}" for c in failed)
    if values.get("keep_anyway"):
        kept = store_new_record(
            options, config, kind, record_values, outcome, tables=tables,
            rejected_reason=reasons, **record,
        )  # fmt: skip
        raise RunFailed(
            f"the {kind} calibration failed its checks ({reasons}); stored as rejected "
            f"record {kept.id} ({kept.path}), which is never current; run file kept: "
            f"{outcome.path}"
        )
    raise RunFailed(
        f"no {kind} record stored: the calibration failed its checks ({reasons}); the run "
        f"file is kept: {outcome.path} (--keep-anyway stores the record as rejected)"
    )


def relative_uncertainty_check(
    name: str, value: float, expanded_uncertainty: float, limit: float
) -> Check:
    """The expanded relative uncertainty of one value against the procedure's limit."""
    relative = abs(expanded_uncertainty / value) if value else float("inf")
    return Check(
        "uncertainty",
        relative <= limit,
        f"{name} {value:.6g} ± {expanded_uncertainty:.3g} (k = 3) is {relative * 100:.3g}% "
        f"(at most {limit * 100:.3g}%)",
    )


def band_check(kind: str, record_values: dict[str, float]) -> Check:
    """The values against their plausible bands (calibration/bands.py): a record outside
    them could not be read back, so it is judged here, before it is written."""
    from calibration.bands import out_of_band

    problem = out_of_band(kind, record_values)
    return Check("band", problem is None, problem or "every value inside its band")


def current_records(
    options: RunOptions, config: RigConfig, kinds: tuple[str, ...], *, lever: str | None = None
) -> dict[str, CalibrationRecord]:
    """The records a new one builds on (their values are carried over or combined)."""
    return select_records(
        config,
        kinds,
        backend=_backend(options, config),
        calibration_dir=options.calibration_dir,
        accept_calibration=True,
        world_overrides={"cantilever": lever} if lever else None,
    ).records


def _with_record(result: Result) -> RunOutcome:
    """The measuring run's outcome, its result the new record (None: none stored)."""
    import dataclasses

    outcome, record = result
    if record is None:
        return dataclasses.replace(outcome, result=None)
    return dataclasses.replace(
        outcome,
        result={
            "record_id": record.record.get("id", ""),
            "record_path": str(record.path),
            "kind": record.record.get("kind", ""),
            "record": record.record,
            "values": dict(record.values),
            "text": record.text,
        },
    )


def record_summary(result: Any) -> str:
    """The new record as it was written (its TOML), for people."""
    if not isinstance(result, dict) or "record_path" not in result:
        return ""
    return result["text"].rstrip("\n")


def record_json(result: Any) -> dict[str, Any]:
    if not isinstance(result, dict) or "record_path" not in result:
        return {}
    return {"record": result["record"], "values": result["values"], "path": result["record_path"]}


def calibration_protocol(
    name: str,
    title: str,
    parameters: Sequence[Parameter],
    procedure: Procedure,
    planned_duration_s: Callable[[dict[str, Any]], float] = lambda values: 0.0,
    figure: Callable[[Path], Any] | None = None,
    check: Callable[[RigConfig, dict[str, Any], RunOptions], None] | None = None,
) -> Protocol:
    """A calibration procedure declared as a protocol; `figure` draws its run's file.
    `check` refuses a procedure that cannot work (UsageError) before anything opens."""

    def prepare_procedure(config, values: dict[str, Any], options: RunOptions) -> RunPlan:
        if check is not None:
            check(config, values, options)
        return RunPlan(
            None,
            None,
            {"step_count": 0, "planned_duration_s": planned_duration_s(values)},
            procedure=lambda: _with_record(procedure(options, config, values)),
        )

    return Protocol(
        name,
        title,
        (*parameters, KEEP_ANYWAY),
        prepare_procedure,
        summary=record_summary,
        shape="calibration",
        figure=figure,
        json_result=record_json,
    )
