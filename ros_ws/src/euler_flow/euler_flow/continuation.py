"""The coupled flow model's eigenpairs at any transducer, continued from the baseline's: the
reduced model's basis at a power-map cell without an eigen-analysis from scratch.

In tau units the flow block R_w, the loads f_w and the motion columns C do not depend on U* or the
transducer; the transducer changes only the 7 x 7 structural block A_ss.  An eigenpair of the
coupled Jacobian J = [[A_ss, B], [C, R_w]] is therefore a root of the section's exact eigen-equation
(hopf.py, with B = E Minv f_w)

    T(lambda) s = 0,   c^H s = 1,   T = A_ss - lambda I - E Minv H(lambda) P,
    H(lambda) = f_w (R_w - lambda I)^-1 C,

and its eigenvectors follow from s and the left null vector y of T:

    right  x = (s, w),     w     = -(R_w - lambda I)^-1 C s_(q, q'),
    left   p = (y, p_w),   p_w   = -(R_w - lambda I)^-H f_w^H Minv^H y_(q''),

H, w and p_w from the block Krylov forms of a centre sigma (krylov.KrylovTransfer: the resolvent's
moments about sigma on one factorisation of R_w - sigma I, combined so that they hold on the whole
disc |lambda - sigma| <= REACH, past the flow's own eigenvalues near sigma where a power series
stops converging).

The reference is the baseline (no transducer) at the same U*: its spectrum by shift-invert Arnoldi
about the uncoupled frequencies of the freedoms (spectrum.FlowEigen with the mode table's settings,
as the reduced model's own eigensolver), and of it the structural modes (scale-free structural
participation >= modes.STRUCTURAL_MIN), one per pair.  Each reference mode gets a centre at its
eigenvalue, or shares an earlier one within SHARE * REACH of it; a centre's Krylov forms are made
when a path first needs them (about 4 s each on 96x32) and kept.  The reference and its centres
are made once per flow model, U* and freedoms and depend on nothing else, so every cell's result is
the same whatever was computed before it.

At a cell (mounting j, chi, r) chi is raised from 0, each step a Newton solve in (s, lambda) from
the first-order prediction lambda + dchi dlambda/dchi, dlambda/dchi = -y^H A_chi s / y^H T_lambda s
(A_ss is affine in chi: the column -Minv e_j kappa of v).  A step is taken where Newton lands near
the prediction (within PREDICTED of the move), else halved: so a path is not left for a
neighbouring mode's where two modes pass close (the v entry is started at q_j' / (lambda + 1/(U*
r)), the transducer's own response at chi = 0).  Each iterate takes the first centre that serves
it: its own, one its path made at this cell, one of the reference's within REACH; where none
does, it makes one there, for this cell only (at most CELL_CENTRES a cell), so a cell's result
never depends on the cells computed before it.  Checks: Newton converges, |(J - lambda I) x| / |x| <= RESIDUAL_MAX, and
no two modes meet; a mode that cannot be continued is left out only where it cannot matter to the
basis (DROP_MARGIN); otherwise ContinuationError, and the caller uses the Arnoldi path.  The
transducer pole, asked for, is continued the same way from its value at chi = 0, -1/(U* r) with the
eigenvector e_v, about a centre there (one per r).
"""
from __future__ import annotations

import weakref
from itertools import chain

import numpy as np

from aero_struct import Transducer
from aero_struct.coupled import CoupledSystem
from aero_struct.stability import REAL_IMAG, modes_from_eigenvectors

from .hopf import eigen_residual, flutter_matrix
from .krylov import KrylovError, KrylovTransfer
from .modes import STRUCTURAL_MIN
from .shift_invert import ShiftedFlow, structural_block
from .spectrum import SAME_MODE, FlowEigen

#: chi is raised to the cell's in steps of at most chi / CHI_STEPS, each a Newton solve from the last
CHI_STEPS = 4
#: a step is taken where Newton lands within PREDICTED of the predicted move,
#: |lambda - lambda_pred| <= PREDICTED max(|lambda_pred - lambda_0|, |lambda - lambda_0|), else it is
#: halved, down to chi / CHI_MIN
PREDICTED, CHI_MIN = 0.3, 1024
#: Newton in (s, lambda): at most NEWTON_MAX iterations, converged when |d lambda| <= NEWTON_TOL max(1, |lambda|)
NEWTON_MAX, NEWTON_TOL = 30, 1e-13
#: the largest residual |(J - lambda I) x| / |x| accepted (the Arnoldi path's tolerance is 1e-10)
RESIDUAL_MAX = 1e-9
#: a centre's Krylov forms reach |lambda - sigma| = REACH to KRYLOV_TOL of |C| (the transducer moves
#: the reference modes by up to 0.044 over the power map's grid on 96x32: the flutter pair at pitch
#: chi 1, r 5.62), with at most KRYLOV_BLOCKS blocks; on 96x32 24 or 25 blocks (144 to 150 solves)
#: and the adjoint's transposed solves, about 4 s a centre
REACH, KRYLOV_TOL, KRYLOV_BLOCKS = 0.04, 1e-13, 40
#: a reference mode shares an earlier centre within SHARE * REACH of it
SHARE = 0.5
#: where a mode leaves the reach of every centre, its path makes a centre of its own there, at most
#: CELL_CENTRES for all the modes of a cell (a cell whose modes wander further takes the Arnoldi
#: path, which costs about 10 s on 96x32)
CELL_CENTRES = 2
#: the references a flow model keeps (each holds its centres' Krylov forms, about 45 MB a centre on
#: 96x32), the least recently used dropped first
KEEP_REFERENCES = 2
#: a mode that cannot be continued is left out when its reference eigenvalue is at least this much
#: more damped than the last eligible pair the basis needs (the transducer moves the modes below the
#: flutter pair by up to 0.01 over the power map's grid, measured on 96x32)
DROP_MARGIN = 0.03


class ContinuationError(RuntimeError):
    """A mode could not be continued to the cell (the caller falls back to the Arnoldi path)."""


class CentresError(ContinuationError):
    """A mode's path needs more centres than the cell may make."""


class Reference:
    """The baseline's structural modes at one U* (eigenvalue, structural part s, centre) and the
    transducer poles' centres: all functions of the flow, the section and U* alone.  Where the
    centres lie is fixed when the reference is made; each centre's Krylov forms are made when a
    path first needs them (a basis of one pair continues the flutter pair alone) and kept."""

    def __init__(self, flow, section, ustar: float, shifts_of, settings: dict, real_modes: bool = False):
        base = CoupledSystem(section, Transducer("none"), flow, ustar)
        eigen = FlowEigen(flow, **settings)
        sp = eigen.spectrum(base, shifts_of(eigen, base), vectors=True, left=True)
        modes = modes_from_eigenvectors(base, sp.eigenvalues, sp.left, sp.right, real_imag=REAL_IMAG)
        self.flow, self.ustar, self.section = flow, ustar, section
        self.lam, self.s, self.centres = [], [], []  # centres: sigma of each mode's centre
        self._made: dict[complex, KrylovTransfer] = {}
        self.cell_centres = 0
        for m in modes:  # least stable first, one per pair
            if m.participation["structural"] < STRUCTURAL_MIN or (m.type == "real" and not real_modes):
                continue
            k = int(np.argmin(np.abs(sp.eigenvalues - m.eigenvalue)))
            s = sp.right[base.structure_indices(), k]
            lam = complex(m.eigenvalue)
            self.lam.append(lam)
            self.s.append(s / np.linalg.norm(s))
            self.centres.append(next((z for z in self.centres if abs(lam - z) <= SHARE * REACH), lam))

    def _new(self, sigma: complex) -> KrylovTransfer:
        try:
            return KrylovTransfer(self.flow, ShiftedFlow(self.flow, sigma), REACH, KRYLOV_TOL, KRYLOV_BLOCKS)
        except KrylovError as err:
            raise ContinuationError(f"the centre at {sigma:.6g}: {err}") from None

    def centre(self, sigma: complex) -> KrylovTransfer:
        """The kept centre at sigma (a mode's, or a transducer pole's at -1/(U* r)), made on first use."""
        if sigma not in self._made:
            self._made[sigma] = self._new(sigma)
        return self._made[sigma]

    def transfer(self, own: complex, extra: list, budget: list, lam: complex) -> KrylovTransfer:
        """The centre that serves lam for a mode whose own centre is at `own`: that one, else one of
        the centres this mode's path made at this cell (`extra`), else the reference's within REACH of
        lam, nearest first, else a new one at lam, at most CELL_CENTRES for the cell (budget[0] of them
        left).  A cell's own centres are not kept: its result depends on the cell alone, never on
        the cells computed before it."""
        near = (z for z in self._near(lam) if z != own)
        for t in chain((self.centre(own),), extra, map(self.centre, near)):  # each made only if reached
            if t.serves(lam):
                return t
        if budget[0] <= 0:
            raise CentresError(f"the mode at {lam:.6g} needs more than the cell's {CELL_CENTRES} centres")
        budget[0] -= 1
        extra.append(self._new(lam))
        self.cell_centres += 1
        return extra[-1]

    def _near(self, lam: complex) -> list[complex]:
        """The reference's centres within REACH of lam, nearest first."""
        return sorted((z for z in dict.fromkeys(self.centres) if abs(lam - z) <= REACH), key=lambda z: abs(lam - z))

    def structural_solves(self, system: CoupledSystem, sigma: complex) -> "StructuralSolves | None":
        """The solves at sigma of StructuralSolves on the reference's centre nearest sigma within REACH
        that serves it, or None (then a fresh factorisation costs less than a new centre)."""
        for t in map(self.centre, self._near(sigma)):
            if t.serves(sigma):
                return StructuralSolves(system, sigma, t)
        return None


class StructuralSolves:
    """x = (J - sigma I)^-1 b and x = (J - sigma I)^-H b for a b that vanishes in the flow's states
    (the cubic spring's b_nl, a structural unit vector: the forced pair of harvester_rom.basis), on a
    centre's Krylov forms instead of a factorisation of R_w - sigma I: shift_invert.ShiftInvert with
    b_w = 0, its Schur complement S the flutter matrix T(sigma),

        x_s = T^-1 b_s,    x_w = -(R_w - sigma I)^-1 C x_s(q, q'),
        x_s = T^-H b_s,    x_w = -(R_w - sigma I)^-H f_w^H Minv^H x_s(q'')     (adjoint)."""

    def __init__(self, system: CoupledSystem, sigma: complex, centre: KrylovTransfer):
        self.system, self.sigma, self.centre = system, complex(sigma), centre
        self.T = flutter_matrix(structural_block(system), system.dyn.Minv, self.sigma, centre)[0]

    def _parts(self, b: np.ndarray) -> np.ndarray:
        b = np.asarray(b, dtype=complex)
        if np.any(b[self.system.iw] != 0.0):
            raise ValueError("StructuralSolves: the right-hand side must vanish in the flow's states")
        return b[self.system.structure_indices()]

    def solve(self, b: np.ndarray) -> np.ndarray:
        sys_ = self.system
        x = np.empty(sys_.n, dtype=complex)
        xs = np.linalg.solve(self.T, self._parts(b))
        x[sys_.structure_indices()], x[sys_.iw] = xs, self.centre.flow_vector(self.sigma, xs[0:6])
        return x

    def solve_h(self, b: np.ndarray) -> np.ndarray:
        sys_ = self.system
        x = np.empty(sys_.n, dtype=complex)
        xs = np.linalg.solve(self.T.conj().T, self._parts(b))
        x[sys_.structure_indices()] = xs
        x[sys_.iw] = self.centre.left_flow_vector(self.sigma, sys_.dyn.Minv.conj().T @ xs[3:6])
        return x


def _newton(system: CoupledSystem, lam: complex, s: np.ndarray, transfer) -> tuple[complex, np.ndarray]:
    """Newton on T(lambda) s = 0, c^H s = 1 (c the start s) in the 8 complex unknowns (s, lambda);
    transfer(lam) the centre that serves lam."""
    A, Minv = structural_block(system), system.dyn.Minv
    c = s / np.linalg.norm(s)
    s = c.copy()
    for _ in range(NEWTON_MAX):
        T, T_l = flutter_matrix(A, Minv, lam, transfer(lam))
        D = np.zeros((8, 8), dtype=complex)
        D[:7, :7], D[:7, 7], D[7, :7] = T, T_l @ s, c.conj()
        try:
            step = np.linalg.solve(D, -np.concatenate([T @ s, [np.vdot(c, s) - 1.0]]))
        except np.linalg.LinAlgError:
            raise ContinuationError(f"Newton's matrix is singular near {lam:.6g}") from None
        s, lam = s + step[:7], lam + step[7]
        if not np.isfinite(lam):
            raise ContinuationError("Newton diverged")
        if abs(step[7]) <= NEWTON_TOL * max(1.0, abs(lam)):
            return lam, s
    raise ContinuationError(f"Newton did not converge in {NEWTON_MAX} iterations near {lam:.6g}")


def continued_eigenpairs(reference: Reference, system: CoupledSystem, pairs: int | None = 2, pole: bool = False
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lam, Phi, Psi) of the system (the reference's flow, section and U*, any transducer): the
    reference modes continued in chi (module docstring), and with `pole` the transducer pole
    (continued from -1/(U* r), its value at chi = 0, about a centre there); raises
    ContinuationError.  A mode that cannot matter to a basis of `pairs` eligible pairs (its
    reference eigenvalue at least DROP_MARGIN more damped than the pairs-th eligible pair continued)
    is left out, not continued or where it cannot be; pairs None: every mode is continued."""
    if system.ustar != reference.ustar or system.section != reference.section:
        raise ValueError("the system must have the reference's section and U*")
    starts = [(z, s, c, False) for z, s, c in zip(reference.lam, reference.s, reference.centres)]
    if pole and system.j is not None:
        e_v = np.zeros(7, dtype=complex)
        e_v[6] = 1.0
        starts.append((complex(-system.decay_rate), e_v, complex(-system.decay_rate), True))
    lams, Phi, Psi, dropped = [], [], [], []
    budget = [CELL_CENTRES]
    floor = -np.inf  # Re of the pairs-th eligible pair continued so far (the modes come least damped first)
    for lam0, s0, own, is_pole in starts:
        if pairs is not None and not is_pole and lam0.real <= floor - DROP_MARGIN:
            continue  # it cannot become one of the pairs: not worth its centres
        try:
            lam, x, p = _continue(reference, system, lam0, s0, own, is_pole, budget)
        except ContinuationError as err:
            if pairs is None or is_pole:
                raise
            dropped.append((lam0, err))
            continue
        if any(abs(lam - z) <= SAME_MODE * max(1.0, abs(lam)) for z in lams):
            raise ContinuationError(f"two modes met at {lam:.6g}")
        lams.append(lam)
        Phi.append(x)
        Psi.append(p)
        if pairs is not None:
            floor = _eligible_floor(np.array(lams), np.array(Phi).T, pairs)
    if dropped:
        floor = _eligible_floor(np.array(lams), np.array(Phi).T, pairs)
        for lam0, err in dropped:
            if lam0.real > floor - DROP_MARGIN:
                raise ContinuationError(f"{err} (reference {lam0:.6g}, within {DROP_MARGIN} of the retained pairs)")
    return np.array(lams), np.array(Phi).T, np.array(Psi).T


def _eligible_floor(lam: np.ndarray, phi: np.ndarray, pairs: int) -> float:
    """Re lambda of the pairs-th least damped eligible pair (not flap-dominated, Im above a third of
    the least damped one's: harvester_rom.selection's rule); -inf where there are fewer (then no
    mode may be left out)."""
    if lam.size == 0:
        return -np.inf
    q2 = np.abs(phi[0:3]) ** 2 + np.abs(phi[3:6]) ** 2
    ok = (lam.imag > 0) & (np.argmax(q2, axis=0) != 2)
    cand = sorted(lam[ok], key=lambda z: -z.real)
    if not cand:
        return -np.inf
    eligible = [z for z in cand if z.imag > cand[0].imag / 3.0]
    return eligible[pairs - 1].real if len(eligible) >= pairs else -np.inf


def _continue(reference: Reference, system: CoupledSystem, lam: complex, s: np.ndarray, own: complex,
              is_pole: bool, budget: list) -> tuple[complex, np.ndarray, np.ndarray]:
    """(lambda, right, left eigenvector) of the mode (lam, s) of the baseline (or of the transducer
    pole at chi = 0) continued to the system; budget: [the new centres the cell may still make]."""
    tr = system.transducer
    s = s.copy()
    extra = []

    def transfer(z):
        return reference.transfer(own, extra, budget, z)

    if tr.j is None:
        lam, s = _newton(system, lam, s, transfer)
    else:
        lam, s = _chi_path(system, lam, s, is_pole, transfer)
    centre = transfer(lam)
    T, _ = flutter_matrix(structural_block(system), system.dyn.Minv, lam, centre)
    y = np.linalg.svd(T)[0][:, -1]
    x = np.empty(system.n, dtype=complex)
    x[system.structure_indices()], x[system.iw] = s, centre.flow_vector(lam, s[0:6])
    p = np.empty(system.n, dtype=complex)
    p[system.structure_indices()] = y
    p[system.iw] = centre.left_flow_vector(lam, system.dyn.Minv.conj().T @ y[3:6])
    res = eigen_residual(system, lam, x)
    if res > RESIDUAL_MAX:
        raise ContinuationError(f"the residual of the mode at {lam:.6g} is {res:.2e}")
    return lam, x, p


def _chi_path(system: CoupledSystem, lam: complex, s: np.ndarray, is_pole: bool, transfer
              ) -> tuple[complex, np.ndarray]:
    """(lambda, s) of the mode (lam, s) at chi = 0 followed to the system's chi (module docstring)."""
    tr = system.transducer
    chi_end, Minv = tr.chi, system.dyn.Minv

    def at(chi: float) -> CoupledSystem:
        return system if chi == chi_end else CoupledSystem(system.section, Transducer(tr.mount, chi, tr.r),
                                                           system.aero, system.ustar)

    A0 = structural_block(at(0.0))
    A_chi = (structural_block(system) - A0) / chi_end
    if not is_pole:  # the transducer's response at chi = 0: v' = q_j' - v / (U* r)
        s[6] = s[3 + tr.j] / (lam + system.decay_rate)
    def rate(chi: float, lam: complex) -> complex:  # dlambda/dchi at (chi, lam)
        T, T_l = flutter_matrix(A0 + chi * A_chi, Minv, lam, transfer(lam))
        U, _, Vh = np.linalg.svd(T)
        y, v = U[:, -1], Vh[-1].conj()
        return -np.vdot(y, A_chi @ v) / np.vdot(y, T_l @ v)

    chi, h = 0.0, chi_end / CHI_STEPS
    slope = rate(chi, lam)
    while chi < chi_end:
        nxt = chi_end if chi + h >= chi_end * (1.0 - 1e-12) else chi + h
        move = (nxt - chi) * slope
        try:
            lam1, s1 = _newton(at(nxt), lam + move, s, transfer)
            taken = abs(lam1 - lam - move) <= PREDICTED * max(abs(move), abs(lam1 - lam)) + NEWTON_TOL
        except CentresError:
            raise
        except ContinuationError:  # Newton failed from the prediction: a shorter step
            taken = False
        if taken:
            chi, lam, s = nxt, lam1, s1
            h = min(2.0 * h, chi_end / CHI_STEPS)
            if chi < chi_end:
                slope = rate(chi, lam)
        else:
            h /= 2.0
            if h < chi_end / CHI_MIN:
                raise ContinuationError(f"the path of the mode at {lam:.6g} turns too sharply at chi {chi:.4g}")
    return lam, s


_REFERENCES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # flow -> {(section, U*, freedoms): Reference}


def reference(flow, section, ustar: float, freedoms: tuple[str, ...], settings: dict,
              real_modes: bool = False) -> Reference:
    """The Reference of (section, U*, freedoms, real_modes) on this flow model, made once (kept with
    the flow)."""
    from aero_struct.section import FREEDOMS

    def shifts_of(eigen, base):
        return tuple(z for z, f in zip(eigen.default_shifts(base), FREEDOMS) if f in freedoms)

    kept = _REFERENCES.setdefault(flow, {})
    key = (section, float(ustar), tuple(freedoms), real_modes, tuple(sorted(settings.items())))
    if key not in kept:
        kept[key] = Reference(flow, section, ustar, shifts_of, settings, real_modes)
    kept[key] = kept.pop(key)  # the most recently used last; a dropped one is made again alike
    while len(kept) > KEEP_REFERENCES:
        kept.pop(next(iter(kept)))
    return kept[key]
