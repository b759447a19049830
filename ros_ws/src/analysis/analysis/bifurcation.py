"""The bifurcation diagram from runs above the boundary: the cycle amplitude against U*, whether the
Hopf bifurcation is supercritical, and the boundary estimated from the amplitudes, beside the
eigen-analysis and the first Lyapunov coefficient.  No ROS.

Near a Hopf point the normal form r' = mu r + l1 r^3, mu = Re dlambda/dU* (U* - U*_F), has the
stable cycle r^2 = -mu / l1 when l1 < 0 (supercritical): the squared amplitude grows linearly
from the boundary, so a straight line through (U*, alpha^2) of the settled runs crosses zero at
the boundary.  l1 = (1/2) Re psi^H [C(phi, phi, phi*) + B(phi*, h20) + 2 B(phi, h11)] of the
flutter pair at the eigen-analysis's boundary (harvester_rom.harmonic.cubic_terms, through the
reduced model's flutter pair built there).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .campaign import Case, run_cases

#: the runs: 3000 tau from alpha(0) = 0.01, measured over the last 1000 (the paper's)
T_END, WINDOW = 3000.0, 1000.0


def amplitude_boundary(ustar: np.ndarray, alpha: np.ndarray) -> tuple[float, float]:
    """(U*_F, slope) of the least-squares line alpha^2 = slope (U* - U*_F)."""
    slope, icpt = np.polyfit(ustar, alpha**2, 1)
    return float(-icpt / slope), float(slope)


def bifurcation(aero: str, mount: str, chi: float, r: float, ustars, out: str | Path, jobs: int | None = None,
                scheduler: str | None = None, options: dict | None = None, progress=print) -> dict:
    from aero_struct import CoupledSystem, Transducer
    from harvester_rom import build_rom

    from .runs import case_boundary, speeds

    ustars = speeds(ustars, "bifurcation")
    out = Path(out)
    common = {"aero": aero, "mount": mount, "chi": chi, "r": r, "t_end": T_END, "window": WINDOW, **(options or {})}
    cases = [Case("lco", {**common, "ustar": u}) for u in ustars]
    progress(f"bifurcation: {len(cases)} runs of {T_END:g} tau in {out}")
    res = run_cases(cases, ["ustar"], out / "runs", jobs, scheduler=scheduler, name="bifurcation")
    points = []
    for u, rec in zip(ustars, res["records"]):
        m = rec["result"] if rec["status"] == "ok" and isinstance(rec["result"], dict) else {}
        points.append({"ustar": u, "status": m.get("status", "failed"), "alpha": m.get("alpha"), "xi": m.get("xi"),
                       "v": m.get("v"), "power_common": m.get("power_common"), "period": m.get("period")})
    settled = [p for p in points if p["status"] == "settled"]
    tr = Transducer(mount, chi, r)
    model, section, boundary = case_boundary(aero, tr, options)
    out_d = {"ustar_f_eigen": boundary.ustar_f, "omega_f_eigen": boundary.omega_f, "points": points,
             "aero": aero, "mount": mount, "chi": chi, "r": r, "ustar_f_amplitude": None, "slope": None,
             "amplitude_error_pct": None, "l1": None, "supercritical": None}
    if len(settled) >= 2:
        u_f, slope = amplitude_boundary(np.array([p["ustar"] for p in settled]),
                                        np.array([p["alpha"] for p in settled]))
        out_d.update(ustar_f_amplitude=u_f, slope=slope)
        if boundary.ustar_f is not None:
            out_d["amplitude_error_pct"] = 100.0 * (u_f / boundary.ustar_f - 1.0)
    if boundary.ustar_f is not None:
        rom = build_rom(lambda u: CoupledSystem(section, tr, model, u), boundary.ustar_f)
        ct = rom.flutter_cubic_terms()
        l1 = 0.5 * (ct.direct + ct.slaved).real
        out_d["l1"] = float(l1)
        # supercritical: l1 < 0, and the settled cycles above the boundary grow with U*
        out_d["supercritical"] = bool(l1 < 0.0 and (out_d["slope"] or 0.0) > 0.0)
    return out_d


def plot(res: dict, path: str | Path) -> Path:
    """alpha^2 and alpha against U*: the runs, the fitted line, both boundaries."""
    from .plots import plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 4.2))
    pts = [p for p in res["points"] if p["status"] == "settled"]
    u = np.array([p["ustar"] for p in pts])
    a = np.array([p["alpha"] for p in pts])
    ax.plot(u, a**2, "o", label="settled cycles")
    bx.plot(u, a, "o")
    if res["ustar_f_amplitude"] is not None:
        g = np.linspace(res["ustar_f_amplitude"], u.max(), 50)
        line = np.maximum(res["slope"] * (g - res["ustar_f_amplitude"]), 0.0)
        ax.plot(g, line, "-", color="C1", label=f"alpha^2 line: U*_F = {res['ustar_f_amplitude']:.4f}")
        bx.plot(g, np.sqrt(line), "-", color="C1")
    if res["ustar_f_eigen"] is not None:
        for axis in (ax, bx):
            axis.axvline(res["ustar_f_eigen"], color="k", lw=0.8,
                         label=f"eigen-analysis: {res['ustar_f_eigen']:.4f}" if axis is ax else None)
    ax.set_xlabel("U*")
    ax.set_ylabel(r"$\alpha^2$ (rad$^2$)")
    bx.set_xlabel("U*")
    bx.set_ylabel(r"$\alpha$ (rad, half peak-to-peak)")
    ax.legend(fontsize=8)
    kind = {True: "supercritical", False: "not supercritical", None: ""}[res["supercritical"]]
    fig.suptitle(f"bifurcation ({res['aero']}, {res['mount']}, chi {res['chi']:g}, r {res['r']:g}): {kind}"
                 + ("" if res["l1"] is None else f", l1 = {res['l1']:.3g}"), fontsize=10)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
