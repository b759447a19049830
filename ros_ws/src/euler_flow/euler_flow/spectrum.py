"""Spectra of the coupled flow model by shift-invert Arnoldi (ARPACK, scipy eigs mode 3) on the
bordered operators of shift_invert.py.

About each shift sigma the k eigenvalues nearest to it are found; the left eigenvectors come from
the same iteration on the adjoint operator (eigenvalues conj(lambda)) and are paired to the right
ones by eigenvalue, then scaled so that psi^H phi = 1.  The default shifts are on the imaginary axis
at the uncoupled structural frequencies (omega/U*, 1/U*, omega_delta/U*) (per unit tau).  In tau
units the flow block does not depend on U*, so the factorisation of each shift is made once and
serves every U* and every transducer (FlowEigen).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse.linalg as spla

from aero_struct.coupled import CoupledSystem
from aero_struct.section import FREEDOMS, stiffness_diagonal
from aero_struct.stability import REAL_IMAG, Mode, modes_from_eigenvectors

from .shift_invert import ShiftedFlow, ShiftInvert

#: Eigenvalues within this distance (relative to max(1, |lambda|)) of each other are one mode.
SAME_MODE = 1e-7


def uncoupled_frequencies(system: CoupledSystem) -> np.ndarray:
    """sqrt(k_j) = (omega/U*, 1/U*, omega_delta/U*): the in-vacuo frequency of each freedom alone."""
    return np.sqrt(stiffness_diagonal(system.section, system.ustar))



def _start_vector(n: int, seed: int = 0) -> np.ndarray:
    """A fixed, deterministic ARPACK starting vector (results do not depend on a random draw)."""
    rng = np.random.default_rng(seed)
    return (rng.standard_normal(n) + 1j * rng.standard_normal(n)) / np.sqrt(2 * n)


def _arnoldi(op: spla.LinearOperator, sigma: complex, k: int, ncv: int | None, tol: float, vectors: bool, v0):
    n = op.shape[0]
    ncv = min(n - 1, ncv if ncv is not None else max(2 * k + 1, 20))
    dummy = spla.LinearOperator((n, n), matvec=lambda x: x, dtype=complex)  # A itself is never applied in mode 3
    return spla.eigs(dummy, k=k, sigma=sigma, OPinv=op, which="LM", ncv=ncv, tol=tol,
                     v0=v0 if v0 is not None else _start_vector(n), return_eigenvectors=vectors)


def _unique(lam: np.ndarray) -> np.ndarray:
    """Indices of lam without repeats (eigenvalues found from two shifts)."""
    keep = []
    for k in np.argsort(-lam.real):
        if all(abs(lam[k] - lam[j]) > SAME_MODE * max(1.0, abs(lam[k])) for j in keep):
            keep.append(k)
    return np.array(keep, dtype=int)


@dataclass
class Spectrum:
    """Eigenvalues found about the shifts, with right (and optionally left) eigenvectors (columns)."""

    eigenvalues: np.ndarray
    right: np.ndarray | None = None
    left: np.ndarray | None = None
    shifts: tuple = ()
    solves: int = 0  # applications of the shift-invert operators (one complex flow solve each)


class FlowEigen:
    """Shift-invert eigen-analysis of coupled systems on one EulerFlow (any U*, any transducer).

    The factorisation of R_w - sigma I for each shift is kept (ShiftedFlow) and reused by every
    system at that shift, so a flutter search pays one complex factorisation per shift in all.
    k eigenvalues are sought about each shift (ARPACK, ncv Lanczos/Arnoldi vectors, tol).
    """

    def __init__(self, flow, k: int = 8, ncv: int | None = None, tol: float = 1e-12, keep: int | None = None):
        """keep: at most this many shifts' factorisations are kept, the least recently used dropped
        first (None: all)."""
        self.flow, self.k, self.ncv, self.tol, self.keep = flow, k, ncv, tol, keep
        self._shifted: dict[complex, ShiftedFlow] = {}
        self._v0: dict[complex, np.ndarray] = {}
        self.factorisations = 0

    def shifted(self, sigma: complex) -> ShiftedFlow:
        key = complex(np.round(complex(sigma).real, 14), np.round(complex(sigma).imag, 14))
        if key not in self._shifted:
            self._shifted[key] = ShiftedFlow(self.flow, key)
            self.factorisations += 1
        self._shifted[key] = self._shifted.pop(key)  # the most recently used last
        while self.keep is not None and len(self._shifted) > self.keep:
            self._shifted.pop(next(iter(self._shifted)))
        return self._shifted[key]

    def kept_near(self, sigma: complex, rel: float) -> complex:
        """A shift already factorised within rel |sigma| of sigma (the nearest), else sigma."""
        near = [z for z in self._shifted if abs(z - sigma) <= rel * abs(sigma)]
        return min(near, key=lambda z: abs(z - sigma)) if near else complex(sigma)

    def default_shifts(self, system: CoupledSystem) -> tuple[complex, ...]:
        """i sqrt(k_j) for plunge, pitch and flap at the system's U*."""
        return tuple(1j * w for w in uncoupled_frequencies(system))

    def spectrum(self, system: CoupledSystem, shifts=None, *, vectors: bool = False, left: bool = False,
                 k: int | None = None, warm_start: bool = False, v0: np.ndarray | None = None) -> Spectrum:
        """Eigenvalues of the coupled Jacobian near each shift (merged, least stable first).

        vectors: also the right eigenvectors; left: also the left ones (adjoint Arnoldi on the same
        factorisation, paired by eigenvalue, biorthonormal psi^H phi = 1).  warm_start: start
        ARPACK at each shift from the leading Ritz vector of the previous call at that shift;
        v0: start it from this vector instead (an eigenvector known from elsewhere).
        """
        shifts = self.default_shifts(system) if shifts is None else tuple(complex(s) for s in shifts)
        k = self.k if k is None else k
        lam_all, right_all, left_all = [], [], []
        solves = 0
        for sigma in shifts:
            sf = self.shifted(sigma)
            op = ShiftInvert(system, sf)
            start = v0 if v0 is not None else (self._v0.get(sf.sigma) if warm_start else None)
            want_vec = vectors or left or warm_start
            out = _arnoldi(op.operator(), sf.sigma, k, self.ncv, self.tol, want_vec, start)
            lam, phi = (out if want_vec else (out, None))
            if warm_start:
                self._v0[sf.sigma] = phi[:, np.argmax(lam.real)].copy()
            if left:
                mu, psi = _arnoldi(op.operator(adjoint=True), np.conj(sf.sigma), k, self.ncv, self.tol, True, None)
                psi_p = pair_left(lam, phi, np.conj(mu), psi)
                left_all.append(psi_p)
            lam_all.append(lam)
            if vectors or left:
                right_all.append(phi)
            solves += op.solves
        lam = np.concatenate(lam_all)
        # ARPACK works in complex arithmetic: a real eigenvalue comes back with Im ~ 1e-14
        lam = np.where(np.abs(lam.imag) <= REAL_IMAG * np.maximum(1.0, np.abs(lam)), lam.real + 0j, lam)
        keep = _unique(lam)
        res = Spectrum(eigenvalues=lam[keep], shifts=shifts, solves=solves)
        if vectors or left:
            res.right = np.hstack(right_all)[:, keep]
        if left:
            res.left = np.hstack(left_all)[:, keep]
        return res

    def eigenvalues(self, system: CoupledSystem, shifts=None) -> np.ndarray:
        return self.spectrum(system, shifts).eigenvalues

    def modes(self, system: CoupledSystem, shifts=None, k: int | None = None) -> list[Mode]:
        """Modes near the shifts as aero_struct.stability.Mode, least stable first (paper Table 1)."""
        s = self.spectrum(system, shifts, vectors=True, left=True, k=k)
        return modes_from_eigenvectors(system, s.eigenvalues, s.left, s.right, real_imag=REAL_IMAG)

    def as_spectrum(self, shifts=None, *, warm_start: bool = True):
        """A callable system -> eigenvalues about the shifts, the ``spectrum=`` hook of
        aero_struct.stability.flutter_boundary."""
        def f(system):
            return self.spectrum(system, shifts, warm_start=warm_start).eigenvalues
        return f

    def eigensolver(self, shifts=None, transducer_pole: bool = False, freedoms: tuple[str, ...] = FREEDOMS):
        """system -> (lam, Phi, Psi), the eigensolver of the reduced model's basis
        (harvester_rom.eigen.eigenpairs): spectrum(..., vectors=True, left=True) about the shifts,
        by default the uncoupled frequencies of the named freedoms (all three; the reduced model
        leaves out the flap's, 0.57i at U* = 7, unless its basis holds the flap pair: about it ARPACK
        finds the flap pair and the flow's fast modes, none of them eligible), plus the real shift
        -1/(U* r) of the transducer pole when transducer_pole (the bases +electrical and +all need
        it).  The factorisations of the shifts are kept across the calls."""
        unknown = set(freedoms) - set(FREEDOMS)
        if shifts is None and (unknown or not freedoms):
            raise ValueError(f"freedoms must be a non-empty subset of {FREEDOMS}, got {freedoms}")

        def solve(system: CoupledSystem):
            if shifts is None:
                sh = tuple(z for z, f in zip(self.default_shifts(system), FREEDOMS) if f in freedoms)
            else:
                sh = tuple(shifts)
            if transducer_pole and system.j is not None:
                sh = sh + (complex(-system.decay_rate),)
            s = self.spectrum(system, sh, vectors=True, left=True)
            return s.eigenvalues, s.right, s.left

        return solve

def pair_left(lam: np.ndarray, phi: np.ndarray, lam_left: np.ndarray, psi: np.ndarray) -> np.ndarray:
    """Left eigenvectors ordered like lam (nearest eigenvalue), scaled to psi^H phi = 1.

    A right eigenvalue with no left partner within SAME_MODE gets a NaN column."""
    out = np.full_like(phi, np.nan)
    for k, z in enumerate(lam):
        d = np.abs(lam_left - z)
        j = int(np.argmin(d))
        if d[j] <= 1e-6 * max(1.0, abs(z)):
            p = psi[:, j]
            out[:, k] = p / np.conj(np.vdot(p, phi[:, k]))
    return out


