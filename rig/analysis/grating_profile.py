"""The calibration grating as seen through the tip: the analysis reference profile.

Per period (docs/references.md §2, "Excitation"), starting in the middle of the trench: flat at 0
for half the trench, a rise over `rise_run_m` of travel to `height_m`, a plateau of
`plateau_m`, a fall over `fall_run_m` of travel back to 0, flat for the other half of the
trench. The simulated world has its own sample model; this one is the *analysis reference*,
parameterised the same way, and placed on recorded data by `fit_reference` (phase, pitch,
offset, tilt and optionally height fitted, the edge shape kept).

All lengths in metres; x is the lateral (fast-axis) stage position.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import least_squares

from rig.analysis._checks import finite_samples, robust_sigma


@dataclass(frozen=True)
class GratingSpec:
    """Geometry of one grating period (defaults: the paper's grating, docs/references.md §2)."""

    pitch_m: float = 2000e-9
    height_m: float = 240e-9
    rise_run_m: float = 170e-9
    plateau_m: float = 1000e-9
    fall_run_m: float = 20e-9

    def __post_init__(self) -> None:
        if not (self.pitch_m > 0 and self.height_m > 0):
            raise ValueError("a grating needs a positive pitch and step height")
        if min(self.rise_run_m, self.plateau_m, self.fall_run_m) < 0 or self.trench_m <= 0:
            raise ValueError(
                "the rise, plateau and fall of a grating period must be non-negative and "
                "leave a trench within the pitch"
            )

    @property
    def trench_m(self) -> float:
        return self.pitch_m - self.rise_run_m - self.plateau_m - self.fall_run_m

    def period_knots_m(self) -> tuple[np.ndarray, np.ndarray]:
        """Knot positions (from mid-trench, 0..pitch) and unit heights (0..1) of one period."""
        half = 0.5 * self.trench_m
        x = np.cumsum([0.0, half, self.rise_run_m, self.plateau_m, self.fall_run_m, half])
        return x, np.array([0.0, 0.0, 1.0, 1.0, 0.0, 0.0])


PAPER_GRATING = GratingSpec()


def unit_profile(x_m: np.ndarray, spec: GratingSpec, phase_m: float, pitch_m: float) -> np.ndarray:
    """Profile shape (0 in the trench, 1 on the plateau) at x; a period starts at phase_m."""
    knots_x, knots_z = spec.period_knots_m()
    knots_x = knots_x * (pitch_m / spec.pitch_m)
    u = np.mod(np.asarray(x_m, dtype=float) - phase_m, pitch_m)
    return np.interp(u, knots_x, knots_z)


@dataclass(frozen=True)
class Edge:
    """One edge of the reference between x_start_m < x_end_m; kind is along +x."""

    kind: str  # "rise" (surface goes up towards +x) or "fall"
    x_start_m: float
    x_end_m: float


@dataclass(frozen=True)
class GratingReference:
    """The grating placed on a record: z(x) = offset + tilt*x + height*shape(x - phase).

    `phase_m` is the x where a period starts (middle of a trench); `pitch_m` and `height_m`
    may differ from the spec's nominal values when fitted; the edge runs scale with the pitch.
    """

    spec: GratingSpec = PAPER_GRATING
    phase_m: float = 0.0
    offset_m: float = 0.0
    tilt: float = 0.0
    pitch_m: float | None = None
    height_m: float | None = None

    @property
    def pitch(self) -> float:
        return self.spec.pitch_m if self.pitch_m is None else float(self.pitch_m)

    @property
    def height(self) -> float:
        return self.spec.height_m if self.height_m is None else float(self.height_m)

    def height_at(self, x_m: np.ndarray | float) -> np.ndarray:
        """Surface height (m) at the lateral positions x_m (m)."""
        x = np.asarray(x_m, dtype=float)
        shape = unit_profile(x, self.spec, self.phase_m, self.pitch)
        return self.offset_m + self.tilt * x + self.height * shape

    def levelled(self) -> GratingReference:
        """The same grating with no offset and no tilt (trench at 0)."""
        return replace(self, offset_m=0.0, tilt=0.0)

    def _plateau_knots_near(self, x: np.ndarray, tolerance_m: float) -> np.ndarray:
        """True where a plateau corner (a maximum of the shape) lies within x +- tolerance."""
        knots_x, _ = self.spec.period_knots_m()
        scale = self.pitch / self.spec.pitch_m
        near = np.zeros(x.shape, dtype=bool)
        for corner in (knots_x[2] * scale, knots_x[3] * scale):
            u = np.mod(x - self.phase_m - corner + 0.5 * self.pitch, self.pitch) - 0.5 * self.pitch
            near |= np.abs(u) <= tolerance_m
        return near

    def _trench_knots_near(self, x: np.ndarray, tolerance_m: float) -> np.ndarray:
        knots_x, _ = self.spec.period_knots_m()
        scale = self.pitch / self.spec.pitch_m
        near = np.zeros(x.shape, dtype=bool)
        for corner in (knots_x[1] * scale, knots_x[4] * scale):
            u = np.mod(x - self.phase_m - corner + 0.5 * self.pitch, self.pitch) - 0.5 * self.pitch
            near |= np.abs(u) <= tolerance_m
        return near

    def upper_envelope_m(self, x_m: np.ndarray, tolerance_m: float) -> np.ndarray:
        """Highest surface within x +- tolerance (exact for the piecewise-linear profile)."""
        x = np.asarray(x_m, dtype=float)
        top = np.maximum(self.height_at(x - tolerance_m), self.height_at(x + tolerance_m))
        near = self._plateau_knots_near(x, tolerance_m)
        plateau = self.offset_m + self.tilt * x + self.height
        return np.where(near, np.maximum(top, plateau), top)

    def lower_envelope_m(self, x_m: np.ndarray, tolerance_m: float) -> np.ndarray:
        """Lowest surface within x +- tolerance."""
        x = np.asarray(x_m, dtype=float)
        bottom = np.minimum(self.height_at(x - tolerance_m), self.height_at(x + tolerance_m))
        near = self._trench_knots_near(x, tolerance_m)
        trench = self.offset_m + self.tilt * x
        return np.where(near, np.minimum(bottom, trench), bottom)

    def edges(self, x_min_m: float, x_max_m: float) -> list[Edge]:
        """Every rise and fall that lies wholly within [x_min_m, x_max_m], in +x order."""
        knots_x, _ = self.spec.period_knots_m()
        scale = self.pitch / self.spec.pitch_m
        first = math.floor((x_min_m - self.phase_m) / self.pitch) - 1
        last = math.ceil((x_max_m - self.phase_m) / self.pitch) + 1
        out: list[Edge] = []
        for n in range(first, last + 1):
            base = self.phase_m + n * self.pitch
            for kind, a, b in (("rise", 1, 2), ("fall", 3, 4)):
                start, end = base + knots_x[a] * scale, base + knots_x[b] * scale
                if start >= x_min_m and end <= x_max_m:
                    out.append(Edge(kind, float(start), float(end)))
        return out


def _grid_phase(
    x: np.ndarray, z: np.ndarray, spec: GratingSpec, pitch: float, fit_height: bool, height: float
) -> float:
    """Coarse phase: least squares over a grid of phases, offset/tilt/height solved linearly."""
    step = max(1, x.size // 4000)
    xs, zs = x[::step], z[::step]
    xc = xs - xs.mean()
    best_phase, best_cost = 0.0, math.inf
    for phase in np.linspace(0.0, pitch, 200, endpoint=False):
        shape = unit_profile(xs, spec, phase, pitch)
        if fit_height:
            design = np.column_stack([np.ones_like(xs), xc, shape])
            target = zs
        else:
            design = np.column_stack([np.ones_like(xs), xc])
            target = zs - height * shape
        coef, *_ = np.linalg.lstsq(design, target, rcond=None)
        residual = target - design @ coef
        cost = float(np.sum(np.abs(residual)))  # L1: flights and spikes weigh little
        if cost < best_cost:
            best_phase, best_cost = float(phase), cost
    return best_phase


def fit_reference(
    stage_x_m: np.ndarray,
    height_m: np.ndarray,
    spec: GratingSpec = PAPER_GRATING,
    *,
    pitch_guess_m: float | None = None,
    fit_pitch: bool = True,
    fit_height: bool = True,
    robust_scale_m: float | None = None,
) -> GratingReference:
    """Place the reference grating on a recorded line (x = stage position, z = height, m).

    Fits phase, offset and tilt, and the pitch and the height unless told not to, by robust
    least squares (soft-L1 loss with a scale of a few noise sigmas, so contact-loss excursions
    and spikes hardly pull the fit). The edge shape (rise, plateau, fall runs) is the spec's,
    scaled with the pitch. Non-finite samples are ignored.
    """
    _, (x, z) = finite_samples(stage_x_m=stage_x_m, height_m=height_m, min_samples=16)
    if np.ptp(x) < spec.pitch_m:
        raise ValueError(
            f"the line spans {np.ptp(x) * 1e6:.3g} µm of travel; placing the grating "
            f"reference needs at least one pitch ({spec.pitch_m * 1e6:.3g} µm)"
        )
    pitch0 = spec.pitch_m if pitch_guess_m is None else float(pitch_guess_m)
    height0 = spec.height_m
    noise = robust_sigma(np.diff(z)) / math.sqrt(2.0)
    scale = robust_scale_m if robust_scale_m is not None else max(3.0 * noise, 1e-3 * height0)
    phase0 = _grid_phase(x, z, spec, pitch0, fit_height, height0)
    x_mid = float(x.mean())
    nm = 1e-9

    # Parameters in well-scaled units: phase and offset in nm, tilt in nm/um, pitch change
    # in parts per thousand, height change in per cent. The phase is referred to the middle
    # of the record so that pitch and phase decouple.
    def unpack(p: np.ndarray) -> tuple[float, float, float, float, float]:
        phase, offset, tilt = p[0] * nm, p[1] * nm, p[2] * 1e-3
        i = 3
        pitch = pitch0
        if fit_pitch:
            pitch, i = pitch0 * (1.0 + p[i] * 1e-3), i + 1
        height = height0 * (1.0 + p[i] * 1e-2) if fit_height else height0
        return phase, offset, tilt, pitch, height

    def residual(p: np.ndarray) -> np.ndarray:
        phase, offset, tilt, pitch, height = unpack(p)
        model = offset + tilt * (x - x_mid) + height * unit_profile(x - x_mid, spec, phase, pitch)
        return (model - z) / nm

    phase_mid = float(np.mod(phase0 - x_mid, pitch0))
    shape0 = unit_profile(x, spec, phase0, pitch0)
    coef, *_ = np.linalg.lstsq(
        np.column_stack([np.ones_like(x), x - x_mid]), z - height0 * shape0, rcond=None
    )
    start = [phase_mid / nm, float(coef[0]) / nm, float(coef[1]) * 1e3]
    start += [0.0] * (int(fit_pitch) + int(fit_height))
    result = least_squares(
        residual, np.array(start), loss="soft_l1", f_scale=scale / nm, diff_step=1e-6,
        max_nfev=400,
    )  # fmt: skip
    phase, offset, tilt, pitch, height = unpack(result.x)
    # back to the x origin of the record: z = offset' + tilt*x + height*shape(x - phase')
    return GratingReference(
        spec=spec,
        phase_m=float(np.mod(phase + x_mid, pitch)),
        offset_m=float(offset - tilt * x_mid),
        tilt=float(tilt),
        pitch_m=float(pitch),
        height_m=float(height),
    )
