"""What the four calibration protocols share: a procedure run whole, record included.

A calibration is more than one run body: its run, then the record the result leaves in
the calibration store (rig/calibrations/procedures.py, which the command line uses too).
The protocol hands the engine that whole procedure to run (`Prepared.run`); the run it
makes is steered and watched like any other (pause, stop, events). The outcome's result
says where the new record went.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import Any

from rig.engine.protocol import Prepared, Protocol, RunOptions
from rig.parameters import Parameter


def _with_record(result) -> Any:
    outcome, record = result
    if record is None:
        return outcome
    return dataclasses.replace(
        outcome,
        result={
            "record_id": record.record.get("id", ""),
            "record_path": str(record.path),
            "kind": record.record.get("kind", ""),
            "values": dict(record.values),
        },
    )


def _summary(result: Any) -> str:
    if not isinstance(result, dict) or "record_path" not in result:
        return ""
    values = ", ".join(
        f"{k} = {v:.6g}" if isinstance(v, float) else f"{k} = {v}"
        for k, v in result["values"].items()
    )
    head = f"new {result['kind']} record {result['record_id']}: {values}"
    return f"{head}\nrecord: {result['record_path']}"


def calibration_protocol(
    name: str,
    title: str,
    parameters: Sequence[Parameter],
    procedure: Callable[..., Any],
    planned_duration_s: Callable[[dict[str, Any]], float] = lambda values: 0.0,
) -> Protocol:
    def prepare(config, values: dict[str, Any], options: RunOptions) -> Prepared:
        return Prepared(
            None,
            None,
            {"step_count": 0, "planned_duration_s": planned_duration_s(values)},
            run=lambda: _with_record(procedure(options, config, values)),
        )

    return Protocol(name, title, tuple(parameters), prepare, _summary)
