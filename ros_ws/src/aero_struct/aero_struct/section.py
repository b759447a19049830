"""The pitch-plunge-flap section and its piezoelectric transducer (paper section 2.1, Eqs. (1)-(2)).

All quantities are nondimensional as in the paper: lengths per semichord b, time tau = U t / b,
reduced velocity U* = U / (b omega_alpha); q = (xi, alpha, delta): plunge h/b positive down, pitch
about the elastic axis positive nose up, flap about the hinge positive trailing edge down.

    Eq. (1)   M q'' + C q' + K q + f_nl(q) + kappa e_j v = f_a,     f_nl = (0, beta_alpha alpha^3 / U*^2, 0)
    Eq. (2)   v' = q_j' - lambda v,      lambda = 1/(U* r),         kappa = chi k_j

Each equation is divided by its own inertia, D = diag(1, 1/r_alpha^2, 1/r_delta^2) (Lee's
normalisation), so the structural stiffness of freedom j is k_j = (omega/U*)^2, 1/U*^2,
(omega_delta/U*)^2.  M, C, K are the normalised structural matrices plus the terms an aerodynamic
model folds into them (strip theory's non-circulatory and quasi-steady terms; zero for a flow
solver).  Power in the load: p = chi v^2 / r on the mounting's own reference; the common reference
P/(m b^2 omega_alpha^3) multiplies it by omega^2, r_alpha^2 or r_delta^2 omega_delta^2.  The coupled
full model (coupled.py) and the structure partition of the co-simulation (cosim.py) both use
SectionDynamics.
"""
from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np

from .checks import InputError, check_finite, check_ustar

#: The mechanical freedoms in the order of q = (xi, alpha, delta).
FREEDOMS = ("plunge", "pitch", "flap")
#: Mountings and the freedom index each one drives (None: no transducer).
MOUNTS = {"none": None, **{name: j for j, name in enumerate(FREEDOMS)}}


@dataclass(frozen=True)
class SectionParams:
    """Structural parameters of the section (Theodorsen's convention); the defaults are the paper's
    (shared with the companion paper), with beta_alpha = 100 as used wherever a limit cycle is marched.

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


# -- Eq. (1): the structural matrices ------------------------------------------------------------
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


# -- Eq. (2): the transducer ----------------------------------------------------------------------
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

    def decay_rate(self, ustar: float) -> float:
        """The electrical decay rate lambda = 1/(U* r) of Eq. (2).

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


# -- Eqs. (1)-(2) for given loads -------------------------------------------------------------------
class SectionDynamics:
    """The section and transducer at one U* for given loads f; s = (q, q', v):

      q''  = M^-1 [ -C q' - K q - f_nl(q) - kappa e_j v + f ]
      v'   = q_j' - lambda v

    folded: the (M_a, C_a, K_a) an aerodynamic model adds to the normalised structural matrices.
    """

    def __init__(self, section: SectionParams, transducer: Transducer, ustar: float,
                 folded: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None):
        self.section, self.transducer = section, transducer
        self.ustar = check_ustar(ustar)
        M_a, C_a, K_a = folded if folded is not None else (np.zeros((3, 3)),) * 3
        self.M = normalisation(section) @ inertia_matrix(section) + M_a
        self.C = np.diag(damping_diagonal(section, self.ustar)) + C_a
        self.K = np.diag(stiffness_diagonal(section, self.ustar)) + K_a
        self.Minv = np.linalg.inv(self.M)
        self.j = transducer.j
        self.kappa = transducer.kappa(section, self.ustar)
        self.decay_rate = transducer.decay_rate(self.ustar)
        self.beta = cubic_coefficient(section, self.ustar)

    def acceleration(self, q, qd, v, f):
        """q'' = M^-1 [ -C q' - K q - f_nl(q) - kappa e_j v + f ]."""
        force = f - self.C @ qd - self.K @ q
        force[1] = force[1] - self.beta * q[1] ** 3
        if self.j is not None:
            force[self.j] = force[self.j] - self.kappa * v
        return self.Minv @ force

    def voltage_rate(self, qd, v):
        """v' = q_j' - lambda v (without a transducer, the dummy v' = -v)."""
        return (qd[self.j] if self.j is not None else 0.0) - self.decay_rate * v

    def rhs(self, s: np.ndarray, f: np.ndarray) -> np.ndarray:
        """s' for s = (q, q', v) under the loads f."""
        q, qd, v = s[0:3], s[3:6], s[6]
        out = np.empty_like(s, dtype=np.result_type(s, f))
        out[0:3] = qd
        out[3:6] = self.acceleration(q, qd, v, f)
        out[6] = self.voltage_rate(qd, v)
        return out

    def blocks(self, q, f_q=None, f_qd=None):
        """Partial derivatives of (q'', v') with respect to q, q' and v.

        f_q, f_qd are the load derivatives of a coupled aerodynamic model (zero when the
        loads are held, as in a partition).  Returns (dqdd_dq, dqdd_dqd, dqdd_dv, dv_dqd).
        """
        Kt = self.K - (f_q if f_q is not None else 0.0)
        Kt = np.array(Kt, dtype=np.result_type(q, float))
        Kt[1, 1] += 3.0 * self.beta * q[1] ** 2
        Ct = self.C - (f_qd if f_qd is not None else 0.0)
        dv = np.zeros(3)
        dvq = np.zeros(3)
        if self.j is not None:
            dv = -self.Minv[:, self.j] * self.kappa
            dvq[self.j] = 1.0
        return -self.Minv @ Kt, -self.Minv @ Ct, dv, dvq

    def jacobian(self, s: np.ndarray) -> np.ndarray:
        """d s'/d s with the loads held (7 x 7)."""
        a_q, a_qd, a_v, v_qd = self.blocks(s[0:3])
        J = np.zeros((7, 7), dtype=a_q.dtype)
        J[0:3, 3:6] = np.eye(3)
        J[3:6, 0:3], J[3:6, 3:6], J[3:6, 6] = a_q, a_qd, a_v
        J[6, 3:6] = v_qd
        J[6, 6] = -self.decay_rate
        return J

    def power(self, v):
        """Instantaneous power chi v^2 / r on the mounting's own reference."""
        return self.transducer.power(v)
