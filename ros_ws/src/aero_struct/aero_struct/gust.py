"""The gust: the vertical velocity w_G/U of the air that reaches the leading edge at time tau, one
signal shared by both aerodynamic models (strip theory drives its Kussner states with it).  The
paper's Kussner states are inert (its section 2); this is the input they were made for.

Time is tau = U t / b and lengths are in semichords b, so a gust of length L passes a point in
tau = L and the air at distance d b behind the leading edge carries the value of tau - d.

Profiles, as `--gust SPEC` (`name:key=value,...`; a value with no key is refused):

  step:amp=A[,start=T0]                 sharp-edged: w_G/U = A for tau >= T0 (the Kussner function's case)
  1-cos:amp=A,length=L[,start=T0]       w_G/U = A/2 (1 - cos(2 pi (tau - T0)/L)) for T0 <= tau <= T0 + L
  sine:amp=A,k=K[,start=T0][,stop=T1]   w_G/U = A sin(K (tau - T0)) for T0 <= tau <= T1 (K = omega b/U,
                                        the reduced frequency; T1 default: no end)
  dryden:sigma=S,scale=L,seed=N[,start=T0]      continuous turbulence of rms S, scale length L:
  vonkarman:sigma=S,scale=L,seed=N[,start=T0]   the vertical spectrum named, from T0 on

The turbulence is white noise through a shaping filter H(s), |H(i omega)|^2 = pi Phi(omega), with
the one-sided vertical spectra (int_0^inf Phi d omega = S^2, omega per unit tau):

  Dryden:     Phi = S^2 L/pi (1 + 3 (L omega)^2) / (1 + (L omega)^2)^2,
              H = S sqrt(L) (1 + sqrt(3) L s) / (1 + L s)^2                      (exact);
  von Karman: Phi = S^2 L/pi (1 + 8/3 (a L omega)^2) / (1 + (a L omega)^2)^(11/6), a = 1.339,
              H = S sqrt(L) (1 + 2.7478 L s + 0.3398 (L s)^2)
                            / (1 + 2.9958 L s + 1.9754 (L s)^2 + 0.1539 (L s)^3)  (the third-order
              rational fit of flight simulation: |H|^2 / (pi Phi) within 1 % for L omega <= 1, 4.5 %
              to 10, 0.89 at 30).

The filter is sampled exactly on a grid of SAMPLE_DT (Van Loan: the state's transition and the
covariance of the noise it gathers over a step), started in its stationary distribution at T0, and
the signal is the linear interpolant of the samples: a deterministic function of tau for each seed,
the same whichever march, step or process asks for it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.linalg as sla

from .checks import InputError

#: the grid of the turbulence's samples in tau (about 1500 samples per flutter period)
SAMPLE_DT = 0.05
#: samples drawn at a time
BLOCK = 4096
#: von Karman's constant of the vertical spectrum
KARMAN_A = 1.339
#: (numerator, denominator) of H(s) / (S sqrt(L)) in powers of L s, lowest first
FILTERS = {
    "dryden": ((1.0, math.sqrt(3.0)), (1.0, 2.0, 1.0)),
    "vonkarman": ((1.0, 2.7478, 0.3398), (1.0, 2.9958, 1.9754, 0.1539)),
}
#: each profile's keys: required, then optional with their defaults
KEYS = {
    "step": (("amp",), {"start": 0.0}),
    "1-cos": (("amp", "length"), {"start": 0.0}),
    "sine": (("amp", "k"), {"start": 0.0, "stop": math.inf}),
    "dryden": (("sigma", "scale", "seed"), {"start": 0.0}),
    "vonkarman": (("sigma", "scale", "seed"), {"start": 0.0}),
}


@dataclass(frozen=True)
class Gust:
    """A gust profile (module docstring): kind and its parameters; called with tau it gives w_G/U
    (also on an array of tau)."""

    kind: str
    amp: float = 0.0
    start: float = 0.0
    length: float = 0.0
    k: float = 0.0
    stop: float = math.inf
    sigma: float = 0.0
    scale: float = 0.0
    seed: int = 0
    spec: str = ""

    def __call__(self, tau):
        t = np.asarray(tau, dtype=float) - self.start
        if self.kind == "step":
            out = np.where(t >= 0.0, self.amp, 0.0)
        elif self.kind == "1-cos":
            inside = (t >= 0.0) & (t <= self.length)
            out = np.where(inside, 0.5 * self.amp * (1.0 - np.cos(2.0 * math.pi * t / self.length)), 0.0)
        elif self.kind == "sine":
            inside = (t >= 0.0) & (t <= self.stop - self.start)
            out = np.where(inside, self.amp * np.sin(self.k * t), 0.0)
        else:
            out = self._turbulence(t)
        return float(out) if out.ndim == 0 else out

    # -- continuous turbulence -------------------------------------------------------------
    def filter(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, C) of the shaping filter H(s) = C (sI - A)^-1 B in tau (controllable form)."""
        num, den = FILTERS[self.kind]
        L = self.scale
        a = np.array(den) * L ** np.arange(len(den))  # den(s) = sum a_i s^i
        b = np.array(num) * L ** np.arange(len(num))
        n = len(a) - 1
        A = np.zeros((n, n))
        A[:-1, 1:] = np.eye(n - 1)
        A[-1, :] = -a[:-1] / a[-1]
        B = np.zeros(n)
        B[-1] = 1.0 / a[-1]
        C = np.zeros(n)
        C[: len(b)] = b
        return A, B, self.sigma * math.sqrt(L) * C

    @cached_property
    def _sampled(self) -> "_Samples":
        return _Samples(*self.filter(), self.seed)

    def _turbulence(self, t: np.ndarray) -> np.ndarray:
        y = self._sampled.upto(float(np.max(t)) if t.size else 0.0)
        return np.where(t >= 0.0, np.interp(t, SAMPLE_DT * np.arange(y.size), y), 0.0)

    def variance(self) -> float:
        """The turbulence's variance from its filter (C P C^T, P the stationary covariance): S^2 for
        Dryden, S^2 times the rational fit's error for von Karman."""
        A, B, C = self.filter()
        return float(C @ _stationary(A, B) @ C)


def _stationary(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """The stationary covariance P of x' = A x + B xi (unit white noise xi): A P + P A^T + B B^T = 0."""
    P = sla.solve_continuous_lyapunov(A, -np.outer(B, B))
    return 0.5 * (P + P.T)


class _Samples:
    """The filter's output on the grid SAMPLE_DT from tau = 0 (the gust's start), drawn BLOCK at a
    time from the seeded generator, the first state from the stationary distribution."""

    def __init__(self, A: np.ndarray, B: np.ndarray, C: np.ndarray, seed: int):
        n = A.shape[0]
        # Van Loan: expm([[-A, B B^T], [0, A^T]] h) holds e^(A h) and the step's noise covariance
        M = np.zeros((2 * n, 2 * n))
        M[:n, :n], M[:n, n:], M[n:, n:] = -A, np.outer(B, B), A.T
        E = sla.expm(M * SAMPLE_DT)
        self.Phi = E[n:, n:].T
        Q = self.Phi @ E[:n, n:]
        self.Lq = np.linalg.cholesky(0.5 * (Q + Q.T))
        self.C = C
        self.rng = np.random.default_rng(seed)
        self.x = np.linalg.cholesky(_stationary(A, B)) @ self.rng.standard_normal(n)
        self.y = [float(C @ self.x)]

    def upto(self, t: float) -> np.ndarray:
        """The samples that cover [0, t] and one beyond."""
        while (len(self.y) - 1) * SAMPLE_DT <= t:
            noise = self.rng.standard_normal((BLOCK, self.x.size)) @ self.Lq.T
            x = scan(self.Phi, np.vstack([self.x, noise]))[1:]
            self.x = x[-1]
            self.y.extend((x @ self.C).tolist())
        return np.array(self.y)


def scan(Phi: np.ndarray, m: np.ndarray) -> np.ndarray:
    """The recursion x_0 = m_0, x_k = Phi x_(k-1) + m_k over the rows of m, by the doubling scan
    (Hillis and Steele): after the pass of stride d, row k holds sum_(k-2d < j <= k) Phi^(k-j) m_j,
    so log2(len(m)) vectorised passes replace a loop over the rows (equal to it to round-off)."""
    x, P, d = m.copy(), Phi, 1
    while d < len(x):
        x[d:] = x[d:] + x[:-d] @ P.T
        P, d = P @ P, 2 * d
    return x


def parse_gust(spec: str | None) -> Gust | None:
    """The Gust of a `--gust SPEC` (module docstring), None for None; InputError for a bad SPEC."""
    if spec is None:
        return None
    name, _, rest = spec.strip().partition(":")
    if name not in KEYS:
        raise InputError(f"--gust: unknown profile {name!r}; known: {', '.join(KEYS)}")
    required, optional = KEYS[name]
    values = dict(optional)
    for item in filter(None, (s.strip() for s in rest.split(","))):
        key, eq, text = item.partition("=")
        key = key.strip()
        if not eq or key not in (*required, *optional):
            raise InputError(f"--gust {name}: {item!r} is not KEY=VALUE with KEY one of "
                             f"{', '.join((*required, *optional))}")
        try:
            values[key] = int(text) if key == "seed" else float(text)
        except ValueError:
            raise InputError(f"--gust {name}: {key} must be {'an integer' if key == 'seed' else 'a number'}, "
                             f"got {text.strip()!r}") from None
    missing = [k for k in required if k not in values]
    if missing:
        raise InputError(f"--gust {name}: missing {', '.join(missing)} (needs {', '.join(required)})")
    for key, v in values.items():
        if key != "seed" and not (math.isfinite(v) or (key == "stop" and v == math.inf)):
            raise InputError(f"--gust {name}: {key} must be finite, got {v}")
    for key in ("length", "k", "sigma", "scale"):
        if key in values and values[key] <= 0.0:
            raise InputError(f"--gust {name}: {key} must be > 0, got {values[key]:g}")
    if values.get("start", 0.0) < 0.0:
        raise InputError(f"--gust {name}: start must be >= 0, got {values['start']:g}")
    if values.get("stop", math.inf) <= values.get("start", 0.0):
        raise InputError(f"--gust {name}: stop must be after start, got {values['stop']:g}")
    return Gust(name, spec=spec.strip(), **values)
