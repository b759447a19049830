"""The nonlinear reduced model (NROM) and its builder (paper section 3; docs/rom_method.md, sections 4-5).

The eigenvectors come from the Jacobian at a construction velocity U0 (``basis_at``; by default
the velocity of the march) and that one basis (V, W) serves every U*: the reduced operators are
formed at the march velocity U* from F(.; U*) on the fixed basis,

    y' = L y + (1/2) B_r(y, y) + (1/6) C_r(y, y, y),     L = W A(U*) V,

the real form of z' = Lambda z + (1/2) B_r(z, z) + (1/6) C_r(z, z, z) with the conjugates carried
(at U* = U0, L is the block form of the retained Lambda).  B_r and C_r by directional differences
of F(.; U*) (tensors.py).  The march starts from the projection y0 = W (x0 - x_e) of the full
model's initial state x0 (alpha(0) = alpha0, the rest at rest) and uses the full model's own
stepping algorithms (Heun, BDF2 with modified Newton), compiled for the polynomial right-hand
side (compiled.py); the reconstruction is x = x_e + V y, so q, q' and v = x[iv] are read off the
retained eigenvectors (no separate circuit integration).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from aero_struct.checks import InputError, check_finite
from aero_struct.coupled import ALPHA0, CoupledSystem
from aero_struct.integrate import SCHEMES, MarchResult
from aero_struct.section import FREEDOMS

from . import compiled
from .basis import Basis, Outputs, check_forced_poles, make_basis, outputs, with_forced_pair
from .eigen import Eigensolver, eigenpairs
from .harmonic import CubicTerms, Harmonic, cubic_terms, first_harmonic, full_response, reduced_response
from .selection import FewPairsError, ModeSelectionError, SelectionParams, classify, default_basis, parse_basis, select
from .tensors import CUBICS, DifferenceParams, power_sums, reduced_tensors, spring_tensor


@dataclass
class RomRun:
    """A reduced march with the fields of analysis.runs.LcoRun (t, q, qd, v, power, march; no
    measure), plus the reduced coordinates y (N, m)."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    v: np.ndarray
    power: np.ndarray
    y: np.ndarray
    march: MarchResult


def reduced_linear(system: CoupledSystem, basis: Basis) -> np.ndarray:
    """L = W A V with A = dF/dx of the system at its equilibrium."""
    return basis.W @ np.asarray(system.equilibrium_jacobian() @ basis.V)


class ReducedModel:
    """y' = L y + (1/2) B_r(y, y) + (1/6) C_r(y, y, y) on a Basis, at the system's U*."""

    def __init__(self, system: CoupledSystem, basis: Basis, L: np.ndarray, B_r: np.ndarray, C_r: np.ndarray,
                 build: dict | None = None):
        self.system, self.basis = system, basis
        self.L, self.B_r, self.C_r = L, B_r, C_r
        self.build = dict(build or {})
        # with z = Q y: y' = [L | P2 | P3] [y; z^2; z^3] (tensors.power_sums)
        Q, P2, P3 = power_sums(B_r, C_r)
        self.Q, self.G = np.ascontiguousarray(Q), np.ascontiguousarray(np.hstack([L, P2, P3]))

    @property
    def m(self) -> int:
        return self.basis.m

    @property
    def ustar(self) -> float:
        return self.system.ustar

    def rhs(self, y: np.ndarray, tau: float = 0.0) -> np.ndarray:
        """y' = L y + (1/2) B_r(y, y) + (1/6) C_r(y, y, y), evaluated as G [y; z^2; z^3] with
        z = Q y, G = [L | P2 | P3] (compiled.rhs_into)."""
        out = np.empty(self.m)
        compiled.rhs_into(self.G, self.Q, np.ascontiguousarray(y, dtype=float), out)
        return out

    def jacobian(self, y: np.ndarray) -> np.ndarray:
        """dy'/dy = L + B_r(y, .) + (1/2) C_r(y, y, .) (the tensors are symmetric), in the
        power-sum form L + P2 diag(2 z) Q + P3 diag(3 z^2) Q (compiled.jacobian)."""
        return compiled.jacobian(self.G, self.Q, np.ascontiguousarray(y, dtype=float))

    def initial_coordinates(self, alpha0: float = ALPHA0) -> np.ndarray:
        """y0 = W (x0 - x_e), x0 the full model's initial state with alpha(0) = alpha0."""
        return self.basis.coordinates(self.system.initial_state(check_finite("alpha0", alpha0)))

    def outputs(self, t: np.ndarray, y: np.ndarray) -> Outputs:
        return outputs(self.system, t, y, self.basis)

    def march(self, t_end: float = 3000.0, dt: float = 0.05, scheme: str = "heun", alpha0: float = ALPHA0,
              y0: np.ndarray | None = None) -> RomRun:
        """March the reduced model to t_end with the full model's stepping algorithm (compiled.py)
        and reconstruct."""
        dt, t_end = check_finite("dt", dt), check_finite("t-end", t_end)
        n = int(round(t_end / dt)) if dt > 0.0 else 0
        if dt <= 0.0 or t_end <= 0.0 or n < 1 or not math.isclose(n * dt, t_end, rel_tol=1e-9):
            raise InputError(f"t-end {t_end:g} must be a positive whole number of steps of dt {dt:g} > 0")
        y0 = self.initial_coordinates(alpha0) if y0 is None else np.asarray(y0, dtype=float)
        if scheme == "heun":
            res = compiled.march_heun(self.G, self.Q, y0, dt, n)
        elif scheme == "bdf2":
            res = compiled.march_bdf2(self.G, self.Q, y0, dt, n)
        else:
            raise InputError(f"unknown scheme {scheme!r}; choose one of {', '.join(SCHEMES)}")
        o = self.outputs(res.t, res.y)
        return RomRun(t=o.t, q=o.q, qd=o.qd, v=o.v, power=o.power, y=res.y, march=res)

    # -- reporting ------------------------------------------------------------------
    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of L (at U* = U0 the retained eigenvalues and their conjugates)."""
        return np.linalg.eigvals(self.L)

    def first_harmonic(self) -> tuple[Harmonic, Harmonic]:
        """(full model, reduced model): the cycles of the first-harmonic balance of the cubic spring
        at this U* (harmonic.py), scanned about the frequency of the retained flutter pair."""
        omega = self.basis.modes[0][1].eigenvalue.imag
        return (first_harmonic(self.system, full_response(self.system), omega),
                first_harmonic(self.system, reduced_response(self.system, self.basis, self.L), omega))

    def flutter_cubic_terms(self) -> CubicTerms:
        """harmonic.cubic_terms of the retained flutter pair (eigenvectors at the construction
        velocity) on the full model at this U*: the direct cubic the reduced model holds against
        the slaved quadratic terms it leaves out."""
        mode = self.basis.modes[0][1]
        eig = self.basis.eig
        return cubic_terms(self.system, eig.phi[:, mode.index], eig.psi[:, mode.index], mode.eigenvalue.imag)

    @property
    def b_over_c(self) -> float:
        """max |B_r| / max |C_r| (zero to difference noise for the symmetric section)."""
        c = np.abs(self.C_r).max()
        return float(np.abs(self.B_r).max() / c) if c > 0.0 else float("nan")

    def summary(self) -> dict:
        """The figures of `aeroharvest rom --json`."""
        return {
            "ustar": self.ustar,
            "basis_at": self.basis.ustar,
            "basis": self.build.get("basis"),
            "cubic": self.build.get("cubic", "residual"),
            "m": self.m,
            "modes": [{"role": role, **mode.as_dict()} for role, mode in self.basis.modes],
            "coordinates": list(self.basis.labels),
            "forced_shift": None if self.basis.forced_shift is None else self.basis.forced_shift.imag,
            "biorthonormality_error": self.basis.biorthonormality_error(),
            "real_form_error": self.basis.real_form_error(),
            "b_over_c": self.b_over_c,
            "max_abs_B_r": float(np.abs(self.B_r).max()),
            "max_abs_C_r": float(np.abs(self.C_r).max()),
            "residual_evaluations": self.build.get("evaluations"),
            "build_s": self.build.get("build_s"),
            "eigen_s": self.build.get("eigen_s"),
            "tensors_s": self.build.get("tensors_s"),
            "eigen_method": self.build.get("eigen_method"),
            "h2": self.build.get("h2"),
            "h3": self.build.get("h3"),
        }


#: forced_at_harmonic: the fixed point's relative tolerance in omega and its most iterations
HARMONIC_TOL, HARMONIC_ITERATIONS = 1e-9, 12


def forced_at_harmonic(system: CoupledSystem, basis: Basis, shifted_solver=None) -> Basis:
    """basis with the forced pair at the full model's first-harmonic cycle frequency omega_h (the basis
    'forced:harmonic'; docs/rom_method.md, section 2), by a fixed point on the reduced model alone:
    the forced pair at omega_k makes the reduced response equal the full one at omega_k with its slope,
    so the reduced model's first-harmonic frequency omega_{k+1} (harmonic.first_harmonic on the 4 x 4
    reduced response: no solve of the full model) is a Newton-like step towards omega_h, and at the
    fixed point the reduced frequency is the full model's. Each step costs the forced pair's two
    shifted solves at omega_k; a scan of the full model's response would cost about twenty."""
    omega_pair = basis.modes[0][1].eigenvalue.imag
    omega = omega_pair
    for _ in range(HARMONIC_ITERATIONS):
        forced = with_forced_pair(system, basis, shifted_solver, omega)
        reduced = first_harmonic(system, reduced_response(system, forced, reduced_linear(system, forced)), omega_pair)
        if abs(reduced.omega - omega) <= HARMONIC_TOL * omega:
            return forced
        omega = reduced.omega
    raise ModeSelectionError(f"basis 'forced:harmonic': the forced pair's frequency did not settle in "
                             f"{HARMONIC_ITERATIONS} steps (last {omega:.6g}); take --basis forced")


def build_rom(system_at: Callable[[float], CoupledSystem], ustar: float, basis: str = "auto",
              basis_at: float | None = None, *, eigensolver: Eigensolver | None = None,
              selection: SelectionParams = SelectionParams(), differences: DifferenceParams = DifferenceParams(),
              weights: np.ndarray | None = None, measure: str = "auto", cubic: str = "residual") -> ReducedModel:
    """The reduced model at the march velocity `ustar` on the named basis (selection.py; 'auto': the
    model's default_basis) of eigenvectors taken at `basis_at` (default: `ustar`). system_at: U* ->
    CoupledSystem (same section, transducer and aerodynamic model); eigensolver: system -> (lam,
    Phi, Psi), by default the model's own (AeroModel.eigen_analysis().eigensolver: the dense solve
    on strip theory; on the flow model shift-invert Arnoldi about the uncoupled plunge and pitch
    frequencies, with the flap frequency when the basis needs the flap pair and the transducer pole
    -1/(U* r) when it needs the electrical mode); weights: the structural-fraction weights (default
    selection.state_weights); measure: what decides "structural" (selection.structural_measure: by
    default the weighted norm fraction on strip theory, the participation on the flow model); cubic:
    one of CUBICS."""
    if cubic not in CUBICS:
        raise InputError(f"unknown cubic {cubic!r}; choose one of {', '.join(CUBICS)}")
    t0 = time.perf_counter()
    ustar = check_finite("U*", ustar)
    u0 = ustar if basis_at is None else check_finite("basis-at", basis_at)
    system = system_at(ustar)
    construction = system if u0 == ustar else system_at(u0)
    own = eigensolver is None
    if basis == "auto":
        basis = default_basis(construction.aero)
    n_pairs, added = parse_basis(basis)
    t_eig = time.perf_counter()
    for widen in (1, 2):  # a basis of more eligible pairs than the search found: once more, twice as wide
        if own:
            eigensolver = construction.aero.eigen_analysis().eigensolver(
                freedoms=FREEDOMS if "flap" in added else FREEDOMS[:2],
                transducer_pole="electrical" in added and construction.j is not None, real_modes="lag" in added,
                pairs=n_pairs, widen=widen)
        eig = eigenpairs(construction, eigensolver)
        try:
            retained = select(classify(eig, construction, weights, measure), basis, selection)
            break
        except FewPairsError:
            if not own or widen == 2:
                raise
    b = make_basis(construction, eig, retained)
    if "forced" in added:
        shifted = getattr(eigensolver, "structural_shifted", None)
        b = (forced_at_harmonic if "harmonic" in added else with_forced_pair)(construction, b, shifted)
    t_eig = time.perf_counter() - t_eig
    L = reduced_linear(system, b)
    if "forced" in added:  # its poles at the construction velocity: L itself where that is the march's
        check_forced_poles(L if construction is system else reduced_linear(construction, b), basis)
    t_ten = time.perf_counter()
    if cubic == "spring":
        B_r, C_r, evals = np.zeros((b.m,) * 3), spring_tensor(system.b_nl, b.V, b.W), 0
    else:
        B_r, C_r, evals = reduced_tensors(lambda x: system.F(x, 0.0), b.x_eq, b.V, b.W, differences)
    t_ten = time.perf_counter() - t_ten
    build = {"basis": basis, "cubic": cubic, "evaluations": evals, "h2": differences.h2, "h3": differences.h3,
             "build_s": time.perf_counter() - t0, "eigen_s": t_eig, "tensors_s": t_ten,
             "eigen_method": getattr(eigensolver, "method", None) or "dense"}
    return ReducedModel(system, b, L, B_r, C_r, build)
