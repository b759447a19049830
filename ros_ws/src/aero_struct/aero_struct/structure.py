"""The 3-DOF structure, in the per-freedom (Lee) normalisation (paper Eq. (1)).

q = (xi, alpha, delta): plunge h/b positive down, pitch about the elastic axis
positive nose up, flap about the hinge positive trailing edge down.  Each equation
is divided by its own inertia, D = diag(1, 1/r_alpha^2, 1/r_delta^2), so that the
structural stiffness of freedom j is k_j = (omega/U*)^2, 1/U*^2, (omega_delta/U*)^2.
"""
from __future__ import annotations

import numpy as np

from .params import SectionParams

#: Names of the mechanical freedoms, in state order.
FREEDOMS = ("xi", "alpha", "delta")


def inertia_matrix(p: SectionParams) -> np.ndarray:
    """Structural inertia per m b^2 (plunge row per m b), before normalisation.

    M_s = [[1,        x_a,               x_d             ],
           [x_a,      r_a^2,             r_d^2 + (c-a) x_d],
           [x_d,      r_d^2 + (c-a) x_d, r_d^2           ]]
    with x_d, r_d about the hinge.
    """
    rd2 = p.r_delta**2
    cross = rd2 + (p.c - p.a_h) * p.x_delta
    return np.array(
        [
            [1.0, p.x_alpha, p.x_delta],
            [p.x_alpha, p.r_alpha**2, cross],
            [p.x_delta, cross, rd2],
        ]
    )


def normalisation(p: SectionParams) -> np.ndarray:
    """D = diag(1, 1/r_alpha^2, 1/r_delta^2): divides each equation by its own inertia."""
    return np.diag([1.0, 1.0 / p.r_alpha**2, 1.0 / p.r_delta**2])


def stiffness_diagonal(p: SectionParams, ustar: float) -> np.ndarray:
    """k = ((omega/U*)^2, 1/U*^2, (omega_delta/U*)^2): the normalised linear stiffness."""
    return np.array([(p.omega / ustar) ** 2, 1.0 / ustar**2, (p.omega_delta / ustar) ** 2])


def damping_diagonal(p: SectionParams, ustar: float) -> np.ndarray:
    """c = (2 zeta_xi omega/U*, 2 zeta_alpha/U*, 2 zeta_delta omega_delta/U*)."""
    return np.array(
        [2.0 * p.zeta_xi * p.omega / ustar, 2.0 * p.zeta_alpha / ustar, 2.0 * p.zeta_delta * p.omega_delta / ustar]
    )


def cubic_coefficient(p: SectionParams, ustar: float) -> float:
    """Coefficient of the cubic pitch spring: f_nl = (0, beta_alpha alpha^3 / U*^2, 0)."""
    return p.beta_alpha / ustar**2
