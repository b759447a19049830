"""Eigen-analysis of the coupled flow model by shift-invert Arnoldi with a bordered solve.

The coupled Jacobian at the equilibrium, in the order x = (s, w) with s = (q, q', v) the seven
structural and electrical unknowns and w the flow, is

  J = [[A_ss, B], [C, R_w]],   B = rows q'' of M^-1 f_w,   C = columns (q, q') of (R_q, R_qd),

and in tau units R_w, R_q, R_qd, f_w and M do not depend on U*: only the 7 x 7 block A_ss does
(stiffness, transducer coupling kappa, decay lambda).  A shift-invert solve (J - sigma I) x = b
is therefore done against one factorisation of the flow block Z = R_w - sigma I per shift,
reused for every U*, through the Schur complement on the structural unknowns:

  y   = Z^-1 b_w,
  S   = A_ss - sigma I - B Z^-1 C          (7 x 7; Z^-1 C: six solves per shift, once),
  x_s = S^-1 (b_s - B y),     x_w = y - (Z^-1 C) x_s,

and the adjoint solve (J - sigma I)^H x = b from the same factor (SuperLU trans='H'):

  y = Z^-H b_w,   x_s = S^-H (b_s - C^H y),   x_w = y - (Z^-H B^H) x_s.

One application of either operator costs one complex flow solve.  ARPACK (scipy eigs, mode 3)
runs on these operators about each shift; the left eigenvectors come from the same iteration on
the adjoint operator (eigenvalues conj(lambda)) and are paired to the right ones by eigenvalue,
then scaled so that psi^H phi = 1.  The shifts are on the imaginary axis at the uncoupled
structural frequencies (omega/U*, 1/U*, omega_delta/U*) (per unit tau).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from aero_struct.coupled import CoupledSystem
from aero_struct.stability import Mode, modes_from_eigenvectors
from aero_struct.structure import stiffness_diagonal

#: Eigenvalues within this distance (relative to max(1, |lambda|)) of each other are one mode.
SAME_MODE = 1e-7
#: |Im lambda| below this is a real eigenvalue (ARPACK in complex arithmetic leaves ~1e-14).
REAL_IMAG = 1e-9


def structural_indices(system: CoupledSystem) -> np.ndarray:
    """Indices of s = (q, q', v) in x = (q, q', w, v)."""
    return np.r_[0:6, system.iv]


def uncoupled_frequencies(system: CoupledSystem) -> np.ndarray:
    """sqrt(k_j) = (omega/U*, 1/U*, omega_delta/U*): the in-vacuo frequency of each freedom alone."""
    return np.sqrt(stiffness_diagonal(system.section, system.ustar))


class ShiftedFlow:
    """The U*-independent part of one shift sigma: LU of Z = R_w - sigma I, Z^-1 C, Z^-H f_w^H."""

    def __init__(self, flow, sigma: complex):
        self.sigma = complex(sigma)
        b = flow.jacobian_blocks(flow.w_s, np.zeros(3), np.zeros(3))
        n = flow.n
        Z = (sp.csc_matrix(b["R_w"], dtype=complex) - self.sigma * sp.identity(n, dtype=complex, format="csc")).tocsc()
        self.lu = flow.flow_factor(Z)
        self.C = np.hstack([b["R_q"], b["R_qd"]]).astype(complex)  # (n, 6)
        self.f_w = sp.csr_matrix(b["f_w"], dtype=complex)  # (3, n)
        self.ZiC = self.lu.solve(self.C)  # (n, 6)
        self._ZiH_fwH = None
        self.G = self.f_w @ self.ZiC  # f_w Z^-1 C, (3, 6)
        self.solves = 6
        self.n = n

    @property
    def ZiH_fwH(self) -> np.ndarray:
        """Z^-H f_w^H (n, 3), for the adjoint solves only (made on first use)."""
        if self._ZiH_fwH is None:
            self._ZiH_fwH = self.lu.solve(np.ascontiguousarray(self.f_w.conj().T.toarray()), trans="H")
            self.solves += 3
        return self._ZiH_fwH


def structural_block(system: CoupledSystem) -> np.ndarray:
    """A_ss (7 x 7) of the coupled Jacobian at the equilibrium, rows/columns (q, q', v)."""
    b = system.aero.jacobian_blocks(system.aero.equilibrium(), np.zeros(3), np.zeros(3))
    a_q, a_qd, a_v, v_qd = system.dyn.blocks(np.zeros(3), b["f_q"], b["f_qd"])
    A = np.zeros((7, 7))
    A[0:3, 3:6] = np.eye(3)
    A[3:6, 0:3], A[3:6, 3:6], A[3:6, 6] = a_q, a_qd, a_v
    A[6, 3:6] = v_qd
    A[6, 6] = -system.lam
    return A


class ShiftInvert:
    """(J - sigma I)^-1 and (J - sigma I)^-H of one coupled system, bordered on a ShiftedFlow."""

    def __init__(self, system: CoupledSystem, shifted: ShiftedFlow):
        self.system, self.sf = system, shifted
        self.s_idx = structural_indices(system)
        self.iw = system.iw
        self.n = system.n
        self.Minv = system.dyn.Minv
        S = structural_block(system).astype(complex) - shifted.sigma * np.eye(7)
        S[3:6, 0:6] -= self.Minv @ shifted.G
        self.S = S
        self.Sinv = np.linalg.inv(S)
        self.SinvH = self.Sinv.conj().T
        self.solves = 0

    def solve(self, b: np.ndarray) -> np.ndarray:
        """x = (J - sigma I)^-1 b (module docstring)."""
        sf = self.sf
        b = np.asarray(b, dtype=complex)
        y = sf.lu.solve(b[self.iw])
        rs = b[self.s_idx].copy()
        rs[3:6] -= self.Minv @ (sf.f_w @ y)
        xs = self.Sinv @ rs
        x = np.empty(self.n, dtype=complex)
        x[self.s_idx] = xs
        x[self.iw] = y - sf.ZiC @ xs[0:6]
        self.solves += 1
        return x

    def solve_h(self, b: np.ndarray) -> np.ndarray:
        """x = (J - sigma I)^-H b (module docstring)."""
        sf = self.sf
        b = np.asarray(b, dtype=complex)
        y = sf.lu.solve(np.ascontiguousarray(b[self.iw]), trans="H")
        rs = b[self.s_idx].copy()
        rs[0:6] -= sf.C.conj().T @ y
        xs = self.SinvH @ rs
        x = np.empty(self.n, dtype=complex)
        x[self.s_idx] = xs
        x[self.iw] = y - sf.ZiH_fwH @ (self.Minv.conj().T @ xs[3:6])
        self.solves += 1
        return x

    def operator(self, adjoint: bool = False) -> spla.LinearOperator:
        f = self.solve_h if adjoint else self.solve
        return spla.LinearOperator((self.n, self.n), matvec=f, dtype=complex)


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

    def __init__(self, flow, k: int = 8, ncv: int | None = None, tol: float = 1e-12):
        self.flow, self.k, self.ncv, self.tol = flow, k, ncv, tol
        self._shifted: dict[complex, ShiftedFlow] = {}
        self._v0: dict[complex, np.ndarray] = {}
        self.factorisations = 0

    def shifted(self, sigma: complex) -> ShiftedFlow:
        key = complex(np.round(complex(sigma).real, 14), np.round(complex(sigma).imag, 14))
        if key not in self._shifted:
            self._shifted[key] = ShiftedFlow(self.flow, key)
            self.factorisations += 1
        return self._shifted[key]

    def default_shifts(self, system: CoupledSystem) -> tuple[complex, ...]:
        """i sqrt(k_j) for plunge, pitch and flap at the system's U*."""
        return tuple(1j * w for w in uncoupled_frequencies(system))

    def spectrum(self, system: CoupledSystem, shifts=None, *, vectors: bool = False, left: bool = False,
                 k: int | None = None, warm_start: bool = False) -> Spectrum:
        """Eigenvalues of the coupled Jacobian near each shift (merged, least stable first).

        vectors: also the right eigenvectors; left: also the left ones (adjoint Arnoldi on the same
        factorisation, paired by eigenvalue, biorthonormal psi^H phi = 1).  warm_start: start
        ARPACK at each shift from the leading Ritz vector of the previous call at that shift.
        """
        shifts = self.default_shifts(system) if shifts is None else tuple(complex(s) for s in shifts)
        k = self.k if k is None else k
        lam_all, right_all, left_all = [], [], []
        solves = 0
        for sigma in shifts:
            sf = self.shifted(sigma)
            op = ShiftInvert(system, sf)
            v0 = self._v0.get(sf.sigma) if warm_start else None
            want_vec = vectors or left or warm_start
            out = _arnoldi(op.operator(), sf.sigma, k, self.ncv, self.tol, want_vec, v0)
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

    def as_spectrum(self, shifts=None, *, vectors: bool = False, warm_start: bool = True):
        """A callable system -> eigenvalues (vectors False) or (eigenvalues, left, right), the
        ``spectrum=`` hook of aero_struct.stability.flutter_boundary and modes."""
        if vectors:
            def f(system):
                s = self.spectrum(system, shifts, vectors=True, left=True)
                return s.eigenvalues, s.left, s.right
        else:
            def f(system):
                return self.spectrum(system, shifts, warm_start=warm_start).eigenvalues
        return f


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



def coalescence_shift(system: CoupledSystem) -> complex:
    """i (omega_xi + omega_alpha) / 2 at the system's U*: between the uncoupled plunge and pitch
    frequencies, where the bending-torsion flutter pair lives (paper Table 2: 0.084 at U* = 6.3
    between 0.032 and 0.159)."""
    w = uncoupled_frequencies(system)
    return 0.5j * (w[0] + w[1])


#: the verification spectrum of flutter_boundary: modes per shift, Arnoldi vectors, tolerance
VERIFY_K, VERIFY_NCV, VERIFY_TOL = 3, 14, 1e-8


def flutter_boundary(
    flow,
    section,
    transducer,
    u_lo: float = 5.5,
    u_hi: float = 10.0,
    du: float = 0.5,
    tol: float = 1e-6,
    *,
    shifts=None,
    u_ref: float | None = None,
    k: int = 4,
    ncv: int | None = 20,
    verify: bool = True,
    eigen: FlowEigen | None = None,
):
    """Linear flutter boundary of the flow model: aero_struct.stability.flutter_boundary (scan in
    du, then the Illinois rule to tol in U*) on shift-invert eigenvalues.

    The shifts are held fixed over the whole search, so the factorisation of R_w - sigma I and the
    solves Z^-1 C of each shift are made once, and each spectrum costs only its Arnoldi solves
    (ARPACK restarted at each shift from the previous leading Ritz vector).  Default: the one shift
    coalescence_shift at u_ref (default the scan's start), with the k eigenvalues nearest to it.
    verify: at the boundary found, the modes nearest the three uncoupled structural frequencies
    (VERIFY_K about each, ARPACK tolerance VERIFY_TOL: only the sign of their damping matters) must
    not include an oscillatory one less stable than the one found (else the result says so).  About
    the search's own shift nothing is less stable, by construction.
    """
    from dataclasses import replace

    from aero_struct.stability import flutter_boundary as _boundary

    fe = eigen if eigen is not None else FlowEigen(flow, k=k, ncv=ncv, tol=1e-10)
    if shifts is None:
        shifts = (coalescence_shift(CoupledSystem(section, transducer, flow, u_lo if u_ref is None else u_ref)),)
    res = _boundary(lambda u: CoupledSystem(section, transducer, flow, u), u_lo, u_hi, du, tol,
                    spectrum=fe.as_spectrum(shifts, warm_start=True))
    if verify and res.ustar_f is not None:
        at = CoupledSystem(section, transducer, flow, res.ustar_f)
        check = FlowEigen(flow, k=VERIFY_K, ncv=VERIFY_NCV, tol=VERIFY_TOL)
        full = check.spectrum(at, check.default_shifts(at)).eigenvalues
        osc = full[(full.imag > 1e-3) & (np.abs(full - res.eigenvalue) > 1e-6)]
        if osc.size and osc.real.max() > 1e-8:
            worst = osc[np.argmax(osc.real)]
            res = replace(res, message=f"another oscillatory mode is unstable at the boundary: {worst:.6g}")
    return res


#: Scale-free structural participation above which a mode carries the structure (the flow's convected
#: modes have < 1e-3; the coupled pairs of Table 1 have 0.02 to 0.95, measured on 96x32).
STRUCTURAL_MIN = 0.02


def mode_table(system: CoupledSystem, eigen=None, *, n_structural: int = 8, structural_min: float = STRUCTURAL_MIN,
               k: int = 10, ncv: int | None = 40) -> list[Mode]:
    """The data of the paper's Table 1: the least damped structural modes, then the transducer pole.

    Modes come from shift-invert Arnoldi about the uncoupled structural frequencies and, with a
    transducer, about -1/(U* r) on the real axis.  A mode is structural when its scale-free
    structural participation sum_{i in q, q'} |psi_i^* phi_i| / sum_i |psi_i^* phi_i| is at least
    structural_min; the transducer pole is the real mode of largest electrical participation.
    Returns at most n_structural structural modes (least damped first) plus the pole.
    """
    fe = eigen if eigen is not None else FlowEigen(system.aero, k=k, ncv=ncv, tol=1e-10)
    shifts = fe.default_shifts(system)
    if system.transducer.j is not None:
        shifts = (*shifts, complex(-system.lam))
    ms = fe.modes(system, shifts)
    table = [m for m in ms if m.participation["structural"] >= structural_min][:n_structural]
    if system.transducer.j is not None:
        real = [m for m in ms if m.type == "real"]
        if real:
            pole = max(real, key=lambda m: m.participation["electrical"])
            if pole not in table:
                table.append(pole)
    return table
