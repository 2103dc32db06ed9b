"""The cantilever under the air stream, quasi-statically: line pressure -> tip displacement.

This is the pressure-sweep experiment of the paper (Fig. 7): the tip hangs a few µm above
a glass slide, the jet from the 0.2 mm duct pushes the lever down, and the lever follows
the force at once (its first mode is at hundreds of kHz; the line pressure changes over
tens of ms). Two forces act on the tip:

* the duct force, proportional to the line pressure through an effective area that folds
  in the duct losses (the paper's 60 Pa effective vs kPa supply pressures) and the
  lever's exposed area;
* the lift of the flow squeezed between lever and glass, which the paper reports taking
  over above 12 kPa. It is modelled as a smooth hinge (softplus) on the pressure so the
  displacement rises linearly to the knee and falls beyond it.

The tip stiffness is the Table 1 spring constant of the lever the world holds (40 N/m for
the stiff NCHV, 0.2 N/m for the soft CONTR), so the same jet pushes the soft lever 200
times further: it reaches the glass (8 µm) at about 0.12 kPa, long before any lift. The
full dynamic model replaces this class in the world (same `tip_displacement_m` interface)
when the sample moves. Parameters are fitted to the shape of Fig. 7 (stiff lever): 4 µm
at 12 kPa, falling above.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class QuasiStaticLeverParameters:
    free_tip_stiffness_n_per_m: float | None = None
    """None: the Table 1 spring constant of the lever the world holds (`QuasiStaticLever`'s
    `cantilever`); a number overrides it."""
    duct_effective_area_m2: float = 40.0 * 4.0e-6 / 12.0e3
    """Chosen so the stiff lever's tip (40 N/m) moves 4 µm at 12 kPa line pressure (Fig. 7)."""
    lift_onset_pressure_pa: float = 12.0e3
    """Fig. 7: the displacement stops rising and falls above 12 kPa."""
    lift_transition_width_pa: float = 250.0
    """Softness of the knee; much narrower than the 1 kPa steps of the sweep."""
    fall_slope_m_per_pa: float = 0.25e-6 / 1.0e3
    """Beyond the knee the tip comes back 0.25 µm per kPa (about 2 µm at 20 kPa)."""
    glass_gap_m: float = 8.0e-6
    """Tip to glass at rest: 'a few micrometres'; the tip cannot go below the glass."""


class QuasiStaticLever:
    def __init__(self, params: QuasiStaticLeverParameters, cantilever: str = "stiff") -> None:
        from sim_backends.cantilever.parameters import TABLE_1

        self.params = params
        self.cantilever = cantilever
        self.stiffness_n_per_m = (
            TABLE_1[cantilever].spring_constant_n_per_m
            if params.free_tip_stiffness_n_per_m is None
            else params.free_tip_stiffness_n_per_m
        )
        """The free tip's stiffness under the jet (N/m)."""

    def downward_displacement_m(self, line_pressure_pa: np.ndarray, out_m: np.ndarray) -> None:
        """Tip displacement towards the glass (positive down, the Fig. 7 quantity)."""
        p = self.params
        rise_m_per_pa = p.duct_effective_area_m2 / self.stiffness_n_per_m
        width = p.lift_transition_width_pa
        np.multiply(line_pressure_pa, rise_m_per_pa, out=out_m)
        if line_pressure_pa.max() < p.lift_onset_pressure_pa - 30.0 * width:
            # 30 widths below the knee the lift is < 1e-13 of the width: nothing to add
            np.minimum(out_m, p.glass_gap_m, out=out_m)
            return
        x = (line_pressure_pa - p.lift_onset_pressure_pa) / width
        # softplus, written to stay finite for large |x|
        hinge_pa = width * (np.maximum(x, 0.0) + np.log1p(np.exp(-np.abs(x))))
        out_m -= (rise_m_per_pa + p.fall_slope_m_per_pa) * hinge_pa
        np.minimum(out_m, p.glass_gap_m, out=out_m)
