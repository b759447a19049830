"""The flow model's flutter boundary as a Hopf point, solved on the seven structural unknowns.

In the order x = (s, w), s = (q, q', v), the coupled Jacobian at the equilibrium is
J(U*) = [[A_ss(U*), B], [C, R_w]] (shift_invert.py); in tau units only the 7 x 7 block A_ss
depends on U*.  Eliminating the flow, w = -(R_w - lambda I)^-1 C s, from (J - lambda I) x = 0
leaves the section's exact flutter equation

    T(lambda, U*) s = 0,    T = A_ss(U*) - lambda I - E Minv H(lambda) P,
    H(lambda) = f_w (R_w - lambda I)^-1 C                                        (3 x 6),

H the generalised loads' response to the motion (q, q') at the complex frequency lambda, E the
rows q'' and P the columns (q, q') (T is the Schur complement S of shift_invert.ShiftInvert at
sigma = lambda).  The boundary is the Hopf point (U*_F, omega_F, s) with

    T(i omega, U*) s = 0,    c^H s = 1,

solved by Newton in (s, U*, omega) (Griewank and Reddien 1983, what AUTO and MatCont do, here on
the bordered system's Schur complement): 16 real unknowns, with dT/dU* = dA_ss/dU* (central
differences; A_ss is a few rational terms in U*) and dT/dlambda = -I - E Minv H'(lambda) P.

H is summed as its power series about a centre sigma on one complex factorisation of
Z = R_w - sigma I (a ShiftedFlow, shared with the spectra of the check below),

    H(lambda) = sum_k (lambda - sigma)^k f_w Z^-(k+1) C,

each term six solves with that factor; the series converges for |lambda - sigma| below the
distance from sigma to the flow's own spectrum, estimated from the ratio of successive terms.
A Newton iterate the series would need more than SERIES_MAX terms for moves the centre there (one
more factorisation).  So the whole Newton iteration costs one or two factorisations and a few
dozen solves, and the cells of a flutter table continued one from the next share the centres
(R_w does not depend on U* or the transducer).

Newton starts from the strip-theory boundary of the same section and transducer (milliseconds,
the incompressible model of the same physics, within about 1 % in U* and 3 % in omega of the
flow model at M 0.1), or from a neighbouring cell's Hopf point (continuation), with s the
smallest singular vector of T there.  At the point found: the residual of the full eigenproblem
(J - i omega I) x with x = (s, w) (an a-posteriori check of the series), the crossing direction
Re dlambda/dU* = -Re(y^H T_U s / y^H T_lambda s) (y the left null vector), and the check that no
other oscillatory mode is unstable there (CHECK_*: the modes nearest the centre, on its
factorisation, and the one nearest the uncoupled flap frequency).  Where another mode is unstable
there, Newton starts again from that mode (it crosses at a lower U*).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from aero_struct.coupled import CoupledSystem
from aero_struct.stability import FlutterResult
from aero_struct.stability import flutter_boundary as dense_boundary
from aero_struct.strip import StripTheory

from .shift_invert import ShiftedFlow, structural_block
from .spectrum import FlowEigen, uncoupled_frequencies

#: the series is summed until its next term is below SERIES_TOL of the first
SERIES_TOL = 1e-15
#: the most terms a centre holds (six flow solves each): a centre serves the lambda whose series
#: needs at most this many by the estimated radius (|lambda - sigma| / radius <= 0.24), since
#: beyond that a new factorisation (about 40 solves on 96x32) and its first terms cost less
SERIES_MAX = 24
#: Newton in (s, U*, omega): at most NEWTON_MAX iterations, converged when the update of U* and
#: omega is below NEWTON_TOL relative; at most CENTRES_MAX centres per Hopf point
NEWTON_MAX, NEWTON_TOL, CENTRES_MAX = 40, 1e-13, 6
#: relative step of the central differences of A_ss in U*
DU_REL = 1e-5
#: the check of the other modes (ARPACK): k about the last centre (ARPACK started from the Hopf
#: eigenvector) and about the uncoupled flap frequency, ncv, tolerance.  About the flap frequency
#: only the nearest: the flow's own modes crowd it (three cost 365 solves on 96x32 against 13 for
#: the nearest).  The 4 about the centre hold the pitch-plunge modes within about 0.09 of omega_F
#: (96x32 baseline: the flutter pair, the second pair at 0.093i, the pitch branch at 0.149i and a
#: flow mode; the three about the uncoupled pitch frequency are among them).
CHECK_K, CHECK_NCV, CHECK_TOL = (4, 1), 14, 1e-8
#: the flap frequency's check reuses a factorised shift within this fraction of it (the flap mode
#: is 0.08 from its uncoupled frequency on 96x32 and the next eigenvalue 0.28 away)
FLAP_SHIFT_REL = 0.02
#: a mode other than the one found is unstable when its real part is above this
UNSTABLE = 1e-8
#: Newton restarted from another unstable mode at most this many times
RESTARTS_MAX = 3


class HopfError(RuntimeError):
    """Newton did not converge to a Hopf point from its start."""


class FlowTransfer:
    """H(lambda) = f_w (R_w - lambda I)^-1 C and dH/dlambda near a centre sigma, by the power
    series of the resolvent on one ShiftedFlow (module docstring)."""

    def __init__(self, shifted: ShiftedFlow, max_terms: int = SERIES_MAX, tol: float = SERIES_TOL):
        """max_terms, tol: the series holds at most max_terms terms and is summed to tol of its first."""
        self.sf = shifted
        self.sigma = shifted.sigma
        self.max_terms, self.tol = max_terms, tol
        self.X = [shifted.ZiC]  # Z^-(k+1) C, (n, 6)
        self.M = [shifted.G]  # f_w Z^-(k+1) C, (3, 6)
        self.norms = [float(np.abs(shifted.G).max())]
        self.solves = 0

    def _extend(self) -> None:
        X = self.sf.lu.solve(self.X[-1])
        self.X.append(X)
        self.M.append(self.sf.f_w @ X)
        self.norms.append(float(np.abs(self.M[-1]).max()))
        self.solves += X.shape[1]

    def inverse_radius(self) -> float:
        """1 / (convergence radius): the larger of the last two ratios of successive terms."""
        while len(self.norms) < 4:
            self._extend()
        n = self.norms
        return max(n[-1] / n[-2], n[-2] / n[-3])

    def serves(self, lam: complex) -> bool:
        """Whether the series at lam converges to tol within max_terms terms, by the radius
        estimated so far and then by the terms themselves."""
        q = abs(lam - self.sigma) * self.inverse_radius()
        if q > 0.0 and (q >= 1.0 or math.log(self.tol) / math.log(q) > self.max_terms):
            return False
        return self.terms(lam) > 0

    def terms(self, lam: complex) -> int:
        """The number of terms that sum the series at lam to tol (adding terms as needed); 0 where
        max_terms are not enough."""
        d = abs(lam - self.sigma)
        k = 1
        while True:
            if k >= len(self.M):
                if len(self.M) >= self.max_terms:
                    return 0
                self._extend()
            if d**k * self.norms[k] <= self.tol * self.norms[0]:
                return k
            k += 1

    def __call__(self, lam: complex) -> tuple[np.ndarray, np.ndarray]:
        """(H(lam), dH/dlambda(lam))."""
        n = self.terms(lam)
        if n == 0:
            raise HopfError(f"the series about {self.sigma:.6g} does not converge at {lam:.6g}")
        if len(self.M) <= n:
            self._extend()
        d = lam - self.sigma
        H = np.zeros_like(self.M[0])
        dH = np.zeros_like(self.M[0])
        p = 1.0 + 0j  # d^k
        for k in range(n):
            H += p * self.M[k]
            dH += (k + 1) * p * self.M[k + 1]
            p *= d
        return H, dH

    def flow_vector(self, lam: complex, s6: np.ndarray) -> np.ndarray:
        """w = -(R_w - lam I)^-1 C s6 from the same series (s6 = (q, q'))."""
        d = lam - self.sigma
        w = np.zeros(self.X[0].shape[0], dtype=complex)
        p = 1.0 + 0j
        for k in range(self.terms(lam)):
            w -= p * (self.X[k] @ s6)
            p *= d
        return w


def flutter_matrix(A: np.ndarray, Minv: np.ndarray, lam: complex, transfer
                   ) -> tuple[np.ndarray, np.ndarray]:
    """(T, dT/dlambda) at lam: T = A_ss - lam I - E Minv H(lam) P (module docstring), A = A_ss;
    transfer(lam) = (H, dH/dlambda) (FlowTransfer, or krylov.KrylovTransfer)."""
    H, dH = transfer(lam)
    T = A.astype(complex) - lam * np.eye(7)
    T[3:6, 0:6] -= Minv @ H
    T_l = -np.eye(7, dtype=complex)
    T_l[3:6, 0:6] -= Minv @ dH
    return T, T_l


def eigen_residual(system: CoupledSystem, lam: complex, x: np.ndarray) -> float:
    """|(J - lam I) x| / |x| on the coupled Jacobian's blocks at the equilibrium: the a-posteriori
    check of the series and of Newton on the full coupled eigenproblem."""
    b = system.aero.jacobian_blocks(system.aero.equilibrium(), np.zeros(3), np.zeros(3))
    s, wv = x[system.structure_indices()], x[system.iw]
    r_s = (structural_block(system) - lam * np.eye(7)) @ s
    r_s[3:6] += system.dyn.Minv @ (b["f_w"] @ wv)
    r_w = b["R_q"] @ s[0:3] + b["R_qd"] @ s[3:6] + b["R_w"] @ wv - lam * wv
    return float(np.sqrt(np.linalg.norm(r_s) ** 2 + np.linalg.norm(r_w) ** 2) / np.linalg.norm(x))


@dataclass
class HopfPoint:
    """A Hopf point of the coupled flow model: U*_F, omega_F and the structural part s of the
    eigenvector (normalised by c^H s = 1, c the start vector), with what it cost and how it was checked."""

    ustar: float
    omega: float
    s: np.ndarray
    crossing: float  # Re dlambda/dU* (> 0: the mode destabilises as U* grows)
    residual: float  # |(J - i omega I) x| / |x|
    x: np.ndarray  # the eigenvector in the coupled order (q, q', w, v), w = -(R_w - i omega I)^-1 C s
    newton_iterations: int
    centres: list = field(default_factory=list)

    @property
    def eigenvalue(self) -> complex:
        return 1j * self.omega


class HopfSolver:
    """Hopf points of coupled systems on one EulerFlow (any transducer): the centres of the flow's
    transfer function and the factorisations of the check's shifts are kept across calls."""

    def __init__(self, flow, eigen: FlowEigen | None = None):
        self.flow = flow
        self.eigen = eigen if eigen is not None else FlowEigen(flow, k=max(CHECK_K), ncv=CHECK_NCV, tol=CHECK_TOL)
        self._transfers: dict[complex, FlowTransfer] = {}

    @property
    def factorisations(self) -> int:
        return self.eigen.factorisations

    @property
    def solves(self) -> int:
        return sum(t.solves for t in self._transfers.values())

    def transfer(self, lam: complex) -> FlowTransfer:
        """A kept centre that serves lam, or a new one at i Im(lam)."""
        for t in self._transfers.values():
            if t.serves(lam):
                return t
        sigma = 1j * lam.imag
        t = FlowTransfer(self.eigen.shifted(sigma))
        self._transfers[t.sigma] = t
        return t

    # -- the flutter equation ----------------------------------------------------------------
    def _structure(self, section, transducer, u: float) -> tuple[np.ndarray, np.ndarray]:
        """(A_ss, Minv) at U* = u."""
        system = CoupledSystem(section, transducer, self.flow, u)
        return structural_block(system), system.dyn.Minv

    def _T(self, section, transducer, u: float, lam: complex, transfer: FlowTransfer):
        """(T, dT/dlambda, dT/dU*) at (lam, u)."""
        A, Minv = self._structure(section, transducer, u)
        h = DU_REL * u
        up, down = (self._structure(section, transducer, u + e)[0] for e in (h, -h))
        A_u = (up - down) / (2.0 * h)
        return (*flutter_matrix(A, Minv, lam, transfer), A_u)

    def solve(self, section, transducer, ustar: float, omega: float, s: np.ndarray | None = None) -> HopfPoint:
        """Newton in (s, U*, omega) from (ustar, omega[, s]) (module docstring)."""
        u, w = float(ustar), float(omega)
        transfer = self.transfer(1j * w)
        centres = [transfer.sigma]
        if s is None:
            T, _, _ = self._T(section, transducer, u, 1j * w, transfer)
            s = np.linalg.svd(T)[2][-1].conj()
        s = np.asarray(s, dtype=complex) / np.linalg.norm(s)
        c = s.copy()
        iterations = 0
        while True:
            iterations += 1
            if iterations > NEWTON_MAX:
                raise HopfError(f"Newton did not converge in {NEWTON_MAX} iterations (U* {u:.6g}, omega {w:.6g})")
            lam = 1j * w
            if not transfer.serves(lam):
                if len(centres) >= CENTRES_MAX:
                    raise HopfError(f"Newton left {CENTRES_MAX} centres behind (at U* {u:.6g}, omega {w:.6g})")
                transfer = self.transfer(lam)
                centres.append(transfer.sigma)
            T, T_l, A_u = self._T(section, transducer, u, lam, transfer)
            F = np.concatenate([T @ s, [np.vdot(c, s) - 1.0]])
            D = np.zeros((8, 9), dtype=complex)  # columns: s (complex-linear), U*, omega
            D[:7, :7], D[7, :7] = T, c.conj()
            D[:7, 7], D[:7, 8] = A_u @ s, 1j * (T_l @ s)
            real = np.block([[D[:, :7].real, -D[:, :7].imag, D[:, 7:].real],
                             [D[:, :7].imag, D[:, :7].real, D[:, 7:].imag]])
            step = np.linalg.solve(real, -np.concatenate([F.real, F.imag]))
            s = s + step[:7] + 1j * step[7:14]
            du, dw = step[14], step[15]
            u, w = u + du, w + dw
            if not (np.isfinite(u) and np.isfinite(w)) or u <= 0.0 or w <= 0.0:
                raise HopfError(f"Newton left the physical range (U* {u:.6g}, omega {w:.6g})")
            if abs(du) <= NEWTON_TOL * u and abs(dw) <= NEWTON_TOL * w:
                break
        lam = 1j * w
        T, T_l, A_u = self._T(section, transducer, u, lam, transfer)
        y = np.linalg.svd(T)[0][:, -1]
        crossing = float((-(np.vdot(y, A_u @ s)) / np.vdot(y, T_l @ s)).real)
        system = CoupledSystem(section, transducer, self.flow, u)
        x = np.empty(system.n, dtype=complex)
        x[system.structure_indices()], x[system.iw] = s, transfer.flow_vector(lam, s[0:6])
        return HopfPoint(float(u), float(w), s, crossing, self.residual(system, lam, x), x, iterations,
                         centres)

    def residual(self, system: CoupledSystem, lam: complex, x: np.ndarray) -> float:
        return eigen_residual(system, lam, x)

    # -- the check ---------------------------------------------------------------------------
    def other_unstable(self, section, transducer, point: HopfPoint):
        """The least stable oscillatory mode other than the Hopf pair at U*_F that is unstable, as
        (eigenvalue, structural part of its eigenvector), or None; the number of spectra and their
        flow solves."""
        system = CoupledSystem(section, transducer, self.flow, point.ustar)
        found, vecs, solves = [], [], 0
        starts = (point.x / np.linalg.norm(point.x), None)
        flap = self.eigen.kept_near(1j * uncoupled_frequencies(system)[2], FLAP_SHIFT_REL)
        for sigma, k, v0 in zip((point.centres[-1], flap), CHECK_K, starts):
            sp = self.eigen.spectrum(system, (sigma,), k=k, vectors=True, v0=v0)
            found.append(sp.eigenvalues)
            vecs.append(sp.right[system.structure_indices()])
            solves += sp.solves
        lam = np.concatenate(found)
        S = np.hstack(vecs)
        other = (lam.imag > 1e-3) & (np.abs(lam - point.eigenvalue) > 1e-6 * max(1.0, point.omega))
        if not other.any() or lam[other].real.max() <= UNSTABLE:
            return None, len(found), solves
        j = np.flatnonzero(other)[np.argmax(lam[other].real)]
        return (complex(lam[j]), S[:, j]), len(found), solves


def strip_start(section, transducer) -> tuple[float, float] | None:
    """(U*_F, omega_F) of strip theory for the same section and transducer, or None."""
    res = dense_boundary(lambda u: CoupledSystem(section, transducer, StripTheory(section), u))
    return None if res.ustar_f is None else (res.ustar_f, res.omega_f)


def hopf_boundary(flow, section, transducer, u_lo: float, u_hi: float, *, solver: HopfSolver | None = None,
                  start: HopfPoint | tuple[float, float] | None = None, verify: bool = True
                  ) -> tuple[FlutterResult, HopfPoint | None]:
    """The flutter boundary of the flow model as a Hopf point, from `start` (a neighbour's
    HopfPoint, or (U*, omega)) or the strip-theory boundary; (FlutterResult, HopfPoint).  The
    result says where the point lies outside [u_lo, u_hi] as the scan would (already unstable at
    u_lo; no flutter in the range).  Raises HopfError where Newton fails (the caller falls back to
    the scan of flutter.flutter_boundary)."""
    t0 = time.perf_counter()
    hs = solver if solver is not None else HopfSolver(flow)
    f0, s0 = hs.factorisations, hs.solves
    if isinstance(start, HopfPoint):
        u, w, s = start.ustar, start.omega, start.s
    else:
        guess = start if start is not None else strip_start(section, transducer)
        if guess is None:
            raise HopfError("strip theory has no flutter boundary to start from")
        (u, w), s = guess, None
    point = hs.solve(section, transducer, u, w, s)
    spectra = check_solves = 0
    restarts = 0
    while verify:
        other, n, solves = hs.other_unstable(section, transducer, point)
        spectra += n
        check_solves += solves
        if other is None:
            break
        if restarts >= RESTARTS_MAX:
            raise HopfError(f"another oscillatory mode is unstable at the boundary: {other[0]:.6g}")
        restarts += 1
        point = hs.solve(section, transducer, point.ustar, other[0].imag, other[1])
    search = {"method": "hopf", "newton_iterations": point.newton_iterations, "residual": point.residual,
              "crossing": point.crossing, "factorisations": hs.factorisations - f0,
              "solves": hs.solves - s0 + check_solves,
              "restarts": restarts, "wall_s": time.perf_counter() - t0}
    res = FlutterResult(point.ustar, point.omega, point.eigenvalue, spectra, (float(u_lo), float(u_hi)), search=search)
    if point.crossing <= 0.0:
        raise HopfError(f"the Hopf point at U* {point.ustar:.6g} is a restabilisation (Re dlambda/dU* "
                        f"{point.crossing:.3g})")
    if point.ustar < u_lo:
        res = replace(res, ustar_f=None, omega_f=None, eigenvalue=None, message=f"already unstable at U* = {u_lo:g}")
    elif point.ustar > u_hi:
        res = replace(res, ustar_f=None, omega_f=None, eigenvalue=None,
                      message=f"no flutter for U* in [{u_lo:g}, {u_hi:g}]")
    return res, point
