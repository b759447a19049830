"""The piezoelectric transducer on one freedom (paper Eqs. (1)-(2)).

  M q'' + ... + kappa e_j v = f_a,      v' = q_j' - lambda v,
  lambda = 1/(U* r),  kappa = chi k_j,  k_j the normalised stiffness of freedom j,
  instantaneous power  p = chi v^2 / r  (own reference),
  common reference P/(m b^2 omega_alpha^3) = <p> x (omega^2, r_alpha^2, r_delta^2 omega_delta^2).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .params import InputError, SectionParams, check_finite
from .structure import stiffness_diagonal

#: Mountings and the freedom index each one drives (None: no transducer).
MOUNTS = {"none": None, "plunge": 0, "pitch": 1, "flap": 2}


@dataclass(frozen=True)
class Transducer:
    """Mounting, coupling chi = theta^2/(k_j C_p) and load resistance r = R C_p omega_alpha."""

    mount: str = "none"
    chi: float = 0.0
    r: float = 1.0

    def __post_init__(self) -> None:
        if self.mount not in MOUNTS:
            raise InputError(f"unknown mounting {self.mount!r}; choose one of {', '.join(MOUNTS)}")
        object.__setattr__(self, "chi", check_finite("chi", self.chi))
        object.__setattr__(self, "r", check_finite("r", self.r))
        if self.chi < 0.0:
            raise InputError(f"chi must be >= 0, got {self.chi:g}")
        if self.r <= 0.0:
            raise InputError(f"r must be > 0, got {self.r:g}")

    @property
    def j(self) -> int | None:
        """Index of the mounted freedom in q = (xi, alpha, delta), or None."""
        return MOUNTS[self.mount]

    def kappa(self, p: SectionParams, ustar: float) -> float:
        """kappa = chi k_j (zero without a transducer)."""
        if self.j is None:
            return 0.0
        return self.chi * stiffness_diagonal(p, ustar)[self.j]

    def lam(self, ustar: float) -> float:
        """Electrical decay rate lambda = 1/(U* r).

        Without a transducer the voltage equation is kept, decoupled, as v' = -v
        (a dummy pole at -1 that no oscillatory-mode search can pick up).
        """
        if self.j is None:
            return 1.0
        return 1.0 / (ustar * self.r)

    def power(self, v: np.ndarray | float) -> np.ndarray | float:
        """Instantaneous power in the load, p = chi v^2 / r, on the mounting's own reference."""
        return self.chi * np.square(v) / self.r

    def common_factor(self, p: SectionParams) -> float:
        """Factor from the own reference to P/(m b^2 omega_alpha^3)."""
        return {
            "none": 0.0,
            "plunge": p.omega**2,
            "pitch": p.r_alpha**2,
            "flap": p.r_delta**2 * p.omega_delta**2,
        }[self.mount]
