"""The operating envelope: critical scan speed against air pressure, per lever and preset.

    from rig.envelope import StudySpec, RunSettings, run_envelope, find_critical_speed

Modules, one job each: model_run (one run, a pure task), search (bracketing + bisection),
spec (the study's parameters), study (the scheduler loop), executors (serial / dask),
store and nexus (the study file), analysis (v_c, speed-up, window), claims (the paper beside
it), figure (the PNG), lookup (`rig scan --speed max`), runner (all of it as one call).
"""

from rig.envelope.model_run import ModelTask, RunFigures, RunSettings, run_model
from rig.envelope.runner import EnvelopeOutcome, run_envelope
from rig.envelope.search import CriticalSpeed, CriticalSpeedSearch, find_critical_speed
from rig.envelope.spec import Case, StudySpec

__all__ = [
    "Case",
    "CriticalSpeed",
    "CriticalSpeedSearch",
    "EnvelopeOutcome",
    "ModelTask",
    "RunFigures",
    "RunSettings",
    "StudySpec",
    "find_critical_speed",
    "run_envelope",
    "run_model",
]
