"""The first-harmonic balance of the cubic pitch spring: the limit cycle a model and a basis
predict without a march (describing function; an a-priori check of a basis).

The coupled model is x' = A x + b_nl alpha^3 + (the aerodynamic model's own nonlinear terms),
b_nl the cubic pitch spring's column (CoupledSystem.b_nl).  On a cycle alpha = a cos(omega tau)
the fundamental of alpha^3 is (3/4) a^2 alpha, so, keeping the spring's cubic alone, the cycle
is where A + (3/4) a^2 b_nl e_alpha^T has the eigenvalue i omega:

    X(omega) = (i omega I - A)^-1 b_nl,      g(omega) = X_alpha(omega)  real and positive,
    a^2 = 4 / (3 g(omega)),                  x ~ Re(x_hat e^{i omega tau}),  x_hat = a X / g.

The reduced model on a basis (V, W) gives the same with A replaced by its restriction:
X_r(omega) = V (i omega I - L)^-1 W b_nl.  The comparison of the two separates what the
linear subspace does to the cycle (its shape, its voltage) from the rest of the reduced march:
the third harmonic, and the flow's own cubic terms, which neither side keeps.  The mean power of
the fundamental is chi |v_hat|^2 / (2 r) on the mounting's own reference.

Each frequency costs one shifted solve of the full model (AeroModel.shifted_solver): on the flow
model one complex factorisation of the flow block, bordered by the structure; on strip theory a
dense solve.

cubic_terms splits the cubic coefficient of a pair on the full model (its first Lyapunov
coefficient) into the direct cubic, which a reduced model on eigenvectors holds, and the slaved
quadratic terms through the second-order response of the other modes, which it does not.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from scipy.optimize import brentq

from aero_struct.checks import InputError
from aero_struct.coupled import CoupledSystem
from aero_struct.cycles import differences

from .basis import Basis
from .tensors import DifferenceParams, Projected, second_differences, spring_tensor, third_differences

#: The frequency scan, in units of the flutter pair's frequency: the cubic spring stiffens the
#: pitch, so the cycle runs faster than the flutter pair (U* 7, plunge: 1.12 times).
SCAN = (0.8, 1.6, 9)


class HarmonicBalanceError(InputError):
    """No frequency at which g(omega) is real and positive: no cycle in the first harmonic (a case
    below the flutter boundary: the command line reports it as a bad case, exit code 2)."""


@dataclass(frozen=True)
class Harmonic:
    """The first-harmonic cycle: frequency, amplitudes of q and v, mean power and orbit shape."""

    omega: float
    period: float
    alpha: float
    xi: float
    delta: float
    v: float
    power: float
    ratio_xi_alpha: float
    phase_xi_alpha_deg: float

    def as_dict(self) -> dict:
        return asdict(self)

    def errors_pct(self, ref: "Harmonic") -> dict:
        """Percent differences from ref (the phase in degrees): aero_struct.cycles.differences."""
        return differences(self.as_dict(), ref.as_dict())


def full_response(system: CoupledSystem):
    """omega -> X(omega) = (i omega I - A)^-1 b_nl of the full model."""
    b = system.b_nl.astype(complex)
    return lambda omega: -system.aero.shifted_solver(system, 1j * omega).solve(b)


def reduced_response(system: CoupledSystem, basis: Basis, L: np.ndarray):
    """omega -> X_r(omega) = V (i omega I - L)^-1 W b_nl on the basis, L the reduced operator."""
    Wb = basis.W @ system.b_nl
    eye = np.eye(basis.m)
    return lambda omega: basis.V @ np.linalg.solve(1j * omega * eye - L, Wb)


def first_harmonic(system: CoupledSystem, response, omega_flutter: float) -> Harmonic:
    """The cycle of X = response(omega): the root of Im g near the flutter frequency (scanned over
    SCAN times omega_flutter, then bracketed to 1e-9) at which Re g > 0."""
    seen: dict[float, np.ndarray] = {}  # brentq's root is a point it evaluated: no second solve there

    def X_at(w: float) -> np.ndarray:
        if w not in seen:
            seen[w] = response(w)
        return seen[w]

    lo, hi, n = SCAN
    grid = omega_flutter * np.linspace(lo, hi, n)
    g = [complex(X_at(w)[1]) for w in grid]
    roots = []
    for k in range(n - 1):
        if g[k].imag * g[k + 1].imag < 0.0:
            w = brentq(lambda x: X_at(x)[1].imag, grid[k], grid[k + 1], xtol=1e-9 * omega_flutter)
            X = X_at(w)
            if X[1].real > 0.0:
                roots.append((abs(w - omega_flutter), w, X))
    if not roots:
        raise HarmonicBalanceError(f"no first-harmonic cycle for omega in [{grid[0]:.4g}, {grid[-1]:.4g}], {lo:g} "
                                   f"to {hi:g} times the flutter pair's frequency (below the flutter boundary, a "
                                   f"softening spring, or far above the boundary, where that frequency has fallen "
                                   f"away from the cycle's)")
    _, w, X = min(roots, key=lambda r: r[0])
    gr = float(X[1].real)
    a = math.sqrt(4.0 / (3.0 * gr))
    x = X * (a / gr)
    v = abs(x[system.iv])
    ratio = complex(x[0] / x[1])
    return Harmonic(omega=float(w), period=2.0 * math.pi / float(w), alpha=a, xi=abs(x[0]), delta=abs(x[2]), v=v,
                    power=0.5 * float(system.power(v)), ratio_xi_alpha=abs(ratio),
                    phase_xi_alpha_deg=math.degrees(math.atan2(ratio.imag, ratio.real)))


@dataclass(frozen=True)
class CubicTerms:
    """The cubic coefficient of one mode on the full model, split (complex, per psi^H):
    direct = psi^H C(phi, phi, phi*), of which spring (the cubic spring's 6 b_nl |phi_a|^2 phi_a)
    and flow (the rest), and slaved = psi^H [B(phi*, h20) + 2 B(phi, h11)]."""

    direct: complex
    spring: complex
    slaved: complex

    @property
    def flow(self) -> complex:
        return self.direct - self.spring

    def as_dict(self) -> dict:
        ratio = self.slaved / self.flow if self.flow != 0 else complex("nan")
        return {name: [z.real, z.imag] for name, z in
                (("direct", self.direct), ("spring", self.spring), ("flow", self.flow), ("slaved", self.slaved),
                 ("slaved_over_flow", ratio))}


def cubic_terms(system: CoupledSystem, phi: np.ndarray, psi: np.ndarray, omega: float,
                differences: DifferenceParams = DifferenceParams()) -> CubicTerms:
    """The terms of the first Lyapunov coefficient of a pair (phi, psi; psi^H phi = 1) at the
    frequency omega (Kuznetsov, Elements of Applied Bifurcation Theory, section 3.5):

        l1 = (1/2) Re psi^H [C(phi, phi, phi*) + B(phi*, h20) + 2 B(phi, h11)],
        h20 = (2 i omega I - A)^-1 B(phi, phi),      h11 = -A^-1 B(phi, phi*),

    B and C by the central differences of tensors.py along complex directions (F is complex-safe),
    the mixed ones by polarisation.  A reduced model on eigenvectors holds the direct cubic (its
    C_r) but not the slaved quadratic terms through the second-order response h20, h11 of the
    modes it leaves out; psi^H B(phi, phi) vanishes for the symmetric section, B(phi, phi) need not."""
    F = Projected(lambda x: system.F(x, 0.0), system.equilibrium(), None)
    h2, h3 = differences.h2, differences.h3

    def B(a, b):
        return (second_differences(F, np.array([a + b]), h2)[0] - second_differences(F, np.array([a - b]), h2)[0]) / 4.0

    phib = phi.conj()
    c = third_differences(F, np.array([phi + phib, phi - phib, phib]), h3)
    C = (c[0] - c[1] - 2.0 * c[2]) / 6.0  # C(phi, phi, phi*)
    h20 = -system.aero.shifted_solver(system, 2j * omega).solve(second_differences(F, np.array([phi]), h2)[0])
    h11 = -system.aero.shifted_solver(system, 0.0).solve(B(phi, phib))
    psih = psi.conj()
    spring = spring_tensor(system.b_nl, np.column_stack([phi, phib]), psih[None, :])[0, 0, 0, 1]
    return CubicTerms(direct=complex(psih @ C), spring=complex(spring),
                      slaved=complex(psih @ (B(phib, h20) + 2.0 * B(phi, h11))))
