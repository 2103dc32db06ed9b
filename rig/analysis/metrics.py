"""Per-pass figures of a grating line scan (docs/references.md §2, "Reported response").

`analyse_pass(time_s, stage_x_m, height_m)` takes one pass as recorded: sample times (s),
the stage position (m, the lateral axis) and the tip height from the deflection calibration
(m, upward positive). The height y is levelled on the trench (two-level fit: trench at 0,
tilt removed), the reference delta is the grating with its nominal height placed on the
data (phase and pitch fitted), and then, as in docs/references.md §2:

* peak = max y; bounce = max(y - delta), the largest tip-surface gap;
* max deviation = max |y - delta|;
* time out of contact, fraction, longest flight: from `detect_contact_loss`;
* settling after each edge: from the edge's end until |y - delta| stays within the band
  (5 % of the measured step, at least 3 noise sigmas) up to the next edge.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rig.analysis._checks import finite_samples, oriented
from rig.analysis.contact import ContactLossReport, detect_contact_loss, tip_edges
from rig.analysis.grating_profile import PAPER_GRATING, GratingReference, GratingSpec, fit_reference
from rig.analysis.steps import Pitch, StepHeight, measure_pitch, measure_step_height


@dataclass(frozen=True)
class EdgeSettling:
    kind: str  # in the tip's time order: "rise" or "fall"
    end_s: float  # when the tip passed the end of the edge
    settling_s: float  # NaN if it never settled before the next edge


@dataclass(frozen=True)
class PassAnalysis:
    """All figures of one pass, SI. `as_dict()` gives them in lab units for JSON."""

    n_samples: int
    duration_s: float
    speed_m_per_s: float
    direction: int
    step: StepHeight
    pitch: Pitch
    peak_m: float
    bounce_m: float
    max_deviation_m: float
    settle_band_m: float
    settling: tuple[EdgeSettling, ...]
    contact: ContactLossReport
    reference: GratingReference = field(repr=False)

    @property
    def step_height_m(self) -> float:
        return self.step.height_m

    @property
    def pitch_m(self) -> float:
        return self.pitch.pitch_m

    @property
    def contact_lost(self) -> bool:
        return self.contact.contact_lost

    def _max_settling(self, kind: str) -> float:
        values = [e.settling_s for e in self.settling if e.kind == kind]
        finite = [v for v in values if math.isfinite(v)]
        return max(finite) if finite else float("nan")

    @property
    def settling_after_rise_s(self) -> float:
        """Longest settling after a rise (NaN if none settled or no rise was complete)."""
        return self._max_settling("rise")

    @property
    def settling_after_fall_s(self) -> float:
        return self._max_settling("fall")

    @property
    def unsettled_edges(self) -> int:
        return sum(1 for e in self.settling if not math.isfinite(e.settling_s))

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready figures with unit-suffixed keys; NaN becomes None."""

        def num(value: float, scale: float = 1.0, digits: int = 6) -> float | None:
            return round(value * scale, digits) if math.isfinite(value) else None

        c = self.contact
        return {
            "n_samples": self.n_samples,
            "duration_ms": num(self.duration_s, 1e3),
            "speed_um_per_s": num(self.speed_m_per_s, 1e6, 3),
            "direction": self.direction,
            "step_height_nm": num(self.step.height_m, 1e9, 4),
            "step_height_uncertainty_nm": num(self.step.uncertainty_m, 1e9, 4),
            "pitch_um": num(self.pitch.pitch_m, 1e6, 6),
            "pitch_uncertainty_um": num(self.pitch.uncertainty_m, 1e6, 6),
            "rising_edges": self.pitch.n_edges,
            "peak_nm": num(self.peak_m, 1e9, 3),
            "bounce_nm": num(self.bounce_m, 1e9, 3),
            "max_deviation_nm": num(self.max_deviation_m, 1e9, 3),
            "noise_rms_nm": num(c.noise_rms_m, 1e9, 3),
            "contact_lost": c.contact_lost,
            "contact_loss_intervals": len(c.intervals),
            "contact_loss_after_falls": c.n_after_falls,
            "flight_after_falls": c.flight_after_falls,
            "post_fall_excess_nm": num(c.post_fall_excess_m, 1e9, 3),
            "post_fall_excess_se_nm": num(c.post_fall_excess_se_m, 1e9, 3),
            "time_out_of_contact_us": num(c.time_out_of_contact_s, 1e6, 3),
            "fraction_out_of_contact": num(c.fraction_out_of_contact, 1.0, 6),
            "longest_flight_us": num(c.longest_flight_s, 1e6, 3),
            "contact_threshold_nm": num(c.threshold_m, 1e9, 3),
            "settle_band_nm": num(self.settle_band_m, 1e9, 3),
            "settling_after_rise_us": num(self.settling_after_rise_s, 1e6, 3),
            "settling_after_fall_us": num(self.settling_after_fall_s, 1e6, 3),
            "unsettled_edges": self.unsettled_edges,
            "intervals": [
                {
                    "start_ms": num(i.start_s, 1e3),
                    "end_ms": num(i.end_s, 1e3),
                    "start_um": num(i.start_x_m, 1e6),
                    "end_um": num(i.end_x_m, 1e6),
                    "duration_us": num(i.duration_s, 1e6, 3),
                    "peak_gap_nm": num(i.peak_gap_m, 1e9, 3),
                    "after_edge": i.after_edge,
                }
                for i in c.intervals
            ],
        }


def settling_after_edges(
    time_s: np.ndarray,
    stage_x_m: np.ndarray,
    error_m: np.ndarray,
    reference: GratingReference,
    band_m: float,
) -> tuple[EdgeSettling, ...]:
    """Settling after every edge whose following flat stretch lies wholly in the record.

    `error_m` is y - delta per sample. Settling is from the time the tip passes the edge's
    end to the first sample after which |error| stays within `band_m` until the next edge
    starts; 0 if it never leaves the band, NaN if it is still outside at the next edge.
    """
    t, x, e = (np.asarray(a, dtype=float) for a in (time_s, stage_x_m, error_m))
    direction = oriented(x)
    travel = direction * x
    met = tip_edges(reference, x, direction)
    ends, starts, kinds = met.ends, met.starts, met.kinds
    out = []
    s_min, s_max = float(travel.min()), float(travel.max())
    for k in range(ends.size - 1):
        end, next_start = ends[k], starts[k + 1]
        if end < s_min or next_start > s_max:
            continue
        window = (travel >= end) & (travel < next_start)
        if window.sum() < 2:
            continue
        idx = np.flatnonzero(window)
        t_end = float(np.interp(end, travel, t)) if np.all(np.diff(travel) > 0) else t[idx[0]]
        outside = np.flatnonzero(np.abs(e[idx]) > band_m)
        if outside.size == 0:
            settle = 0.0
        elif outside[-1] == idx.size - 1:
            settle = float("nan")
        else:
            settle = float(t[idx[outside[-1] + 1]] - t_end)
        out.append(
            EdgeSettling(kinds[k], t_end, settle if math.isnan(settle) else max(settle, 0.0))
        )
    return tuple(out)


def analyse_pass(
    time_s: np.ndarray,
    stage_x_m: np.ndarray,
    height_m: np.ndarray,
    *,
    spec: GratingSpec = PAPER_GRATING,
    settle_band_fraction: float = 0.05,
    **contact_options: Any,
) -> PassAnalysis:
    """Every figure of one pass from time (s), stage x (m) and height (m); see module doc.

    `contact_options` go to `detect_contact_loss` (e.g. position_tolerance_m, threshold_m).
    Raises ValueError when the pass is unusable (too short for a pitch, no step, all NaN).
    """
    _, (t, x, z) = finite_samples(
        time_s=time_s, stage_x_m=stage_x_m, height_m=height_m, min_samples=16
    )
    direction = oriented(x)
    step = measure_step_height(x, z)
    pitch = measure_pitch(x, z)
    surface = fit_reference(x, z, spec, pitch_guess_m=pitch.pitch_m)
    contact = detect_contact_loss(t, x, z, reference=surface, spec=spec, **contact_options)
    y = z - (step.trench_offset_m + step.tilt * x)
    # the reference: nominal height, placed where the data put the grating
    delta = GratingReference(
        spec=spec, phase_m=surface.phase_m, pitch_m=surface.pitch_m, height_m=spec.height_m
    )
    error = y - delta.height_at(x)
    band = max(settle_band_fraction * step.height_m, 3.0 * contact.noise_rms_m)
    speed = float(np.polyfit(t - t[0], x, 1)[0])
    return PassAnalysis(
        n_samples=int(z.size),
        duration_s=float(t[-1] - t[0]),
        speed_m_per_s=abs(speed),
        direction=direction,
        step=step,
        pitch=pitch,
        peak_m=float(y.max()),
        bounce_m=float(error.max()),
        max_deviation_m=float(np.abs(error).max()),
        settle_band_m=band,
        settling=settling_after_edges(t, x, error, delta, band),
        contact=contact,
        reference=delta,
    )
