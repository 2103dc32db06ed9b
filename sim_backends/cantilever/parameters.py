"""Cantilever parameters: Table 1 of the paper and the two presets (docs/references.md §2).

Table 1 is written down once, in `TABLE_1`. A preset is a rule that turns a Table 1 row into
the open quantities of the model (element split, inertias, contact stiffness, alpha, F2, air
area). `CantileverParameters.preset("stiff", "paper")` applies it; `dataclasses.replace`
(or `.with_changes(...)`) changes any single quantity, so a study never edits constants.

Everything is SI. Derived quantities (EI, L1, L2, inertias, the free tip stiffness) are
properties, so they cannot disagree with the fields they come from.

This module is the data record at the bottom of the package: it imports nothing of the
package, and the solvers above it take a `CantileverParameters` as their argument
(stiffness.py: the matrices, the modes and the free tip stiffness; air_force.py: F1;
statics.py: the static equilibria). tests/model/test_imports.py checks the import graph,
annotation-only imports included.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Literal

CantileverName = Literal["stiff", "soft"]
PresetName = Literal["paper", "tuned"]
StiffnessForm = Literal["A12", "beam"]

CANTILEVERS: tuple[str, ...] = ("stiff", "soft")
PRESETS: tuple[str, ...] = ("paper", "tuned")


@dataclass(frozen=True)
class Table1Row:
    """One column of Table 1 ("Main parameters of modelled cantilevers"), in SI units."""

    case: str
    alpha_s: float
    length_m: float
    mass1_kg: float
    mass2_kg: float
    nominal_resonance_hz: float
    initial_gap_m: float
    duct_diameter_m: float
    spring_constant_n_per_m: float
    thickness_m: float
    width_m: float
    youngs_modulus_pa: float
    manufacturer: str
    type_name: str


# Table 1 of the paper, converted to SI. The only place these numbers are written.
TABLE_1: dict[str, Table1Row] = {
    "stiff": Table1Row(
        case="Case 1: Stiff Cantilever",
        alpha_s=0.0009,
        length_m=117e-6,
        mass1_kg=5.31e-11,
        mass2_kg=2.65e-11,
        nominal_resonance_hz=320e3,
        initial_gap_m=0.4e-3,
        duct_diameter_m=0.2e-3,
        spring_constant_n_per_m=40.0,
        thickness_m=3.5e-6,
        width_m=33e-6,
        youngs_modulus_pa=310e9,
        manufacturer="Bruker",
        type_name="NCHV",
    ),
    "soft": Table1Row(
        case="Case 2: Soft Cantilever",
        alpha_s=0.0009,
        length_m=450e-6,
        mass1_kg=9.53e-11,
        mass2_kg=4.77e-11,
        nominal_resonance_hz=13e3,
        initial_gap_m=0.4e-3,
        duct_diameter_m=0.2e-3,
        spring_constant_n_per_m=0.2,
        thickness_m=2e-6,
        width_m=50e-6,
        youngs_modulus_pa=310e9,
        manufacturer="NanoWorld Services",
        type_name="CONTR",
    ),
}

# Eq. 4 of the paper: the FEM fit of the air-stream deflection against the gap (in mm).
# Only its shape is used (docs/references.md §2): F1 = p * A_air * P(g) / P(Delta0).
EQ4_COEFFICIENTS: tuple[float, float, float, float] = (-0.0007, 0.0033, 0.0063, 0.0049)
EQ4_GAP_UNIT_M = 1e-3  # eq. 4's argument is the gap in millimetres

# Usual contact-mode set-point deflection: F2 = Table 1 spring constant * 10 nm.
SETPOINT_DEFLECTION_M = 10e-9
# The tuned preset's choices (docs/references.md §2, "tuned" preset).
TUNED_ALPHA_S = 9e-7
TUNED_CONTACT_STIFFNESS_OVER_TIP_STIFFNESS = 10.0


@dataclass(frozen=True)
class CantileverParameters:
    """Every quantity of the 4-DOF model (eqs. 2-3, A1-A14), SI units.

    `stiffness_form` "A12" is the stiffness matrix exactly as printed (twice the Hessian of
    A7-A9, without the L2*gamma1 rigid-body term); "beam" is the corrected two-element beam
    (Hessian of A7-A9 with that term), whose free tip stiffness is 3EI/L^3.
    """

    cantilever: str
    preset_name: str
    length_m: float
    width_m: float
    thickness_m: float
    youngs_modulus_pa: float
    mass1_kg: float
    mass2_kg: float
    element1_length_fraction: float
    inertia_factor: float  # I_i = inertia_factor * m_i * L_i^2 (rod about its attachment)
    alpha_s: float  # B = alpha * C (eq. A13)
    contact_stiffness_n_per_m: float  # k0 of eq. A11
    clamping_force_n: float  # F2
    initial_gap_m: float  # Delta0
    duct_diameter_m: float
    air_area_m2: float  # A_air: lever area under the jet
    eq4_coefficients: tuple[float, float, float, float] = EQ4_COEFFICIENTS
    stiffness_form: str = "A12"
    nominal_resonance_hz: float = float("nan")  # Table 1 "f", for comparison only
    table_spring_constant_n_per_m: float = float("nan")  # Table 1 "k", for comparison only

    # -- construction -------------------------------------------------------------------
    @classmethod
    def preset(cls, cantilever: str, preset: str = "paper") -> CantileverParameters:
        """The parameters of a Table 1 cantilever ("stiff"/"soft") under a preset."""
        if cantilever not in TABLE_1:
            raise ValueError(f"unknown cantilever {cantilever!r}; choose one of {CANTILEVERS}")
        if preset not in PRESETS:
            raise ValueError(f"unknown preset {preset!r}; choose one of {PRESETS}")
        row = TABLE_1[cantilever]
        paper = cls(
            cantilever=cantilever,
            preset_name="paper",
            length_m=row.length_m,
            width_m=row.width_m,
            thickness_m=row.thickness_m,
            youngs_modulus_pa=row.youngs_modulus_pa,
            mass1_kg=row.mass1_kg,
            mass2_kg=row.mass2_kg,
            # Table 1 has m1 = 2*m2: masses go to element ends in proportion to length.
            element1_length_fraction=2.0 / 3.0,
            inertia_factor=1.0 / 3.0,
            alpha_s=row.alpha_s,
            contact_stiffness_n_per_m=row.spring_constant_n_per_m,
            clamping_force_n=row.spring_constant_n_per_m * SETPOINT_DEFLECTION_M,
            initial_gap_m=row.initial_gap_m,
            duct_diameter_m=row.duct_diameter_m,
            # Pressure acts on the part of the lever under the 0.2 mm jet.
            air_area_m2=row.width_m * min(row.length_m, row.duct_diameter_m),
            nominal_resonance_hz=row.nominal_resonance_hz,
            table_spring_constant_n_per_m=row.spring_constant_n_per_m,
        )
        if preset == "paper":
            return paper
        return paper.with_changes(
            preset_name="tuned",
            alpha_s=TUNED_ALPHA_S,
            contact_stiffness_n_per_m=TUNED_CONTACT_STIFFNESS_OVER_TIP_STIFFNESS
            * a12_free_tip_stiffness_n_per_m(paper),
        )

    def with_changes(self, **changes: object) -> CantileverParameters:
        """A copy with some quantities changed (e.g. alpha_s=0.0 for an undamped study)."""
        if "stiffness_form" in changes and changes["stiffness_form"] not in ("A12", "beam"):
            raise ValueError("stiffness_form must be 'A12' or 'beam'")
        return dataclasses.replace(self, **changes)

    # -- derived geometry ---------------------------------------------------------------
    @property
    def bending_stiffness_n_m2(self) -> float:
        """E * I_sk with I_sk = w t^3 / 12."""
        return self.youngs_modulus_pa * self.width_m * self.thickness_m**3 / 12.0

    @property
    def element_lengths_m(self) -> tuple[float, float]:
        l1 = self.length_m * self.element1_length_fraction
        return l1, self.length_m - l1

    @property
    def rotational_inertias_kg_m2(self) -> tuple[float, float]:
        l1, l2 = self.element_lengths_m
        return (
            self.inertia_factor * self.mass1_kg * l1**2,
            self.inertia_factor * self.mass2_kg * l2**2,
        )

    @property
    def contact_damping_n_s_per_m(self) -> float:
        """h0 = alpha * k0 (eq. 3, h = alpha k)."""
        return self.alpha_s * self.contact_stiffness_n_per_m

    @property
    def label(self) -> str:
        return f"{self.cantilever}/{self.preset_name}"


def a12_free_tip_stiffness_n_per_m(parameters: CantileverParameters) -> float:
    """K_tip of the stiffness matrix A12 as printed, in closed form: 6 EI / (L1^3 + L2^3).

    The tuned preset's contact stiffness is defined on it. It is the closed form of
    1/(C^-1)_33 for A12 (stiffness.free_tip_stiffness_n_per_m solves the matrix, for either
    form); tests/model/test_assembly.py checks that the two agree.
    """
    l1, l2 = parameters.element_lengths_m
    return 6.0 * parameters.bending_stiffness_n_m2 / (l1**3 + l2**3)


def all_presets() -> list[CantileverParameters]:
    """Every Table 1 cantilever under every preset, in a fixed order."""
    return [CantileverParameters.preset(c, p) for p in PRESETS for c in CANTILEVERS]
