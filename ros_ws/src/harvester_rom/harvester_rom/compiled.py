"""The reduced model's right-hand side, Jacobian and marches, compiled (numba).

The reduced right-hand side in its power-sum form (tensors.power_sums), with z = Q y,

    y' = G [y; z^2; z^3] = L y + P2 z^2 + P3 z^3,     G = [L | P2 | P3],

and its Jacobian in closed form,

    dy'/dy = L + P2 diag(2 z) Q + P3 diag(3 z^2) Q,

are loops over a few dozen numbers; numpy spends microseconds per call on them, so a 15 000-step
march of four states costs half a second in numpy's per-call overhead alone.  Here they, and the
marches that call them, are compiled once per machine (numba, cached beside this file).

The marches are the algorithms of aero_struct.integrate step for step, so that they give the
same states to Newton's tolerance (tests/harvester_rom/test_compiled.py):

- BDF2 (class BDF2 there): the first step and every retried step by `_start` (trapezoidal rule,
  Newton from x_n, split in two up to START_SPLIT_MAX substeps where Newton fails), the others
  from the polynomial predictor of degree up to PREDICTOR_DEGREE; modified Newton (class Newton,
  carry_contraction off) on the explicit inverse of I - gamma J (integrate.DenseFactor), kept
  while it converges and refactorised once at the current iterate when a solve stalls.
- Heun (march_heun there).

PolynomialBDF2 holds a march's levels and Newton's factor between calls, so that the live twin
(twin.py), stepping once per window, takes exactly the steps of ReducedModel.march.
"""
from __future__ import annotations

import time

import numba
import numpy as np

from aero_struct.integrate import EXTRAPOLATION, PREDICTOR_DEGREE, START_SPLIT_MAX, MarchError, MarchResult

#: predictor coefficients, row p - 1 for degree p (integrate.EXTRAPOLATION), zero-padded
_PREDICTOR = np.zeros((PREDICTOR_DEGREE, PREDICTOR_DEGREE + 1))
for _p, _c in EXTRAPOLATION.items():
    _PREDICTOR[_p - 1, : _c.size] = _c

# status codes of the compiled marches
_OK, _NO_CONVERGENCE, _NON_FINITE = 0, 1, 2


@numba.njit(cache=True)
def rhs_into(G, Q, y, out):
    """out = G [y; z^2; z^3] with z = Q y (module docstring)."""
    m, k = y.shape[0], Q.shape[0]
    z = np.empty(k)
    for r in range(k):
        s = 0.0
        for c in range(m):
            s += Q[r, c] * y[c]
        z[r] = s
    for i in range(m):
        s = 0.0
        for c in range(m):
            s += G[i, c] * y[c]
        for r in range(k):
            z2 = z[r] * z[r]
            s += G[i, m + r] * z2 + G[i, m + k + r] * (z2 * z[r])
        out[i] = s


@numba.njit(cache=True)
def jacobian(G, Q, y):
    """dy'/dy = L + P2 diag(2 z) Q + P3 diag(3 z^2) Q with z = Q y."""
    m, k = y.shape[0], Q.shape[0]
    J = G[:, :m].copy()
    for r in range(k):
        zr = 0.0
        for c in range(m):
            zr += Q[r, c] * y[c]
        for i in range(m):
            a = 2.0 * G[i, m + r] * zr + 3.0 * G[i, m + k + r] * (zr * zr)
            if a != 0.0:
                for c in range(m):
                    J[i, c] += a * Q[r, c]
    return J


@numba.njit(cache=True)
def _inverse(A, out):
    """out = A^-1 by Gauss-Jordan elimination with partial pivoting (A is overwritten).  The Newton
    matrix I - gamma J is within O(h) of the identity, so the explicit inverse is as accurate as
    the triangular solves (integrate.DenseFactor)."""
    m = A.shape[0]
    out[:, :] = 0.0
    for i in range(m):
        out[i, i] = 1.0
    for c in range(m):
        p = c
        for r in range(c + 1, m):
            if abs(A[r, c]) > abs(A[p, c]):
                p = r
        if p != c:
            for j in range(m):
                A[c, j], A[p, j] = A[p, j], A[c, j]
                out[c, j], out[p, j] = out[p, j], out[c, j]
        d = 1.0 / A[c, c]
        for j in range(m):
            A[c, j] *= d
            out[c, j] *= d
        for r in range(m):
            if r != c and A[r, c] != 0.0:
                a = A[r, c]
                for j in range(m):
                    A[r, j] -= a * A[c, j]
                    out[r, j] -= a * out[c, j]


@numba.njit(cache=True)
def _newton(G, Q, y0, rhs, gamma, fac, inv, stats, rtol, atol, max_iter):
    """y - gamma F(y) = rhs by modified Newton from y0 (integrate.Newton.solve).  fac = [has a
    factor, its gamma]; inv its explicit inverse; stats = [iterations, factorisations, splits].
    Returns (converged, y)."""
    m = y0.shape[0]
    tol = atol + rtol * np.abs(y0).max()
    y = y0.copy()
    f = np.empty(m)
    res = np.empty(m)
    refactored = False
    while True:
        if fac[0] == 0.0 or fac[1] != gamma:
            A = -gamma * jacobian(G, Q, y)
            for i in range(m):
                A[i, i] += 1.0
            _inverse(A, inv)
            fac[0], fac[1] = 1.0, gamma
            stats[1] += 1
            refactored = True
        yk = y.copy()
        prev = -1.0
        eta = 1.0
        nd = np.inf
        for _ in range(max_iter):
            rhs_into(G, Q, yk, f)
            for i in range(m):
                res[i] = yk[i] - gamma * f[i] - rhs[i]
            nd = 0.0
            for i in range(m):
                d = 0.0
                for c in range(m):
                    d += inv[i, c] * res[c]
                yk[i] -= d
                nd = max(nd, abs(d))
            stats[0] += 1
            if not np.isfinite(nd):
                break
            if prev >= 0.0:
                rho = nd / prev
                if rho > 0.5:
                    break
                eta = rho / (1.0 - rho)
            if eta * nd <= tol:
                return True, yk
            prev = nd
        if refactored:
            return False, yk
        if np.all(np.isfinite(yk)):
            y = yk
        fac[0] = 0.0


@numba.njit(cache=True)
def _start(G, Q, x, dt, Fn, parts, fac, inv, stats, rtol, atol, max_iter, split_max):
    """The step from x as a fresh march of `parts` substeps (integrate.BDF2._start)."""
    split = parts > 1
    while True:
        h = dt / parts
        ok, xn = _newton(G, Q, x, x + 0.5 * h * Fn, 0.5 * h, fac, inv, stats, rtol, atol, max_iter)
        if ok:
            xp = x
            for _ in range(parts - 1):
                ok, x2 = _newton(G, Q, 2.0 * xn - xp, (4.0 * xn - xp) / 3.0, 2.0 * h / 3.0, fac, inv, stats,
                                 rtol, atol, max_iter)
                if not ok:
                    break
                xp, xn = xn, x2
        if ok:
            if split:
                stats[2] += 1
            return True, xn
        if parts >= split_max:
            return False, xn
        parts *= 2
        split = True


@numba.njit(cache=True)
def _bdf2_steps(G, Q, levels, nlev, dt, n, out, fac, inv, stats, predictor, rtol, atol, max_iter, split_max):
    """n BDF2 steps (integrate.BDF2.trial + commit) on the committed levels (rows of `levels`,
    newest first, nlev of them: 1 before the first step); the new levels in out[0:n].
    Returns (status, steps taken, nlev)."""
    m = levels.shape[1]
    f = np.empty(m)
    guess = np.empty(m)
    rhs = np.empty(m)
    for s in range(n):
        x = levels[0].copy()
        ok, xn = False, x
        if nlev > 1:  # BDF2 from the predictor
            for i in range(m):
                g = 0.0
                for j in range(nlev):
                    g += predictor[nlev - 2, j] * levels[j, i]
                guess[i] = g
                rhs[i] = (4.0 * x[i] - levels[1, i]) / 3.0
            ok, xn = _newton(G, Q, guess, rhs, 2.0 * dt / 3.0, fac, inv, stats, rtol, atol, max_iter)
        if not ok:  # the first step, or a BDF2 step retaken from x_n in two substeps
            rhs_into(G, Q, x, f)
            ok, xn = _start(G, Q, x, dt, f, 1 if nlev == 1 else 2, fac, inv, stats, rtol, atol, max_iter, split_max)
        if not ok:
            return _NO_CONVERGENCE, s, nlev
        if not np.all(np.isfinite(xn)):
            return _NON_FINITE, s, nlev
        for j in range(levels.shape[0] - 1, 0, -1):
            levels[j] = levels[j - 1]
        levels[0] = xn
        nlev = min(nlev + 1, levels.shape[0])
        out[s] = xn
    return _OK, n, nlev


@numba.njit(cache=True)
def _heun(G, Q, x0, dt, n, out):
    """n steps of Heun's explicit trapezoid (integrate.march_heun); out[0] = x0."""
    m = x0.shape[0]
    x = x0.copy()
    f0, f1 = np.empty(m), np.empty(m)
    half = 0.5 * dt
    out[0] = x
    for s in range(1, n + 1):
        rhs_into(G, Q, x, f0)
        rhs_into(G, Q, x + dt * f0, f1)
        x = x + half * (f0 + f1)
        out[s] = x


class PolynomialBDF2:
    """A BDF2 march of y' = G [y; z^2; z^3], z = Q y, holding its committed levels and Newton's
    factor between calls (the state of integrate.BDF2 with integrate.Newton)."""

    def __init__(self, G: np.ndarray, Q: np.ndarray, y0: np.ndarray, dt: float, t0: float = 0.0,
                 rtol: float = 1e-10, atol: float = 1e-13, max_iter: int = 8):
        self.G, self.Q = np.ascontiguousarray(G, dtype=float), np.ascontiguousarray(Q, dtype=float)
        self.dt, self.rtol, self.atol, self.max_iter = float(dt), rtol, atol, max_iter
        self._fac = np.zeros(2)
        self._inv = np.zeros((self.G.shape[0],) * 2)
        self._stats = np.zeros(3, dtype=np.int64)
        self.restart(y0, t0)

    def restart(self, y0: np.ndarray, t0: float) -> None:
        """Start again from y0 at t0 with no history (the first step is the trapezoidal rule);
        Newton keeps its factor, as the twin's re-projection does (integrate.BDF2(newton=...))."""
        self._levels = np.zeros((PREDICTOR_DEGREE + 1, self.G.shape[0]))
        self._levels[0] = y0
        self._nlev = 1
        self.t = float(t0)

    @property
    def x(self) -> np.ndarray:
        return self._levels[0].copy()

    @property
    def x_prev(self) -> np.ndarray | None:
        return self._levels[1].copy() if self._nlev > 1 else None

    @property
    def older(self) -> list[np.ndarray]:
        return [self._levels[j].copy() for j in range(2, self._nlev)]

    @property
    def stats(self) -> dict:
        it, fac, split = (int(v) for v in self._stats)
        return {"newton_iterations": it, "factorisations": fac, "split_steps": split}

    def advance(self, n: int) -> np.ndarray:
        """Take n steps; the new levels as rows (n, m)."""
        out = np.empty((n, self.G.shape[0]))
        status, done, self._nlev = _bdf2_steps(self.G, self.Q, self._levels, self._nlev, self.dt, n, out, self._fac,
                                               self._inv, self._stats, _PREDICTOR, self.rtol, self.atol,
                                               self.max_iter, START_SPLIT_MAX)
        self.t += done * self.dt
        if status == _NO_CONVERGENCE:
            raise MarchError(f"Newton did not converge at tau = {self.t + self.dt:.6g}")
        if status == _NON_FINITE:
            raise MarchError(f"the state became non-finite at tau = {self.t + self.dt:.6g}")
        return out


def warm_up() -> None:
    """Compile (or load from numba's cache) the BDF2 kernels now, on a one-state system, so that
    a caller that must keep pace (the live twin) does not pay for it at its first step: a few
    seconds once per checkout, a fraction of a second from the cache."""
    PolynomialBDF2(np.zeros((1, 3)), np.ones((1, 1)), np.zeros(1), 1.0).advance(2)


def march_bdf2(G: np.ndarray, Q: np.ndarray, y0: np.ndarray, dt: float, n_steps: int) -> MarchResult:
    """integrate.march_bdf2 of the polynomial system from y0 at tau 0 (every level recorded)."""
    stepper = PolynomialBDF2(G, Q, y0, dt)
    wall0 = time.perf_counter()
    Y = np.vstack([np.asarray(y0, dtype=float)[None], stepper.advance(n_steps)])
    stats = {**stepper.stats, "steps": n_steps, "wall_s": time.perf_counter() - wall0}
    return MarchResult(t=dt * np.arange(n_steps + 1), y=Y, x=stepper.x, x_prev=stepper.x_prev, stats=stats,
                       older=stepper.older)


def march_heun(G: np.ndarray, Q: np.ndarray, y0: np.ndarray, dt: float, n_steps: int) -> MarchResult:
    """integrate.march_heun of the polynomial system from y0 at tau 0."""
    Y = np.empty((n_steps + 1, G.shape[0]))
    wall0 = time.perf_counter()
    _heun(np.ascontiguousarray(G, dtype=float), np.ascontiguousarray(Q, dtype=float),
          np.asarray(y0, dtype=float), float(dt), n_steps, Y)
    if not np.all(np.isfinite(Y[-1])):
        raise MarchError("the state became non-finite (Heun is explicit: reduce dt)")
    return MarchResult(t=dt * np.arange(n_steps + 1), y=Y, x=Y[-1].copy(), x_prev=None,
                       stats={"steps": n_steps, "wall_s": time.perf_counter() - wall0})
