"""Calibration: the pressure sensor's zero with the pump off (`rig calibrate pressure-zero`)."""

from rig.calibrations import procedures
from rig.protocols.calibration_protocol import calibration_protocol

NAME = "calibrate-pressure-zero"
PROTOCOL = calibration_protocol(
    NAME,
    "calibration: pressure sensor zero, pump off, line vented",
    (procedures.DURATION,),
    procedures.pressure_zero,
    lambda values: values["duration"],
)
