"""The flutter test as a test engineer flies it: a gust-excited run at each subcritical U*, its
modes identified from the recorded response alone (analysis.identify), and the boundary predicted
from those points, beside the eigen-analysis.  No ROS.

Per U*: a case of the command line, `lco --ustar U --gust SPEC --alpha0 0 --history FILE`, run
through the campaign layer (cached, on the pool or on Dask), and `identify` on its history.  The two coupled
pitch-plunge modes are the two identified pairs of largest share below FLAP_OMEGA, ordered by
frequency.  The predictions, from those points alone:

* damping extrapolation: the damping ratio zeta of each of the two modes against U*, fitted by a
  polynomial of degree (points - 1, at most 2), and the lowest root beyond the last point; the
  critical mode is the one that crosses first;
* the flutter margin of Zimmerman and Weissenburger (1964): with the two modes' roots
  beta_i +- i omega_i in physical time (per omega_alpha: lambda U*, since tau = U t / b and
  U* = U / (b omega_alpha)), the characteristic quartic s^4 + a3 s^3 + a2 s^2 + a1 s + a0 =
  prod_i (s^2 - 2 beta_i s + beta_i^2 + omega_i^2) is stable by Routh-Hurwitz while
  F = a2 (a1/a3) - (a1/a3)^2 - a0 > 0.  For binary flutter F is quadratic in the dynamic pressure
  (exactly with quasi-steady aerodynamics), so F against U*^2 is fitted by a polynomial of degree
  (points - 1, at most 2) and its root beyond the last point is the boundary.  (In tau the
  structure's stiffness scales as 1/U*^2 and the aerodynamics does not: F in tau is not quadratic.)
"""
from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import numpy as np

from aero_struct import InputError

from .campaign import Case, forget_lost_histories, run_cases

DEFAULT_GUST = "1-cos:amp=0.01,length=20,start=10"
#: the length of each run in tau (the free response after the default gust: 1170 tau)
T_END = 1200.0
#: the coupled pitch-plunge modes lie below this frequency (the flap pair: 0.57 to 0.67)
FLAP_OMEGA = 0.4


def flutter_margin(l1: complex, l2: complex) -> float:
    """F of Zimmerman and Weissenburger from the two modes' roots (module docstring)."""
    b1, w1, b2, w2 = l1.real, abs(l1.imag), l2.real, abs(l2.imag)
    m1, m2 = b1**2 + w1**2, b2**2 + w2**2
    a3 = -2.0 * (b1 + b2)
    a2 = m1 + m2 + 4.0 * b1 * b2
    a1 = -2.0 * (b1 * m2 + b2 * m1)
    a0 = m1 * m2
    return a2 * (a1 / a3) - (a1 / a3) ** 2 - a0


def _root_beyond(x: np.ndarray, y: np.ndarray, after: float) -> float | None:
    """The lowest real root beyond `after` of the polynomial of degree min(len - 1, 2) through (x, y)."""
    deg = min(len(x) - 1, 2)
    roots = np.roots(np.polyfit(x, y, deg))
    real = sorted(r.real for r in roots if abs(r.imag) <= 1e-9 * max(1.0, abs(r)) and r.real > after)
    return float(real[0]) if real else None


def coupled_modes(res: dict) -> list[dict]:
    """The two identified pairs of largest share below FLAP_OMEGA, by frequency."""
    cand = sorted((m for m in res["modes"] if m["omega"] < FLAP_OMEGA), key=lambda m: -m["share"])[:2]
    if len(cand) < 2:
        raise InputError(f"flutter-test: fewer than two coupled modes identified in {res['source']}")
    return sorted(cand, key=lambda m: m["omega"])


def predict(points: list[dict]) -> dict:
    """The two predictions from the points ({"ustar", "modes": [low, high]} by U*)."""
    u = np.array([p["ustar"] for p in points])
    out = {"ustar_f_damping": None, "critical_mode": None, "ustar_f_margin": None}
    crossings = []
    for k, name in enumerate(("low", "high")):
        root = _root_beyond(u, np.array([p["modes"][k]["zeta"] for p in points]), u.max())
        if root is not None:
            crossings.append((root, name))
    if crossings:
        out["ustar_f_damping"], out["critical_mode"] = min(crossings)
    q_root = _root_beyond(u**2, np.array([p["flutter_margin"] for p in points]), u.max() ** 2)
    out["ustar_f_margin"] = None if q_root is None else math.sqrt(q_root)
    return out


def flutter_test(aero: str, mount: str, chi: float, r: float, ustars, gust: str | None, out: str | Path,
                 jobs: int | None = None, scheduler: str | None = None, options: dict | None = None,
                 progress=print) -> dict:
    """The runs, their identification, the predictions and the eigen-analysis's boundary."""
    from aero_struct import Transducer
    from aero_struct.gust import parse_gust

    from .identify import identify
    from .runs import case_boundary, speeds

    ustars = speeds(ustars, "flutter-test")

    parse_gust(gust)  # a bad SPEC is refused before any run
    out = Path(out)
    hist = out / "histories"
    common = {"aero": aero, "mount": mount, "chi": chi, "r": r, "t_end": T_END, "window": 200.0,
              "gust": gust or DEFAULT_GUST, "alpha0": 0.0, **(options or {})}
    # a history per case: named by the case's options too, so that another test in the same DIR
    # never reads this one's
    tag = hashlib.sha256(json.dumps(common, sort_keys=True).encode()).hexdigest()[:10]
    cases = [Case("lco", {**common, "ustar": u, "history": str(hist / f"ustar_{u!r}_{tag}.npz")}) for u in ustars]
    progress(f"flutter-test: {len(cases)} runs of {T_END:g} tau in {out}")
    forget_lost_histories(cases, out / "runs" / "cases")
    res = run_cases(cases, ["ustar"], out / "runs", jobs, scheduler=scheduler, name="flutter-test")
    failed = [rec for rec in res["records"] if rec["status"] != "ok"]
    if failed:
        raise InputError(f"flutter-test: the run at U* {failed[0]['params']['ustar']:g} failed: {failed[0]['error']}")
    points = []
    for u, case in zip(ustars, cases):
        ident = identify(case.params["history"])
        low, high = coupled_modes(ident)
        points.append({"ustar": u, "modes": [low, high],
                       "flutter_margin": flutter_margin(u * complex(low["decay"], low["omega"]),
                                                        u * complex(high["decay"], high["omega"])),
                       "eigen": ident["eigen"]})
    _, _, boundary = case_boundary(aero, Transducer(mount, chi, r), options)
    pred = predict(points)
    e = boundary.ustar_f

    def err(x):
        return None if x is None or e is None else 100.0 * (x / e - 1.0)

    return {"ustar_f_eigen": e, "omega_f_eigen": boundary.omega_f, **pred,
            "damping_error_pct": err(pred["ustar_f_damping"]), "margin_error_pct": err(pred["ustar_f_margin"]),
            "points": points, "aero": aero, "mount": mount, "chi": chi, "r": r, "gust": common.get("gust")}


def eigen_curves(res: dict, n: int = 80) -> dict:
    """Strip theory's coupled pairs (oscillatory, below FLAP_OMEGA) on a grid of n U* from the
    first point to 5 % beyond the boundary or the last point: the curves of the figure."""
    from aero_struct import CoupledSystem, SectionParams, StripTheory, Transducer

    sec = SectionParams()
    tr, aero = Transducer(res["mount"], res["chi"], res["r"]), StripTheory(sec)
    hi = 1.05 * max(res["points"][-1]["ustar"], res["ustar_f_eigen"] or 0.0)
    grid = np.linspace(res["points"][0]["ustar"], hi, n)
    lam = []
    for u in grid:
        ev = np.linalg.eigvals(CoupledSystem(sec, tr, aero, u).A)
        lam.append([complex(z) for z in ev if 1e-3 < z.imag < FLAP_OMEGA])
    return {"ustar": grid, "lam": lam}


def plot(res: dict, path: str | Path, curves: dict | None = None) -> Path:
    """Decay and frequency of the two coupled modes against U*: the identified points, the
    eigenvalues at each point (and curves: {"ustar": [...], "lam": [[...], ...]} where given), the
    two predictions and the eigen-analysis's boundary."""
    from .plots import plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 4.3))
    u = [p["ustar"] for p in res["points"]]
    for k, marker in ((0, "o"), (1, "s")):
        ax.plot(u, [p["modes"][k]["decay"] for p in res["points"]], marker, color=f"C{k}",
                label=f"identified, {'lower' if k == 0 else 'higher'} mode")
        bx.plot(u, [p["modes"][k]["omega"] for p in res["points"]], marker, color=f"C{k}")
    if curves is not None:  # the eigenvalues on a fine grid, as dots (their order swaps where they meet)
        for uc, lam in zip(curves["ustar"], curves["lam"]):
            ax.plot([uc] * len(lam), [z.real for z in lam], ".", color="0.6", ms=2)
            bx.plot([uc] * len(lam), [z.imag for z in lam], ".", color="0.6", ms=2)
    hi = 1.1 * max(u[-1], res["ustar_f_eigen"] or 0.0, res["ustar_f_margin"] or 0.0)
    lo = u[0] - 0.05 * (hi - u[0])
    for key, style, label in (("ustar_f_eigen", dict(color="k", ls="-"), "eigen-analysis"),
                              ("ustar_f_margin", dict(color="C3", ls="--"), "flutter margin"),
                              ("ustar_f_damping", dict(color="C2", ls=":"), "damping extrapolation")):
        x = res.get(key)
        if x is None:
            continue
        if not lo <= x <= hi:  # named, off the axis
            ax.plot([], [], lw=1.0, **style, label=f"{label}: {x:.3g} (off the axis)")
            continue
        for axis in (ax, bx):
            axis.axvline(x, lw=1.0, **style, label=f"{label}: {x:.4f}" if axis is ax else None)
    for axis in (ax, bx):
        axis.set_xlim(lo, hi)
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_xlabel("U*")
    ax.set_ylabel(r"decay Re $\lambda$")
    bx.set_xlabel("U*")
    bx.set_ylabel(r"$\omega$ (per unit $\tau$)")
    ax.legend(fontsize=7)
    fig.suptitle(f"flutter test ({res['aero']}, {res['mount']}, chi {res['chi']:g}, r {res['r']:g})", fontsize=10)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
