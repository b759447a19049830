"""Section parameters of the pitch-plunge-flap aerofoil (paper, section 2.1).

All quantities are nondimensional as in the paper: lengths per semichord b, time
tau = U t / b, reduced velocity U* = U / (b omega_alpha).  The defaults are the
paper's values (shared with the companion paper), with beta_alpha = 100 as used
wherever a limit cycle is marched.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np


class InputError(ValueError):
    """A user-supplied value that is out of range or malformed.

    The command line prints ``str(err)`` as its one-line message and exits 2.
    """


def check_finite(name: str, value: float) -> float:
    """Return ``value`` as float, or raise InputError if it is not a finite number."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise InputError(f"{name} must be finite, got {value!r}")
    return x


@dataclass(frozen=True)
class SectionParams:
    """Structural parameters of the section (Theodorsen's convention).

    mu          mass ratio m / (pi rho b^2)
    omega       plunge-to-pitch frequency ratio omega_xi / omega_alpha
    omega_delta flap-to-pitch frequency ratio omega_delta / omega_alpha
    a_h         elastic axis, semichords aft of mid-chord
    x_alpha     static unbalance S_alpha / (m b) about the elastic axis
    r_alpha     radius of gyration, r_alpha^2 = I_alpha / (m b^2)
    c           flap hinge, semichords aft of mid-chord
    r_delta     flap radius of gyration about the hinge, r_delta^2 = I_beta / (m b^2)
    x_delta     flap static moment about the hinge S_beta / (m b)
    zeta_*      viscous structural damping ratios of each freedom
    beta_alpha  cubic pitch-spring coefficient: restoring (1/U*^2) beta_alpha alpha^3
    """

    mu: float = 100.0
    omega: float = 0.2
    omega_delta: float = 3.5
    a_h: float = -0.5
    x_alpha: float = 0.25
    r_alpha: float = 0.5
    c: float = 0.5
    r_delta: float = 0.0791
    x_delta: float = 0.0125
    zeta_xi: float = 0.0
    zeta_alpha: float = 0.0
    zeta_delta: float = 0.0
    beta_alpha: float = 100.0

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, check_finite(f.name, getattr(self, f.name)))
        for name in ("mu", "omega", "omega_delta", "r_alpha", "r_delta"):
            if getattr(self, name) <= 0.0:
                raise InputError(f"{name} must be > 0, got {getattr(self, name):g}")
        for name in ("zeta_xi", "zeta_alpha", "zeta_delta"):
            if getattr(self, name) < 0.0:
                raise InputError(f"{name} must be >= 0, got {getattr(self, name):g}")
        if not -1.0 < self.a_h < 1.0:
            raise InputError(f"a_h must lie inside the chord (-1 < a_h < 1), got {self.a_h:g}")
        if not -1.0 < self.c < 1.0:
            raise InputError(f"c must lie inside the chord (-1 < c < 1), got {self.c:g}")
        # Imported here to keep one place for the inertia matrix (structure.py).
        from .structure import inertia_matrix

        if np.linalg.eigvalsh(inertia_matrix(self)).min() <= 0.0:
            raise InputError(
                "the structural inertia matrix is not positive definite "
                "(check x_alpha < r_alpha, x_delta and r_delta)"
            )

    def with_values(self, **values: float) -> "SectionParams":
        """A copy with the named parameters replaced (names as the fields)."""
        unknown = sorted(set(values) - {f.name for f in fields(self)})
        if unknown:
            raise InputError(
                f"unknown section parameter {unknown[0]!r}; known: "
                + ", ".join(f.name for f in fields(self))
            )
        return replace(self, **values)

    def as_dict(self) -> dict[str, float]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


def check_ustar(ustar: float) -> float:
    """Validate a reduced velocity U* > 0."""
    u = check_finite("U*", ustar)
    if u <= 0.0:
        raise InputError(f"U* must be > 0, got {u:g}")
    return u
