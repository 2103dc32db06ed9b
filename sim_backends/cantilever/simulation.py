"""The result of a simulated pass, shared by the exact and the reference integrator."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sim_backends.cantilever.parameters import CantileverParameters
from sim_backends.cantilever.profile import PiecewiseLinearProfile

TOUCHDOWN = 1  # event kind: free -> contact
LIFTOFF = 0  # event kind: contact -> free


@dataclass(frozen=True)
class ContactEvents:
    """Contact switches: times (s) and kinds (TOUCHDOWN = 1, LIFTOFF = 0), in time order."""

    times_s: np.ndarray
    kinds: np.ndarray

    def __len__(self) -> int:
        return int(self.times_s.size)


@dataclass(frozen=True)
class Simulation:
    """Time series of one pass: samples at t_s (t_s[0] = 0 is the initial state).

    q_m[:, i] is (eta1 [m], gamma1 [rad], eta2 [m], gamma2 [rad]); v likewise per second.
    `reference_eta2_m` is eta2 of the static contact equilibrium at delta = 0 without air,
    so `response_m` = eta2 - reference is y of docs/references.md §2.
    """

    parameters: CantileverParameters
    profile: PiecewiseLinearProfile
    air_pressure_pa: float
    t_s: np.ndarray
    delta_m: np.ndarray
    q: np.ndarray
    v: np.ndarray
    in_contact: np.ndarray
    events: ContactEvents
    reference_eta2_m: float
    integrator: str
    info: dict = field(default_factory=dict)

    @property
    def eta1_m(self) -> np.ndarray:
        return self.q[:, 0]

    @property
    def gamma1_rad(self) -> np.ndarray:
        return self.q[:, 1]

    @property
    def eta2_m(self) -> np.ndarray:
        return self.q[:, 2]

    @property
    def gamma2_rad(self) -> np.ndarray:
        return self.q[:, 3]

    @property
    def response_m(self) -> np.ndarray:
        """y = eta2 - eta2_ref (docs/references.md §2, "Reported response")."""
        return self.q[:, 2] - self.reference_eta2_m

    @property
    def sample_rate_hz(self) -> float:
        return float(1.0 / (self.t_s[1] - self.t_s[0]))
