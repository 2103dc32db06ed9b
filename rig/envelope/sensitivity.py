"""The global sensitivity study: the quantities the paper leaves open, their ranges, the
samples (SALib's Sobol' design) and, from the critical speeds found for each sample, the
Sobol' indices and the band of v_c(P) and speed-up.

Each sample is one lever with five quantities set (docs/envelope.md gives the reasons for
the ranges):

    alpha_s               9e-8 .. 9e-4 s, log-uniform      (B = alpha C)
    k0 / K_tip            0.1 .. 30, log-uniform            (contact stiffness)
    stiffness form        "A12" as printed or "beam", 1:1
    F2 factor             0.1 .. 10 x (Table 1 k x 10 nm), log-uniform
    air force scale       1 .. FIG7_FORCE_SCALE x (p A_air), log-uniform

The rest is the Table 1 lever (geometry, masses). One sample's critical speeds at every
studied pressure, by every criterion, are one task (rig/envelope/jobs.py): about a hundred
model runs, a few seconds. Outputs analysed per lever and criterion: log10 v_c(0 Pa) and
log10 of the largest speed-up over the studied pressures; a v_c below the speed range is
taken one ladder step below it, one at the top as the top (censored), so every sample
counts. The band is the 5th, 50th and 95th percentile over the samples, per pressure.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from rig.envelope.model_run import Overrides, RunSettings, overrides_of, overrides_tag
from rig.envelope.search import AT_LEAST, BELOW_RANGE
from sim_backends.cantilever import CantileverParameters, free_tip_stiffness_n_per_m
from sim_backends.cantilever.parameters import TABLE_1

FIG7_DISPLACEMENT_M = 4e-6  # Fig. 7: the stiff lever's displacement at 12 kPa, before lift-off
PAPER_TOP_PRESSURE_PA = 60.0  # the highest pressure of the paper's scans (Figs. 9-10)


def fig7_force_scale() -> float:
    """The air force that Fig. 7 implies, at the paper's 60 Pa, over eq. 4 at face value:
    40 N/m x 4 um = 160 uN against 60 Pa x 33 x 117 um^2 = 0.23 uN (about 690)."""
    row = TABLE_1["stiff"]
    face_value_n = PAPER_TOP_PRESSURE_PA * row.width_m * min(row.length_m, row.duct_diameter_m)
    return row.spring_constant_n_per_m * FIG7_DISPLACEMENT_M / face_value_n


@dataclass(frozen=True)
class Quantity:
    """One open quantity of the model and its range in the study."""

    name: str
    low: float
    high: float
    scale: str  # "log" (log-uniform) or "choice"
    unit: str
    choices: tuple[str, ...] = ()

    def value(self, u: float):
        """The quantity at the unit-interval coordinate `u` of a sample."""
        if self.scale == "choice":
            return self.choices[min(int(u * len(self.choices)), len(self.choices) - 1)]
        lo, hi = math.log10(self.low), math.log10(self.high)
        return 10.0 ** (lo + u * (hi - lo))

    def as_dict(self) -> dict:
        return {
            "name": self.name, "low": self.low, "high": self.high, "scale": self.scale,
            "unit": self.unit, "choices": list(self.choices),
        }  # fmt: skip


QUANTITIES: tuple[Quantity, ...] = (
    Quantity("alpha_s", 9e-8, 9e-4, "log", "s"),
    Quantity("contact_stiffness_over_tip_stiffness", 0.1, 30.0, "log", ""),
    Quantity("stiffness_form", 0.0, 1.0, "choice", "", ("A12", "beam")),
    Quantity("clamping_force_factor", 0.1, 10.0, "log", "x Table 1 k x 10 nm"),
    Quantity("air_force_scale", 1.0, round(fig7_force_scale(), 1), "log", "x p A_air"),
)

PERCENTILES = (5.0, 50.0, 95.0)
DEFAULT_SAMPLES = 8


DESIGN = "saltelli-from-two-scrambled-sobol-sets-b-shuffled"


@dataclass(frozen=True)
class SensitivitySpec:
    """A Saltelli design for SALib's Sobol' indices: `samples` (N, a power of two) base
    samples, N (D + 2) points."""

    samples: int = DEFAULT_SAMPLES
    seed: int = 0

    def __post_init__(self) -> None:
        if self.samples < 2 or self.samples & (self.samples - 1):
            raise ValueError(
                f"--samples must be a power of two (a Sobol' sequence), got {self.samples}"
            )

    def problem(self) -> dict:
        return {
            "num_vars": len(QUANTITIES),
            "names": [q.name for q in QUANTITIES],
            "bounds": [[0.0, 1.0]] * len(QUANTITIES),
        }

    def unit_points(self) -> np.ndarray:
        """The design in the unit cube, (N (D + 2), D): the same for every lever.

        Per base sample j the rows A_j, AB_j1 .. AB_jD, B_j (AB_ji: A_j with quantity i from
        B_j), the order SALib.analyze.sobol reads. A and B are two independently scrambled
        Sobol' sets of D dimensions (scipy.stats.qmc), B's points in a random order. SALib's own
        sampler takes A and B from the dimensions 1..D and D+1..2D of one 2D-dimensional
        sequence, and for N < 64 those are correlated point by point (0.85 and -0.76 for the
        first two quantities at N = 16); so are two scrambled sets taken in their own order
        (+-0.75 at any N: the j-th points of a Sobol' sequence alternate between the halves
        alike). The estimator then sees a change of alpha as a small one, and its total index
        as small. Shuffling B makes the pairs independent; each set stays a Sobol' set.
        """
        from scipy.stats import qmc

        d = len(QUANTITIES)
        a = qmc.Sobol(d=d, scramble=True, seed=self.seed).random(self.samples)
        b = qmc.Sobol(d=d, scramble=True, seed=self.seed + 1).random(self.samples)
        b = b[np.random.default_rng(self.seed + 2).permutation(self.samples)]
        rows = []
        for a_j, b_j in zip(a, b, strict=True):
            rows.append(a_j)
            for i in range(d):
                ab = a_j.copy()
                ab[i] = b_j[i]
                rows.append(ab)
            rows.append(b_j)
        return np.array(rows)

    def as_dict(self) -> dict:
        return {
            "samples": self.samples,
            "seed": self.seed,
            "method": "Sobol' indices (SALib), first-order and total, no second order",
            "design": DESIGN,
            "quantities": [q.as_dict() for q in QUANTITIES],
        }

    @classmethod
    def from_dict(cls, data: dict) -> SensitivitySpec:
        if data.get("design") != DESIGN:
            raise ValueError(
                f"the sensitivity design {data.get('design')!r} is not this version's {DESIGN!r}"
            )
        return cls(samples=int(data["samples"]), seed=int(data["seed"]))


def sample_changes(cantilever: str, u: np.ndarray) -> dict:
    """The CantileverParameters changes of one sample of the Table 1 lever."""
    values = {q.name: q.value(float(x)) for q, x in zip(QUANTITIES, u, strict=True)}
    paper = CantileverParameters.preset(cantilever, "paper")
    formed = paper.with_changes(stiffness_form=values["stiffness_form"])
    k_tip = free_tip_stiffness_n_per_m(formed)
    return {
        "preset_name": "sample",
        "alpha_s": values["alpha_s"],
        "stiffness_form": values["stiffness_form"],
        "contact_stiffness_n_per_m": values["contact_stiffness_over_tip_stiffness"] * k_tip,
        "clamping_force_n": values["clamping_force_factor"] * paper.clamping_force_n,
        "air_area_m2": values["air_force_scale"] * paper.air_area_m2,
    }


@dataclass(frozen=True)
class SensitivityTask:
    """One sample of one lever: its critical speeds at every pressure, by every criterion."""

    cantilever: str
    index: int
    overrides: Overrides
    pressures_pa: tuple[float, ...]
    ladder_m_per_s: tuple[float, ...]
    relative_width: float
    settings: RunSettings
    criteria: tuple[str, ...]

    @property
    def key(self) -> str:
        """Its name: the sample's quantities are part of it (a stored result of another
        design is never taken for this one)."""
        return f"sensitivity-{self.cantilever}-{self.index:05d}-{overrides_tag(self.overrides)}"


@dataclass(frozen=True)
class SensitivityResult:
    """speeds[criterion][i], statuses[criterion][i]: v_c (m/s, NaN below range) at pressure i."""

    key: str
    cantilever: str
    index: int
    speeds: dict[str, tuple[float, ...]]
    statuses: dict[str, tuple[str, ...]]
    model_runs: int

    def as_dict(self) -> dict:
        return {
            "key": self.key,
            "cantilever": self.cantilever,
            "index": self.index,
            "speeds": {
                k: [None if math.isnan(v) else v for v in vs] for k, vs in self.speeds.items()
            },
            "statuses": {k: list(v) for k, v in self.statuses.items()},
            "model_runs": self.model_runs,
        }

    @classmethod
    def from_dict(cls, data: dict) -> SensitivityResult:
        return cls(
            key=data["key"],
            cantilever=data["cantilever"],
            index=int(data["index"]),
            speeds={
                k: tuple(float("nan") if v is None else float(v) for v in vs)
                for k, vs in data["speeds"].items()
            },
            statuses={k: tuple(v) for k, v in data["statuses"].items()},
            model_runs=int(data["model_runs"]),
        )


def tasks_for(spec) -> list[SensitivityTask]:
    """Every sample of every lever of the study (`spec`: a StudySpec with `sensitivity`)."""
    points = spec.sensitivity.unit_points()
    ladder = tuple(float(v) for v in spec.ladder_m_per_s())
    pressures = tuple(float(p) for p in sorted(spec.pressures_pa))
    return [
        SensitivityTask(
            cantilever,
            i,
            overrides_of(sample_changes(cantilever, u)),
            pressures,
            ladder,
            spec.relative_width,
            spec.settings,
            spec.criteria,
        )  # fmt: skip
        for cantilever in spec.cantilevers
        for i, u in enumerate(points)
    ]


def _censored(speeds: np.ndarray, statuses: list[str], ladder: np.ndarray) -> np.ndarray:
    """v_c with the search's bounds: below range one ladder step below, at least the top."""
    step = float(ladder[1] / ladder[0])
    out = np.array(speeds, dtype=float)
    for i, status in enumerate(statuses):
        if status == BELOW_RANGE:
            out[i] = ladder[0] / step
        elif status == AT_LEAST:
            out[i] = ladder[-1]
    return out


def _indices(spec: SensitivitySpec, y: np.ndarray) -> dict:
    from SALib.analyze import sobol

    names = [q.name for q in QUANTITIES]
    if not np.all(np.isfinite(y)) or float(np.var(y)) == 0.0:
        return {"S1": None, "S1_conf": None, "ST": None, "ST_conf": None, "ranking": []}
    # the bootstrap of the confidence intervals is seeded too (SALib takes seed 0 for none);
    # its warning about constant subsets is the censored samples' doing, and said in the docs
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        found = sobol.analyze(
            spec.problem(), y, calc_second_order=False, num_resamples=100, seed=spec.seed + 1
        )

    def named(key: str) -> dict:
        return {n: _finite(v) for n, v in zip(names, found[key], strict=True)}

    st = named("ST")
    ranking = sorted(names, key=lambda n: -(st[n] if st[n] is not None else -1.0))
    return {
        "S1": named("S1"), "S1_conf": named("S1_conf"), "ST": st,
        "ST_conf": named("ST_conf"), "ranking": ranking,
    }  # fmt: skip


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def analyse(study_spec, results: list[SensitivityResult]) -> list[dict]:
    """Per lever: per criterion, the band of v_c(P) and speed-up and the Sobol' indices."""
    spec = study_spec.sensitivity
    ladder = study_spec.ladder_m_per_s()
    pressures = np.array(sorted(study_spec.pressures_pa), dtype=float)
    zero = int(np.argmin(np.abs(pressures)))
    out = []
    for cantilever in study_spec.cantilevers:
        rows = sorted((r for r in results if r.cantilever == cantilever), key=lambda r: r.index)
        lever = {
            "cantilever": cantilever,
            "base": "Table 1 lever",
            "samples": spec.samples,
            "points": len(rows),
            "model_runs": sum(r.model_runs for r in rows),
            "pressure_pa": pressures.tolist(),
            "speed_range_m_per_s": [float(ladder[0]), float(ladder[-1])],
            "ladder_step": float(ladder[1] / ladder[0]),
            "criteria": {},
        }
        for criterion in study_spec.criteria:
            v = np.array([_censored(r.speeds[criterion], r.statuses[criterion], ladder)
                          for r in rows])  # fmt: skip
            below = np.array([[s == BELOW_RANGE for s in r.statuses[criterion]] for r in rows])
            speedup = v / v[:, [zero]]
            band = {
                f"critical_speed_p{p:g}_m_per_s": np.percentile(v, p, axis=0).tolist()
                for p in PERCENTILES
            }
            band |= {
                f"speedup_p{p:g}": np.percentile(speedup, p, axis=0).tolist() for p in PERCENTILES
            }
            band["below_range_fraction"] = below.mean(axis=0).tolist()
            lever["criteria"][criterion] = {
                "band": band,
                "indices": {
                    "log10_critical_speed_at_0_pa": _indices(spec, np.log10(v[:, zero])),
                    "log10_max_speedup": _indices(spec, np.log10(speedup.max(axis=1))),
                },
            }
        out.append(lever)
    return out
