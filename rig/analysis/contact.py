"""Contact loss from the recorded signal alone, and its check against a simulation's truth.

Inputs: `time_s` (s), `stage_x_m` (stage position, m) and `height_m` (tip height from the
deflection calibration, m, upward positive), sample by sample. Hardware gives nothing
else, so the detector works from these:

1. The surface under the tip is reconstructed by placing the reference grating on the data
   (`fit_reference`: phase, pitch, offset, tilt and height fitted robustly; the edge shape
   is the grating's). A reference may also be passed in when it is known.
2. In contact the tip follows the surface; in flight it is above it. A sample is above the
   surface when its height exceeds the *highest* surface within +-`position_tolerance_m` of
   its stage position (the upper envelope), so that steep edges, where a nm of position
   error is many nm of height, raise no alarm.
3. The gap above that envelope is compared with a threshold set from the noise: sigma from
   the median absolute deviation of the residual on flat parts, times the Gaussian quantile
   at which noise alone raises a false alarm in `false_alarm_probability` of passes of this
   length. Runs start above the threshold and continue while above half of it (hysteresis).

The tip can be out of contact between two samples without any sample showing it: at
200 kS/s and 11.2 mm/s a sample is 56 nm of travel, longer than the 20 nm fall. Only what
the samples show is detected, and `compare_with_truth` checks against the sampled truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.stats import norm

from rig.analysis._checks import finite_samples, oriented, robust_sigma, runs_of_true
from rig.analysis.grating_profile import PAPER_GRATING, GratingReference, GratingSpec, fit_reference
from rig.analysis.steps import measure_pitch

MIN_POSITION_TOLERANCE_M = 1e-9
POST_FALL_WINDOW_MIN_M = 20e-9
CONTINUATION_TRAVEL_M = 5e-9  # averaging length of the gap for the continuation test
MERGE_SAMPLES = 2
POST_FALL_Z = 3.0  # one-sided: pure Gaussian noise exceeds it in 0.13 % of passes


@dataclass(frozen=True)
class ContactLossInterval:
    """One run of samples out of contact. Times and positions are of the first/last sample.

    `after_edge` is the kind of the last grating edge the tip passed before the run, in the
    tip's own time order ("rise": surface went up under the tip, "fall": it went down), with
    `after_edge_m` the travel from that edge's end to the first sample of the run (negative
    when the run starts on the edge itself).
    """

    start_index: int
    stop_index: int  # exclusive
    start_s: float
    end_s: float
    start_x_m: float
    end_x_m: float
    duration_s: float  # n_samples * sample period
    peak_gap_m: float
    after_edge: str
    after_edge_m: float

    @property
    def n_samples(self) -> int:
        return self.stop_index - self.start_index


@dataclass(frozen=True)
class ContactLossReport:
    """What the detector saw in one pass; times in s, lengths in m."""

    intervals: tuple[ContactLossInterval, ...]
    out_of_contact: np.ndarray  # bool per input sample (non-finite samples: False)
    gap_m: np.ndarray  # height above the upper surface envelope per sample (NaN if dropped)
    time_out_of_contact_s: float
    fraction_out_of_contact: float
    longest_flight_s: float
    threshold_m: float
    noise_rms_m: float
    sample_period_s: float
    position_tolerance_m: float
    post_fall_excess_m: float
    post_fall_excess_se_m: float
    post_fall_samples: int
    reference: GratingReference

    @property
    def flight_after_falls(self) -> bool:
        """The tip sits above the trench just after falling edges, pooled over all falls.

        One sample rarely shows a short flight; the mean height above the surface over the
        first `window` of travel after every fall (see `detect_contact_loss`) does, when it
        exceeds POST_FALL_Z standard errors of the noise.
        """
        if not self.post_fall_samples:
            return False
        z = self.post_fall_excess_m / max(self.post_fall_excess_se_m, 1e-30)
        return bool(z > POST_FALL_Z)

    @property
    def contact_lost(self) -> bool:
        return len(self.intervals) > 0 or self.flight_after_falls

    @property
    def n_after_falls(self) -> int:
        return sum(1 for i in self.intervals if i.after_edge == "fall")


def threshold_sigmas(n_samples: int, false_alarm_probability: float) -> float:
    """Gaussian quantile k: n samples of pure noise exceed k sigma with this probability."""
    if not 0.0 < false_alarm_probability < 1.0:
        raise ValueError("the false-alarm probability must lie strictly between 0 and 1")
    per_sample = -math.expm1(math.log1p(-false_alarm_probability) / max(n_samples, 1))
    return max(3.0, float(norm.isf(per_sample)))


@dataclass(frozen=True)
class TipEdges:
    """The reference's edges as the tip meets them: travel s = direction * x, in s order.

    kinds are in the tip's time order ("rise": the surface goes up under the tip).
    """

    starts: np.ndarray
    ends: np.ndarray
    kinds: tuple[str, ...]


def tip_edges(reference: GratingReference, x: np.ndarray, direction: int) -> TipEdges:
    """Every edge of `reference` over the span of x (plus a pitch each side), as met."""
    edges = reference.edges(float(x.min()) - reference.pitch, float(x.max()) + reference.pitch)
    flip = {"rise": "fall", "fall": "rise"}
    if direction > 0:
        starts = [e.x_start_m for e in edges]
        ends = [e.x_end_m for e in edges]
        kinds = [e.kind for e in edges]
    else:
        starts = [-e.x_end_m for e in edges]
        ends = [-e.x_start_m for e in edges]
        kinds = [flip[e.kind] for e in edges]
    order = np.argsort(starts)
    return TipEdges(
        starts=np.asarray(starts, dtype=float)[order],
        ends=np.asarray(ends, dtype=float)[order],
        kinds=tuple(kinds[i] for i in order),
    )


def _flag(
    reference: GratingReference,
    x: np.ndarray,
    z: np.ndarray,
    tolerance: float,
    threshold_m: float | None,
    false_alarm_probability: float,
    min_threshold_m: float,
    step_travel: float,
) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Gap above the upper envelope, out-of-contact flags, noise sigma and threshold."""
    top = reference.upper_envelope_m(x, tolerance)
    bottom = reference.lower_envelope_m(x, tolerance)
    gap = z - top
    flat = (top - bottom) <= 1e-3 * reference.height  # the surface is flat around the sample
    residual = z[flat] - reference.height_at(x[flat])
    if residual.size < 8:
        raise ValueError("too few samples on the flat parts of the grating to estimate the noise")
    sigma = robust_sigma(residual)
    if threshold_m is None:
        threshold = max(threshold_sigmas(z.size, false_alarm_probability) * sigma, min_threshold_m)
    else:
        threshold = float(threshold_m)

    # hysteresis: runs where the gap, averaged over CONTINUATION_TRAVEL_M of travel, stays
    # above half the threshold and that reach the full threshold in some single sample;
    # runs a sample or two apart are one flight
    width = min(max(1, int(round(CONTINUATION_TRAVEL_M / max(step_travel, 1e-15)))), z.size)
    smooth = np.convolve(gap, np.ones(width) / width, mode="same") if width > 1 else gap
    candidate = (smooth > 0.5 * threshold) | (gap > threshold)
    out = np.zeros(z.size, dtype=bool)
    for a, b in runs_of_true(candidate):
        if np.any(gap[a:b] > threshold):
            out[a:b] = True
    for a, b in runs_of_true(~out):
        if 0 < a and b < out.size and b - a <= MERGE_SAMPLES:
            out[a:b] = True
    return gap, out, sigma, threshold


def detect_contact_loss(
    time_s: np.ndarray,
    stage_x_m: np.ndarray,
    height_m: np.ndarray,
    *,
    reference: GratingReference | None = None,
    spec: GratingSpec = PAPER_GRATING,
    position_tolerance_m: float | None = None,
    threshold_m: float | None = None,
    false_alarm_probability: float = 0.01,
    min_threshold_m: float = 0.5e-9,
) -> ContactLossReport:
    """Intervals where the tip was off the surface, from time, stage x and height (s, m, m).

    The reference grating is fitted to the data unless given. `threshold_m` overrides the
    noise-based threshold. See the module doc for the method and its limits.
    """
    n_all = np.asarray(height_m).size
    kept, (t, x, z) = finite_samples(
        time_s=time_s, stage_x_m=stage_x_m, height_m=height_m, min_samples=16
    )
    direction = oriented(x)
    dt = float(np.median(np.diff(t)))
    if not dt > 0:
        raise ValueError("time_s must increase from sample to sample")
    fitted = reference is None
    if reference is None:
        try:
            pitch_guess = measure_pitch(x, z).pitch_m
        except ValueError:
            pitch_guess = spec.pitch_m
        reference = fit_reference(x, z, spec, pitch_guess_m=pitch_guess)
    if position_tolerance_m is None:
        # position noise from second differences (a smooth trajectory has none)
        sigma_x = robust_sigma(np.diff(x, 2)) / math.sqrt(6.0)
        tolerance = max(MIN_POSITION_TOLERANCE_M, 4.0 * sigma_x)
    else:
        tolerance = float(position_tolerance_m)
    # mean travel per sample: a quantised position (a 16-bit monitor signal moves in
    # ~1.5 nm codes, more than a sample's travel at 112 µm/s) has a median step of zero
    step_travel = float(abs(x[-1] - x[0]) / max(x.size - 1, 1))
    flag = (tolerance, threshold_m, false_alarm_probability, min_threshold_m, step_travel)
    gap, out, sigma, threshold = _flag(reference, x, z, *flag)
    if fitted and out.any():
        # the surface is what the tip touches: refit on the in-contact samples and look again
        in_contact = ~_dilate(out, 2)
        reference = fit_reference(x[in_contact], z[in_contact], spec, pitch_guess_m=reference.pitch)
        gap, out, sigma, threshold = _flag(reference, x, z, *flag)
    runs = runs_of_true(out)

    met = tip_edges(reference, x, direction)
    travel = direction * x
    # pooled test: mean height above the surface just after every falling edge
    window = max(step_travel, POST_FALL_WINDOW_MIN_M)
    fall_ends = met.ends[[k == "fall" for k in met.kinds]] if met.kinds else np.empty(0)
    after = np.zeros(z.size, dtype=bool)
    for end in fall_ends:
        after |= (travel >= end + tolerance) & (travel < end + tolerance + window)
    excess = z[after] - reference.height_at(x[after])
    post_n = int(after.sum())
    post_mean = float(np.mean(excess)) if post_n else float("nan")
    post_se = sigma / math.sqrt(post_n) if post_n else float("nan")
    intervals = []
    for a, b in runs:
        s0 = travel[a]
        # the last edge the tip had started over (a flight may begin on the edge itself)
        j = int(np.searchsorted(met.starts, s0, side="right")) - 1
        if j < 0:
            kind, since = "none", float("nan")
        else:
            kind, since = met.kinds[j], float(s0 - met.ends[j])
        intervals.append(
            ContactLossInterval(
                start_index=int(kept[a]),
                stop_index=int(kept[b - 1]) + 1,
                start_s=float(t[a]),
                end_s=float(t[b - 1]),
                start_x_m=float(x[a]),
                end_x_m=float(x[b - 1]),
                duration_s=(b - a) * dt,
                peak_gap_m=float(gap[a:b].max()),
                after_edge=kind,
                after_edge_m=since,
            )
        )
    out_full = np.zeros(n_all, dtype=bool)
    out_full[kept] = out
    gap_full = np.full(n_all, np.nan)
    gap_full[kept] = gap
    n_out = int(out.sum())
    return ContactLossReport(
        intervals=tuple(intervals),
        out_of_contact=out_full,
        gap_m=gap_full,
        time_out_of_contact_s=n_out * dt,
        fraction_out_of_contact=n_out / z.size,
        longest_flight_s=max((i.duration_s for i in intervals), default=0.0),
        threshold_m=threshold,
        noise_rms_m=sigma,
        sample_period_s=dt,
        position_tolerance_m=tolerance,
        post_fall_excess_m=post_mean,
        post_fall_excess_se_m=post_se,
        post_fall_samples=post_n,
        reference=reference,
    )


@dataclass(frozen=True)
class ContactAgreement:
    """Detected out-of-contact samples against the true contact state, sample by sample.

    * `fraction_detected`: of the truly out-of-contact samples, the share flagged (NaN when
      the truth has none);
    * `false_alarm_fraction`: of the flagged samples, the share truly in contact (NaN when
      nothing was flagged);
    * flights are runs of true out-of-contact samples; one counts as detected when a flagged
      sample lies within `tolerance_samples` of it; a false interval is a detected run with
      no true flight within that tolerance.
    """

    n_samples: int
    true_out_samples: int
    detected_out_samples: int
    hit_samples: int
    fraction_detected: float
    false_alarm_fraction: float
    true_flights: int
    flights_detected: int
    detected_intervals: int
    false_intervals: int


def _dilate(mask: np.ndarray, n: int) -> np.ndarray:
    out = mask.copy()
    for k in range(1, n + 1):
        out[k:] |= mask[:-k]
        out[:-k] |= mask[k:]
    return out


def compare_with_truth(
    detected_out: np.ndarray | ContactLossReport,
    true_in_contact: np.ndarray,
    *,
    tolerance_samples: int = 1,
) -> ContactAgreement:
    """Agreement of detected out-of-contact samples with the model's contact state array."""
    detected = np.asarray(
        detected_out.out_of_contact
        if isinstance(detected_out, ContactLossReport)
        else detected_out,
        dtype=bool,
    )
    truth_out = ~np.asarray(true_in_contact, dtype=bool)
    if detected.shape != truth_out.shape or detected.ndim != 1:
        raise ValueError(
            f"detected ({detected.shape}) and true ({truth_out.shape}) contact states must be "
            "1-D arrays of the same length"
        )
    hits = int(np.count_nonzero(detected & truth_out))
    n_true, n_det = int(truth_out.sum()), int(detected.sum())
    near_true = _dilate(truth_out, tolerance_samples)
    near_detected = _dilate(detected, tolerance_samples)
    true_runs = runs_of_true(truth_out)
    detected_runs = runs_of_true(detected)
    return ContactAgreement(
        n_samples=int(detected.size),
        true_out_samples=n_true,
        detected_out_samples=n_det,
        hit_samples=hits,
        fraction_detected=hits / n_true if n_true else float("nan"),
        false_alarm_fraction=(n_det - hits) / n_det if n_det else float("nan"),
        true_flights=len(true_runs),
        flights_detected=sum(1 for a, b in true_runs if near_detected[a:b].any()),
        detected_intervals=len(detected_runs),
        false_intervals=sum(1 for a, b in detected_runs if not near_true[a:b].any()),
    )
