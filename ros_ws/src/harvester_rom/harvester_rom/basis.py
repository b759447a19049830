"""The real form of a retained eigenbasis, and projection of full-model states onto it
(docs/rom_method.md, section 3; paper sections 3 and 4.7).

For each retained pair (phi, psi) the reduced coordinates are y = (Re z, Im z) with z = psi^H x,
and for a retained real mode y = z:

    V = [..., 2 Re phi, -2 Im phi, ..., phi_r, ...]            (n x m),   x - x_e = V y = 2 Re(Phi z),
    W = [..., Re(psi^H); Im(psi^H), ..., psi_r^H, ...]        (m x n),   y = W (x - x_e),

so W V = I because psi^H phi = 1 and psi^H conj(phi) = 0.  A real mode enters once: the column
phi_r with the row psi_r^H is the paper's "left vector halved" in the 2 Re(.) form.

Projection of a full-model state history X (rows x(t)) is X_p = x_e + (X - x_e) W^T V^T: what
the basis can represent of it, the best any reduced model on this basis could do.

The forced pair (``with_forced_pair``; the basis ``forced``, docs/rom_method.md, section 2) is not a
mode: it is the coupled system's response to the cubic spring's force at the flutter frequency,
tested by the adjoint's response at the pitch angle, the one state the spring depends on. With
A the coupled Jacobian at the equilibrium, b_nl the spring's column and sigma = i omega, omega the
retained flutter pair's frequency Im lambda (the basis ``forced``) or the full model's first-harmonic
cycle frequency (``forced:harmonic``, harmonic.py),

    x_F = (A - sigma I)^-1 b_nl,      y_F = (A - sigma I)^-H e_alpha,

the columns Re x_F, Im x_F less their flutter-pair part (V_1 W_1 x_F) join V, the rows Re y_F,
Im y_F join W, and W is made biorthonormal to V, W <- (W V)^-1 W, which leaves the flutter rows
as they are. The reduced transfer function from the spring's force to alpha then equals the full
model's at sigma with its derivative (two-sided rational interpolation): the part of the cycle's
shape that every other mode of the full model carries, in two states, where an eigenvector pair
must be found among the modes (the flow model's wake far field has none to offer). Since x_F lies
in the span of V, the whole reduced response V (sigma I - L)^-1 W b_nl equals the full model's x_F
at sigma, so at the first-harmonic frequency the reduced model's first-harmonic cycle is the full
model's, in every output (harmonic.py; docs/rom_method.md, section 2).

The forced pair's two poles in L are those of a Pade-type approximant of what the other modes
contribute, and nothing makes them stable: where one grows (strip theory, plunge chi 0.2 r 1: at
U* 5 and below and at U* 10; the coarse 16x6 at U* 7) the basis is refused in one line rather
than marched.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aero_struct.coupled import CoupledSystem

from .eigen import Eigenpairs
from .selection import ModeInfo, ModeSelectionError


@dataclass(frozen=True)
class Basis:
    """V (n x m), W (m x n), the equilibrium x_e they are taken about, the retained modes
    (role, ModeInfo) in coordinate order, the coordinate labels and the eigenpairs they come from."""

    V: np.ndarray
    W: np.ndarray
    x_eq: np.ndarray
    modes: tuple[tuple[str, ModeInfo], ...]
    labels: tuple[str, ...]
    eig: Eigenpairs
    forced_shift: complex | None = None  # sigma of the forced pair (with_forced_pair), or None

    @property
    def m(self) -> int:
        return self.V.shape[1]

    @property
    def ustar(self) -> float:
        """The construction velocity of the eigenvectors."""
        return self.eig.ustar

    def biorthonormality_error(self) -> float:
        """max |Psi^H Phi - I| over the retained modes with their conjugates."""
        return self.eig.biorthonormality_error([m.index for _, m in self.modes])

    def real_form_error(self) -> float:
        """max |W V - I|."""
        return float(np.abs(self.W @ self.V - np.eye(self.m)).max())

    def coordinates(self, x: np.ndarray) -> np.ndarray:
        """y = W (x - x_e) for one state or a history (rows); usable as a march's `record`."""
        return (np.asarray(x) - self.x_eq) @ self.W.T

    def states(self, y: np.ndarray, rows=None) -> np.ndarray:
        """x = x_e + V y (rows of y), optionally only the entries `rows` of x."""
        rows = slice(None) if rows is None else rows
        return self.x_eq[rows] + np.asarray(y) @ self.V[rows].T

    def project(self, X: np.ndarray) -> np.ndarray:
        """The part of the states X (rows) that the basis represents, x_e + V W (x - x_e)."""
        return self.states(self.coordinates(X))


def make_basis(system: CoupledSystem, eig: Eigenpairs, retained: list[tuple[str, ModeInfo]]) -> Basis:
    """The real form (module doc) of the retained modes of eig, about system's equilibrium."""
    cols, rows, labels = [], [], []
    for role, mode in retained:
        phi, psi = eig.phi[:, mode.index], eig.psi[:, mode.index]
        if mode.type == "pair":
            cols += [2.0 * phi.real, -2.0 * phi.imag]
            rows += [psi.real, -psi.imag]  # Re(psi^H), Im(psi^H) as rows
            labels += [f"Re z[{role}]", f"Im z[{role}]"]
        else:
            cols.append(phi.real)
            rows.append(psi.real)
            labels.append(f"z[{role}]")
    return Basis(V=np.column_stack(cols), W=np.vstack(rows), x_eq=np.asarray(system.equilibrium(), dtype=float),
                 modes=tuple(retained), labels=tuple(labels), eig=eig)


def with_forced_pair(system: CoupledSystem, basis: Basis, shifted_solver=None, omega: float | None = None) -> Basis:
    """basis (its first pair the flutter pair) with the forced pair at sigma = i omega (module doc;
    default omega: the flutter pair's Im lambda):
    two complex shifted solves of the full model, one of them adjoint, both of right-hand sides that
    vanish in the aerodynamic states, by shifted_solver(system, sigma) (default
    AeroModel.shifted_solver, one factorisation; the flow model's eigensolver offers its
    structural_shifted, on the continuation's centres).
    The new columns are scaled to the flutter columns' structural size, so that the four
    coordinates are of one size (unscaled, on 96x32 the reduced march's Newton failed at its first
    step)."""
    sigma = 1j * (basis.modes[0][1].eigenvalue.imag if omega is None else omega)
    shifted = (shifted_solver or system.aero.shifted_solver)(system, sigma)
    x = shifted.solve(system.b_nl)
    e_alpha = np.zeros(system.n)
    e_alpha[1] = 1.0
    y = shifted.solve_h(e_alpha)
    X = np.column_stack([x.real, x.imag])
    X -= basis.V @ (basis.W @ X)
    X *= np.linalg.norm(basis.V[:6, :2]) / np.linalg.norm(X[:6])
    V = np.hstack([basis.V, X])
    W0 = np.vstack([basis.W, y.real, y.imag])
    W = np.linalg.solve(W0 @ V, W0)
    return Basis(V=V, W=W, x_eq=basis.x_eq, modes=basis.modes, labels=basis.labels + ("Re y[forced]", "Im y[forced]"),
                 eig=basis.eig, forced_shift=complex(sigma))


def check_forced_poles(L: np.ndarray, name: str = "forced") -> None:
    """Refuse a forced pair with a growing pole (module doc), L = W A V at the construction velocity:
    block triangular, since W's flutter rows are psi's, so the forced pair's poles are its last block's;
    name: the basis's, for the message."""
    poles = np.linalg.eigvals(L[2:, 2:])
    if poles.real.max() > 0.0:
        z = poles[np.argmax(poles.real)]
        raise ModeSelectionError(
            f"basis {name!r}: the forced pair has the growing pole {z.real:+.4f}{z.imag:+.4f}i in the reduced model, a "
            f"pole of the interpolation that no mode of the full model has; march the full model (--model fom; a "
            f"reduced power map does so by itself), or take --basis pairs:1 (the flutter pair alone, which can be far "
            f"off), or paper where the far field truncates the wake (docs/rom_method.md, section 2)")


@dataclass(frozen=True)
class Outputs:
    """The recorded quantities of a march or a projection, named as analysis.runs.LcoRun's:
    q (N, 3) = (xi, alpha, delta), qd their tau-derivatives, v, power = chi v^2 / r."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    v: np.ndarray
    power: np.ndarray


def outputs(system: CoupledSystem, t: np.ndarray, y: np.ndarray, basis: Basis) -> Outputs:
    """Reconstruction of q, q', v (and the power) from reduced coordinates y (rows)."""
    s = basis.states(y, system.structure_indices())
    return Outputs(t=np.asarray(t, dtype=float), q=s[:, 0:3], qd=s[:, 3:6], v=s[:, 6], power=system.power(s[:, 6]))


def project_history(system: CoupledSystem, basis: Basis, t: np.ndarray, X: np.ndarray) -> Outputs:
    """What the basis represents of a full-model history X (rows x(t), all n states):
    the outputs of x_e + V W (x - x_e).  For a flow model, march with record=basis.coordinates
    and call ``outputs`` on the recorded y instead of keeping every state."""
    return outputs(system, t, basis.coordinates(X), basis)
