"""The Nano-M350 stage through Madlib: import from here.

Modules: library (finding, loading, C prototypes), errors (return codes -> exceptions),
waveform (line-scan planning, no I/O), stage (MadlibStage).
"""

from drivers.madlib.errors import (
    ERROR_CLASSES,
    InvalidAxisError,
    InvalidDriverError,
    InvalidHandleError,
    InvalidSequenceError,
    MadlibArgumentError,
    MadlibDeviceError,
    MadlibError,
    MadlibGeneralError,
    MadlibUsageError,
    StageNotAttachedError,
    StageNotReadyError,
    error_for_code,
)
from drivers.madlib.library import (
    PROTOTYPES,
    ProductInformation,
    declare_prototypes,
    find_madlib,
    load_madlib,
)
from drivers.madlib.stage import DEFAULT_AXES, MadlibStage
from drivers.madlib.waveform import (
    LOAD_PERIOD_MAX_MS,
    LOAD_PERIOD_MIN_MS,
    MAX_WAVEFORM_POINTS,
    MIN_LINE_POINTS,
    READ_PERIODS_MS,
    plan_line_scan,
)

__all__ = [
    "DEFAULT_AXES",
    "ERROR_CLASSES",
    "LOAD_PERIOD_MAX_MS",
    "LOAD_PERIOD_MIN_MS",
    "MAX_WAVEFORM_POINTS",
    "MIN_LINE_POINTS",
    "PROTOTYPES",
    "READ_PERIODS_MS",
    "InvalidAxisError",
    "InvalidDriverError",
    "InvalidHandleError",
    "InvalidSequenceError",
    "MadlibArgumentError",
    "MadlibDeviceError",
    "MadlibError",
    "MadlibGeneralError",
    "MadlibStage",
    "MadlibUsageError",
    "ProductInformation",
    "StageNotAttachedError",
    "StageNotReadyError",
    "declare_prototypes",
    "error_for_code",
    "find_madlib",
    "load_madlib",
    "plan_line_scan",
]
