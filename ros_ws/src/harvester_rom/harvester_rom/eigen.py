"""Right and left eigenvectors of the coupled Jacobian, biorthonormal (paper section 3).

For A = dF/dx at the equilibrium, A phi_i = lambda_i phi_i and psi_i^H A = lambda_i psi_i^H.
Each right vector is scaled to unit 2-norm and each left vector so that

    phi_i <- phi_i / |phi_i|,      psi_i <- psi_i / conj(psi_i^H phi_i),      so  psi_i^H phi_i = 1,

and distinct eigenvalues then give Psi^H Phi = I (docs/rom_method.md, section 1).  Any normalisation of
phi gives the same reduced model; this one makes the basis reproducible.

One representative is kept per conjugate pair, the member with Im lambda > 0 (a pair returned only
by its Im < 0 member is conjugated); a real eigenvalue (|Im lambda| <= real_imag max(1, |lambda|))
keeps real vectors (rotated by the phase of the largest entry of phi, then the imaginary round-off
dropped).

The eigen-solver is pluggable: any callable ``eigensolver(system) -> (lam, Phi, Psi)`` returning
eigenvalues with right and left eigenvectors as columns (Psi in any scaling, paired with Phi column
by column; a NaN column marks an unpaired left vector and drops that mode).  The default is the
dense solve of the whole spectrum (aero_struct.stability.dense_eigensolver); the aerodynamic model's
eigen-analysis makes the one that suits it (the flow model's shift-invert solver returns the modes
near given shifts only: euler_flow.spectrum.FlowEigen.eigensolver).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from aero_struct.coupled import CoupledSystem
from aero_struct.stability import REAL_IMAG, dense_eigensolver

#: eigensolver(system) -> (lam, Phi, Psi): eigenvalues, right and left eigenvectors (columns); the
#: aerodynamic model's eigen_analysis().eigensolver(...) makes one (aero_struct.aero_model).
Eigensolver = Callable[[CoupledSystem], tuple[np.ndarray, np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class Eigenpairs:
    """Biorthonormal eigenvectors at one U*: column i of phi and psi belongs to lam[i], one per
    conjugate pair (Im lam >= 0), psi_i^H phi_i = 1, |phi_i| = 1; is_real marks real modes."""

    ustar: float
    lam: np.ndarray
    phi: np.ndarray
    psi: np.ndarray
    is_real: np.ndarray

    @property
    def n_modes(self) -> int:
        return self.lam.size

    def complete(self, columns=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(lam, Phi, Psi) of the chosen columns with the conjugate of every pair appended."""
        k = np.arange(self.n_modes) if columns is None else np.asarray(columns, dtype=int)
        pairs = k[~self.is_real[k]]
        lam = np.r_[self.lam[k], np.conj(self.lam[pairs])]
        phi = np.hstack([self.phi[:, k], np.conj(self.phi[:, pairs])])
        psi = np.hstack([self.psi[:, k], np.conj(self.psi[:, pairs])])
        return lam, phi, psi

    def biorthonormality_error(self, columns=None) -> float:
        """max |Psi^H Phi - I| over the chosen modes with their conjugates."""
        _, phi, psi = self.complete(columns)
        return float(np.abs(psi.conj().T @ phi - np.eye(phi.shape[1])).max())


def eigenpairs(system: CoupledSystem, eigensolver: Eigensolver | None = None,
               real_imag: float = REAL_IMAG) -> Eigenpairs:
    """Normalised, biorthonormal eigenpairs of the system's Jacobian (module doc)."""
    lam, phi, psi = (eigensolver or dense_eigensolver)(system)
    lam = np.asarray(lam, dtype=complex)
    phi = np.asarray(phi, dtype=complex)
    psi = np.asarray(psi, dtype=complex)
    ok = np.all(np.isfinite(psi), axis=0) & np.all(np.isfinite(phi), axis=0)
    lam, phi, psi = lam[ok], phi[:, ok], psi[:, ok]

    real = np.abs(lam.imag) <= real_imag * np.maximum(1.0, np.abs(lam))
    # one member per pair: Im > 0, or the conjugate of an Im < 0 member whose partner is absent
    neg = np.flatnonzero(~real & (lam.imag < 0.0))
    pos = lam[~real & (lam.imag > 0.0)]
    lonely = [k for k in neg if pos.size == 0 or
              np.abs(pos - np.conj(lam[k])).min() > 1e-6 * max(1.0, abs(lam[k]))]
    lam[lonely], phi[:, lonely], psi[:, lonely] = np.conj(lam[lonely]), np.conj(phi[:, lonely]), np.conj(psi[:, lonely])
    keep = real | (lam.imag > 0.0)
    lam, phi, psi, real = lam[keep], phi[:, keep], psi[:, keep], real[keep]

    phi = phi / np.linalg.norm(phi, axis=0)
    # real modes: rotate phi by the phase of its largest entry so that it is real
    big = phi[np.abs(phi).argmax(axis=0), np.arange(phi.shape[1])]
    phi = phi * np.where(real, np.conj(big) / np.abs(big), 1.0)
    psi = psi / np.conj(np.einsum("ij,ij->j", psi.conj(), phi))
    lam = np.where(real, lam.real + 0j, lam)
    phi[:, real] = phi[:, real].real
    psi[:, real] = psi[:, real].real
    order = np.argsort(-lam.real, kind="stable")
    return Eigenpairs(ustar=float(system.ustar), lam=lam[order], phi=phi[:, order], psi=psi[:, order],
                      is_real=real[order])
