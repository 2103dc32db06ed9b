"""Analysis of grating scans: pure functions on recorded arrays, no devices, no printing.

Inputs are numpy arrays in SI, sample by sample: `time_s` (s), `stage_x_m` (the stage
position, the lateral axis, m) and `height_m` (tip height from the deflection calibration,
m, upward positive); images are 2-D arrays of heights (rows = lines along Y, columns = X).
Unusable input raises ValueError with one sentence. See docs/analysis.md.
"""

from rig.analysis.contact import (
    ContactAgreement,
    ContactLossInterval,
    ContactLossReport,
    compare_with_truth,
    detect_contact_loss,
    threshold_sigmas,
)
from rig.analysis.deflection import (
    ComplianceFit,
    compliance_sensitivity_nm_per_v,
    height_from_deflection_m,
)
from rig.analysis.grating_profile import (
    PAPER_GRATING,
    Edge,
    GratingReference,
    GratingSpec,
    fit_reference,
    unit_profile,
)
from rig.analysis.gwy_export import GwyFileExistsError, export_gwy
from rig.analysis.image import ImageAnalysis, analyse_image, line_to_pixels, pixel_centres_m
from rig.analysis.levelling import Plane, fit_plane, level_lines, level_plane
from rig.analysis.metrics import EdgeSettling, PassAnalysis, analyse_pass, settling_after_edges
from rig.analysis.steps import (
    Pitch,
    StepHeight,
    TwoLevelFit,
    measure_pitch,
    measure_step_height,
    rising_edge_positions,
    two_level_fit,
)

__all__ = [
    "PAPER_GRATING",
    "ComplianceFit",
    "ContactAgreement",
    "ContactLossInterval",
    "ContactLossReport",
    "Edge",
    "EdgeSettling",
    "GratingReference",
    "GratingSpec",
    "GwyFileExistsError",
    "ImageAnalysis",
    "PassAnalysis",
    "Pitch",
    "Plane",
    "StepHeight",
    "TwoLevelFit",
    "analyse_image",
    "analyse_pass",
    "compare_with_truth",
    "compliance_sensitivity_nm_per_v",
    "detect_contact_loss",
    "export_gwy",
    "fit_plane",
    "fit_reference",
    "height_from_deflection_m",
    "level_lines",
    "level_plane",
    "line_to_pixels",
    "measure_pitch",
    "measure_step_height",
    "pixel_centres_m",
    "rising_edge_positions",
    "settling_after_edges",
    "threshold_sigmas",
    "two_level_fit",
    "unit_profile",
]
