"""Calibration: nm per pickup volt in contact, from a force curve (`rig calibrate deflection`)."""

from rig.calibrations import procedures
from rig.protocols.calibration_protocol import calibration_protocol

NAME = "calibrate-deflection"
PROTOCOL = calibration_protocol(
    NAME,
    "calibration: in-contact deflection sensitivity from a force curve on glass",
    procedures.DEFLECTION_PARAMETERS,
    procedures.deflection,
    lambda values: 2 * values["indent"] / values["speed"],
)
