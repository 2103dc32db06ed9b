"""Calibration: the stage's X coefficient from a grating's pitch (`rig calibrate stage`)."""

from rig.calibrations import procedures
from rig.protocols.calibration_protocol import calibration_protocol

NAME = "calibrate-stage"
PROTOCOL = calibration_protocol(
    NAME,
    "calibration: stage X coefficient from a certified grating pitch",
    procedures.STAGE_PARAMETERS,
    procedures.stage,
    lambda values: values["length"] / values["speed"],
)
