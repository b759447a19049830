"""Steady flow about the section held at (q, q' = 0): pseudo-transient continuation Newton.

  (diag(1/dt_k) - dR/dw) dw = R(w),   w <- w + s dw,
  dt_k = CFL V_k / sum_faces (|u_k . S_f| + c_k |S_f|)   (local time step of cell k),
  CFL  = min(cfl0 (||V R||_0 / ||V R||)^ser, cfl_max)     (switched evolution relaxation),

with the exact coloured complex-step Jacobian and the tuned sparse LU; s halves until density
and pressure stay positive.  Converged when, in every cell and equation,

  |V R| <= max(tol ||V R_inf||_inf,  ROUNDOFF eps sum_faces |Phi_f|)

where R_inf is the residual of the impulsively started freestream on the same geometry (V R is the
net flux of a cell), whatever the starting state, and the second bound is what double precision
can reach in a cell whose face fluxes of size |Phi_f| cancel (residual.flux_magnitude): the large
outer cells of a far field at 320 b stop near 2e-12 ||V R_inf|| however many iterations run.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp

from .geometry import Geometry
from .jacobian import ColouredJacobian
from .linsolve import TunedLU
from .params import FlowParams
from .residual import flux_magnitude, primitives, residual

#: Multiple of eps times the flux magnitude of a cell that its net flux can be expected to reach.
ROUNDOFF = 64.0


class SteadyStateError(RuntimeError):
    """The pseudo-transient Newton iteration did not converge."""


@dataclass(frozen=True)
class SteadyOptions:
    cfl0: float = 10.0
    ser: float = 1.5
    cfl_max: float = 1e12
    tol: float = 1e-12
    max_iter: int = 60


@dataclass
class SteadyResult:
    w: np.ndarray
    iterations: int
    history: list


def cell_spectral_radius(w: np.ndarray, g: Geometry, fp: FlowParams) -> np.ndarray:
    """sum over the 4 faces of |u . S| + c |S| with the cell's own u, c (real, for dt only)."""
    ni, ncj = g.V.shape
    Q = primitives(np.moveaxis(w.reshape(ni, ncj, 4), -1, 0).real, fp.gamma)
    u, v, c = Q[4], Q[5], Q[7]
    lam = np.zeros((ni, ncj))
    faces = ((g.Six[1:], g.Siy[1:]), (g.Six[:-1], g.Siy[:-1]),
             (g.Sjx[:, 1:], g.Sjy[:, 1:]), (g.Sjx[:, :-1], g.Sjy[:, :-1]))
    for Sx, Sy in faces:
        lam += np.abs(u * Sx + v * Sy) + c * np.hypot(Sx, Sy)
    return lam


def _admissible(w: np.ndarray, fp: FlowParams) -> bool:
    W = w.reshape(-1, 4)
    p = (fp.gamma - 1.0) * (W[:, 3] - 0.5 * (W[:, 1] ** 2 + W[:, 2] ** 2) / W[:, 0])
    return bool(np.all(W[:, 0] > 0.0) and np.all(p > 0.0) and np.all(np.isfinite(W)))


def steady_state(
    g: Geometry,
    fp: FlowParams,
    cj: ColouredJacobian,
    perm: np.ndarray,
    w0: np.ndarray | None = None,
    opts: SteadyOptions = SteadyOptions(),
    progress=None,
) -> SteadyResult:
    """Converge R(w; g) = 0 from w0 (default: the freestream).  The wake far field's steady flow is
    the vortex far field's (every wake value then equals the circulation: no wake vortex)."""
    if fp.far_field == "wake":
        fp = replace(fp, far_field="vortex")
    ni, ncj = g.V.shape
    w = np.tile(np.array(fp.w_inf), ni * ncj) if w0 is None else np.array(w0, dtype=float)
    Vc = np.repeat(g.V.ravel(), 4)
    rref = float(np.abs(Vc * residual(np.tile(np.array(fp.w_inf), ni * ncj), g, fp)).max())

    def reached(w, VR):
        bound = np.maximum(opts.tol * rref, ROUNDOFF * np.finfo(float).eps * flux_magnitude(w, g, fp))
        return bool(np.all(np.abs(VR) <= bound))

    R = residual(w, g, fp)
    VR = Vc * R
    r0 = rn = float(np.abs(VR).max())
    history = [rn]
    if reached(w, VR):
        return SteadyResult(w, 0, history)
    for it in range(1, opts.max_iter + 1):
        cfl = min(opts.cfl0 * (r0 / rn) ** opts.ser, opts.cfl_max)
        dtinv = np.repeat((cell_spectral_radius(w, g, fp) / (cfl * g.V)).ravel(), 4)
        A = (sp.diags(dtinv) - cj.flow_jacobian(w, g, fp)).tocsc()
        dw = TunedLU(A, perm).solve(R)
        s = 1.0
        while not _admissible(w + s * dw, fp):
            s *= 0.5
            if s < 1e-6:
                raise SteadyStateError(f"no admissible update at iteration {it}")
        w = w + s * dw
        R = residual(w, g, fp)
        VR = Vc * R
        rn = float(np.abs(VR).max())
        history.append(rn)
        if progress is not None:
            progress(it, rn / rref, cfl)
        if not np.isfinite(rn):
            raise SteadyStateError(f"non-finite residual at iteration {it}")
        if reached(w, VR):
            return SteadyResult(w, it, history)
    raise SteadyStateError(f"not converged in {opts.max_iter} iterations (||V R|| / ||V R_inf|| = {rn / rref:.3g}, "
                           f"above both tol {opts.tol:g} and the round-off of the cell's fluxes)")
