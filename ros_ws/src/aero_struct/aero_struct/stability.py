"""Eigen-analysis of the coupled Jacobian and the linear flutter boundary.

The flutter target is the least stable oscillatory eigenvalue of A = dF/dx at the
equilibrium: the largest real part among eigenvalues with |Im| > 1e-3 (docs/strip_theory.md).
The boundary is bracketed by a scan in U* and refined by the Illinois rule (regula falsi that
halves the retained end's value).  DenseEigenAnalysis is the eigen-analysis of a small model
(AeroModel.eigen_analysis): the dense solve of the whole spectrum; the flow model has its own
(euler_flow.eigen_analysis), which plugs its spectra into the same search.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from .coupled import CoupledSystem

#: Eigenvalues with |Im| above this are oscillatory (per unit tau).
IMAG_MIN = 1e-3
#: |Im lambda| <= REAL_IMAG max(1, |lambda|) counts as a real eigenvalue: dense LAPACK returns exact
#: zeros; ARPACK in complex arithmetic (the flow model's spectra) leaves about 1e-14.
REAL_IMAG = 1e-9


@dataclass(frozen=True)
class Mode:
    """One eigenvalue (one of a conjugate pair, Im >= 0) with its mechanism.

    shares: share of plunge, pitch and flap in the structural part of the right
    eigenvector, |q_i|^2 / sum |q|^2 (q' = lambda q, so q' adds nothing); zero for a
    mode with no structural motion.
    participation: scale-free participation of the structural (q, q'), aerodynamic
    (w) and electrical (v) states, sum over the group of |psi_i^* phi_i| / sum over all
    (psi the left eigenvector); kind is the group that participates most.
    """

    eigenvalue: complex
    type: str
    kind: str
    shares: tuple[float, float, float]
    participation: dict[str, float]

    def as_dict(self) -> dict:
        return {
            "real": float(self.eigenvalue.real),
            "imag": float(self.eigenvalue.imag),
            "type": self.type,
            "kind": self.kind,
            "share_plunge": self.shares[0],
            "share_pitch": self.shares[1],
            "share_flap": self.shares[2],
            "participation": self.participation,
        }


def dense_eigensolver(system: CoupledSystem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every eigenvalue of the dense coupled Jacobian at the equilibrium with its right and left
    eigenvectors (columns; scipy.linalg.eig): (lam, Phi, Psi)."""
    A = system.equilibrium_jacobian()
    if sp.issparse(A):
        A = A.toarray()
    lam, vl, vr = sla.eig(A, left=True, right=True)
    return lam, vr, vl


def modes(system: CoupledSystem) -> list[Mode]:
    """All modes of the dense coupled Jacobian at equilibrium, least stable first."""
    lam, right, left = dense_eigensolver(system)
    return modes_from_eigenvectors(system, lam, left, right)


def modes_from_eigenvectors(system: CoupledSystem, lam: np.ndarray, left: np.ndarray, right: np.ndarray,
                            real_imag: float = 0.0) -> list[Mode]:
    """Mode objects from eigenvalues with their left and right eigenvectors (columns), one per
    eigenvalue with Im >= -real_imag; |Im| <= real_imag counts as real.  Least stable first."""
    out = []
    for k in np.flatnonzero(lam.imag >= -real_imag):
        phi = right[:, k]
        part = np.abs(left[:, k].conj() * phi)
        part /= part.sum()
        groups = {
            "structural": float(part[0:6].sum()),
            "aerodynamic": float(part[system.iw].sum()),
            "electrical": float(part[system.iv]),
        }
        q2 = np.abs(phi[0:3]) ** 2
        shares = tuple(float(s) for s in (q2 / q2.sum() if q2.sum() > 1e-20 else np.zeros(3)))
        out.append(
            Mode(
                eigenvalue=complex(lam[k]),
                type="pair" if abs(lam[k].imag) > real_imag else "real",
                kind=max(groups, key=groups.get),
                shares=shares,
                participation=groups,
            )
        )
    out.sort(key=lambda m: -m.eigenvalue.real)
    return out


def match_one_to_one(found, targets, max_rel: float = math.inf) -> dict[int, int]:
    """{index in found: index in targets}, each target matched to at most one of found, the nearest
    pairs |found - target| first, none farther than max_rel |target|."""
    cand = sorted((abs(z - e), i, j) for i, z in enumerate(found) for j, e in enumerate(targets))
    out, used = {}, set()
    for d, i, j in cand:
        if d <= max_rel * abs(targets[j]) and i not in out and j not in used:
            out[i] = j
            used.add(j)
    return out


def leading_oscillatory(eigenvalues: np.ndarray, imag_min: float = IMAG_MIN) -> complex:
    """The least stable eigenvalue with Im > imag_min (the flutter target)."""
    osc = eigenvalues[eigenvalues.imag > imag_min]
    if osc.size == 0:
        raise ValueError("the spectrum has no oscillatory eigenvalue")
    return complex(osc[np.argmax(osc.real)])


@dataclass(frozen=True)
class FlutterResult:
    ustar_f: float | None
    omega_f: float | None
    eigenvalue: complex | None
    spectra: int
    u_range: tuple[float, float]
    message: str = ""
    search: dict = field(default_factory=dict)  # how a search other than the scan found it (its figures)

    def as_dict(self) -> dict:
        out = {
            "ustar_f": self.ustar_f,
            "omega_f": self.omega_f,
            "spectra": self.spectra,
            "u_range": list(self.u_range),
            "message": self.message,
        }
        if self.search:
            out["search"] = dict(self.search)
        return out


def flutter_boundary(
    system_at: Callable[[float], CoupledSystem],
    u_lo: float = 3.0,
    u_hi: float = 12.0,
    du: float = 0.1,
    tol: float = 1e-10,
    max_iter: int = 200,
    spectrum: Callable | None = None,
) -> FlutterResult:
    """Lowest U* in [u_lo, u_hi] at which the least stable oscillatory mode crosses Re = 0.

    Scan in steps du for the first sign change of g(U*) = Re(leading oscillatory
    eigenvalue), then the Illinois rule until successive estimates differ by < tol.
    spectrum: optional callable system -> eigenvalues (e.g. the flow model's shift-invert
    eigenvalues); by default all eigenvalues of the dense Jacobian.
    """
    count = 0

    def g(u: float) -> tuple[float, complex]:
        nonlocal count
        count += 1
        sys = system_at(u)
        if spectrum is not None:
            ev = spectrum(sys)
        else:
            ev = np.linalg.eigvals(sys.A if sys.A is not None else sys.jacobian(sys.equilibrium()))
        lam = leading_oscillatory(ev)
        return lam.real, lam

    n = int(round((u_hi - u_lo) / du))
    grid = np.linspace(u_lo, u_hi, n + 1)
    a = grid[0]
    fa, _ = g(a)
    if fa > 0.0:
        return FlutterResult(None, None, None, count, (u_lo, u_hi), f"already unstable at U* = {u_lo:g}")
    b = fb = None
    for u in grid[1:]:
        fu, _ = g(u)
        if fu > 0.0:
            b, fb = u, fu
            break
        a, fa = u, fu
    if b is None:
        return FlutterResult(None, None, None, count, (u_lo, u_hi), f"no flutter for U* in [{u_lo:g}, {u_hi:g}]")

    side = 0
    c_old = None
    c = a
    for _ in range(max_iter):
        if fa == 0.0:
            c = a
            break
        c = (a * fb - b * fa) / (fb - fa)
        fc, _ = g(c)
        if fc == 0.0 or (c_old is not None and abs(c - c_old) < tol) or (b - a) < tol:
            break
        c_old = c
        if fc * fb > 0.0:
            b, fb = c, fc
            if side == -1:
                fa *= 0.5
            side = -1
        else:
            a, fa = c, fc
            if side == +1:
                fb *= 0.5
            side = +1
    _, lam = g(c)
    return FlutterResult(float(c), float(lam.imag), lam, count, (u_lo, u_hi))


class DenseEigenAnalysis:
    """The eigen-analysis of a small model (AeroModel.eigen_analysis): every eigenvalue of the dense
    coupled Jacobian, whatever the shifts a caller names."""

    #: the flutter scan (low, high, step) in U*: a spectrum costs a fraction of a millisecond
    scan = (3.0, 12.0, 0.1)

    def __init__(self, aero):
        self.aero = aero

    def flutter_boundary(self, section, transducer, u_lo: float, u_hi: float, du: float) -> FlutterResult:
        """flutter_boundary on the dense spectra, to 1e-10 in U*."""
        return flutter_boundary(lambda u: CoupledSystem(section, transducer, self.aero, u), u_lo, u_hi, du)

    def mode_table(self, system: CoupledSystem) -> list[Mode]:
        """Every mode of the coupled Jacobian (the paper's Table 1 holds the structural ones)."""
        return modes(system)

    def eigensolver(self, freedoms=None, transducer_pole: bool = False, real_modes: bool = False,
                    pairs: int = 2, widen: int = 1) -> Callable:
        """The eigen-solver of the reduced model's basis: the dense solve (it finds every mode, the
        flap pair, the real modes and the transducer pole among them, so the arguments change nothing)."""
        return dense_eigensolver
