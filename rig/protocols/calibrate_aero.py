"""Calibration: the air stream's map, displacement against line pressure (`rig calibrate aero`)."""

from rig.calibrations import procedures
from rig.parameters import ChoiceParameter
from rig.protocols.calibration_protocol import calibration_protocol

NAME = "calibrate-aero"
PROTOCOL = calibration_protocol(
    NAME,
    "calibration: air-stream slope, lift-off and effective-pressure factor (Fig. 7)",
    (
        *procedures.AERO_PARAMETERS,
        ChoiceParameter(
            "cantilever", ("stiff", "soft"), "stiff", "Table 1 lever, for the effective pressure"
        ),
    ),
    procedures.aero,
)
