"""The power map: the mean harvested power over the coupling-resistance plane at one U* (the
paper's Figure B and power table), as campaigns of the command line's own cases (analysis.campaign,
so a map resumes and distributes).  No ROS.

Per cell (chi, r):
1. the linear stability at U* from the cell's flutter boundary (`flutter` over [U*/2, 2 U*]): a
   cell is unstable when its least stable oscillatory mode has crossed below U* (U*_F < U*, or
   already unstable at U*/2); the others are stable, left blank and not marched.  On the flow
   model this is the Hopf point with its check that no other oscillatory mode is unstable there
   (euler_flow.hopf), 2 to 5 s a cell against 25 to 50 s for the Arnoldi mode table at U*; on
   strip theory's three default grids (236 cells) it marks the same cells unstable as the sign
   of the eigenvalues at U* 7 does.  A mode that restabilised between U*_F and U* would be
   marched and its cell marked decayed, never given a value;
2. the limit cycle (`lco --model fom|rom`, 3000 tau measured over the last 1000; the reduced model
   rebuilt at the cell);
3. with `--model rom`, a cell whose reduced model is refused (its case's exit code 2: the basis
   cannot be built there, e.g. the forced pair's growing pole on the flow model's wake far field,
   docs/rom_method.md, section 2; the cell's other options were accepted by its flutter case) is
   marched on the full model instead, and its row says so (column `model`): a value from the
   reference model, not a hole in the map, at the cost of a full-model march;
4. a cell growing or decayed at 3000 tau marched again to 12 000 (on the model of its first march);
   one still growing is marked, not given a value.  A failed cell (its one line recorded) is not
   marched again.

The paper gives eight couplings and thirteen resistances for plunge and pitch and a coarser flap
grid, not their values: the defaults below are assumed (r = 10^(k/4), k = -4..8, is the paper's
decade in quarters; the flap grid 4 x 7).  The optimum is the best settled cell; the refined
optimum maximises the power over (chi, log10 r) by Nelder-Mead from it (each evaluation a cached
case), which the paper does not have.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from aero_struct import InputError
from harvester_rom.selection import parse_basis

from .campaign import Case, run_cases

DEFAULT_CHI = (0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.75, 1.0)
DEFAULT_R = tuple(10.0 ** (k / 4) for k in range(-4, 9))
FLAP_CHI = (0.1, 0.3, 0.5, 1.0)
FLAP_R = tuple(10.0 ** (k / 2) for k in range(-2, 5))
COLUMNS = ("chi", "r", "status", "alpha", "xi", "v", "power", "power_common", "ustar_f", "model")
FIGURES = ("alpha", "xi", "v", "power", "power_common")
T_END, T_LONG, WINDOW = 3000.0, 12000.0, 1000.0
ROM_OPTIONS = ("basis", "basis_at", "cubic")  # options of an lco case that only the reduced model takes


def full_model_phrase(n: int) -> str:
    """What a reduced map says of its n cells marched on the full model (the summary and the power table)."""
    return f"{n} cell{'s' * (n > 1)} marched on the full model: {'their' if n > 1 else 'its'} reduced model was refused"


def default_grid(mount: str) -> tuple[tuple, tuple]:
    return (FLAP_CHI, FLAP_R) if mount == "flap" else (DEFAULT_CHI, DEFAULT_R)


def _grid(values, name: str) -> list[float]:
    values = sorted({float(v) for v in values})
    if not values or not all(math.isfinite(v) and v > 0 for v in values):
        raise InputError(f"--{name} values must be finite and > 0, got {values}")
    return values


def _results(res: dict) -> dict[tuple, dict]:
    """(chi, r) -> the case record of a run_cases result."""
    return {(rec["params"]["chi"], rec["params"]["r"]): rec for rec in res["records"]}


def power_map(aero: str, mount: str, model: str = "fom", chis=None, rs=None, ustar: float = 7.0,
              out: str | Path = "results/powermap", jobs: int | None = None, scheduler: str | None = None,
              options: dict | None = None, refine: int = 40, progress=print, march: dict | None = None,
              store: str | Path | None = None) -> dict:
    """The map (a row per cell), its optimum cell and the refined optimum; writes DIR/powermap.csv
    and the campaigns' folders DIR/flutter, DIR/lco, DIR/lco_long, DIR/refine.
    options: further options of every case (mach, mesh, far_field, set ...); march: options of the
    limit-cycle cases only (basis, scheme, dt); store: one folder for the case files of every
    campaign (analysis.campaign.run_cases), default each campaign's own."""
    if mount == "none":
        raise InputError("a power map needs a transducer: --mount plunge, pitch or flap")
    if model not in ("fom", "rom"):
        raise InputError(f"--model must be fom or rom, got {model!r}")
    if refine < 0:
        raise InputError(f"--refine must be >= 0 evaluations, got {refine}")
    if (march or {}).get("basis") is not None:
        parse_basis(march["basis"])  # a bad name before any case runs
    d_chi, d_r = default_grid(mount)
    chis, rs = _grid(chis or d_chi, "chi"), _grid(rs or d_r, "r")
    out = Path(out)
    common, lco = _common(aero, mount, model, ustar, options, march)
    full = {**{k: v for k, v in lco.items() if k not in ROM_OPTIONS}, "model": "fom"}
    cells = [(c, r) for c in chis for r in rs]

    def campaign(cases: list[Case], where: str, note: str = "") -> dict[tuple, dict]:
        progress(f"power map: {len(cases)} {cases[0].command} cases in {out / where}{note}")
        return _results(run_cases(cases, ["chi", "r"], out / where, jobs, scheduler=scheduler, store=store,
                                  name="power map"))

    boundary = campaign(stability_cases(common, cells), "flutter",
                        f" (stability at U* {ustar:g}; a cell with no crossing in [{ustar / 2:g}, {2 * ustar:g}] "
                        "is stable and counts as a failed case of this stage)")
    stability = {cell: _stability(boundary[cell], ustar) for cell in cells}
    unstable = [cell for cell in cells if stability[cell] == "unstable"]
    first = campaign(lco_cases(common, lco, unstable, T_END), "lco") if unstable else {}
    marched_on = {cell: model for cell in unstable}
    refused = [cell for cell in unstable if model == "rom" and first[cell]["exit_code"] == 2]
    if refused:
        first.update(campaign(lco_cases(common, full, refused, T_END), "lco_fom",
                              " (the cells whose reduced model was refused, on the full model)"))
        marched_on.update(dict.fromkeys(refused, "fom"))
    # a failed case (a march that broke down, a cell neither model can march) fails again over a longer one
    again = [cell for cell in unstable if _status(first[cell]) in ("growing", "decayed")]
    long = campaign([case for m, opts in (("rom", lco), ("fom", full)) for case in
                     lco_cases(common, opts, [cell for cell in again if marched_on[cell] == m], T_LONG)],
                    "lco_long") if again else {}
    rows = []
    for cell in cells:
        rec = long.get(cell) or first.get(cell)
        status = stability[cell] if rec is None else _status(rec)
        values = rec["result"] if status == "settled" else {}
        rows.append({"chi": cell[0], "r": cell[1], "status": status, **{k: values.get(k) for k in FIGURES},
                     "ustar_f": (boundary[cell]["result"] or {}).get("ustar_f"), "model": marched_on.get(cell)})
    settled = [r for r in rows if r["status"] == "settled"]
    best = max(settled, key=lambda r: r["power_common"]) if settled else None
    refined = _refine(best, chis, rs, common, lco, out, jobs, refine, store) if best and refine else None
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "powermap.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)
    return {"aero": aero, "mount": mount, "model": model, "ustar": ustar, "chi": chis, "r": rs, "rows": rows,
            "optimum": best, "refined": refined, "full_model_cells": len(refused),
            "counts": {s: sum(r["status"] == s for r in rows) for s in ("stable", "settled", "growing", "decayed",
                                                                        "failed")}}


def _common(aero: str, mount: str, model: str, ustar: float, options: dict | None, march: dict | None
            ) -> tuple[dict, dict]:
    """The options of every case of a map, and those of its limit-cycle cases besides."""
    return ({"aero": aero, "mount": mount, "ustar": ustar, **(options or {})},
            {"model": model, **(march or {}), "window": WINDOW})


def stability_cases(common: dict, cells) -> list[Case]:
    """The flutter case of each cell over [U*/2, 2 U*] (the stage that decides which cells are marched)."""
    ustar = common["ustar"]
    fixed = {k: v for k, v in common.items() if k != "ustar"}
    return [Case("flutter", {**fixed, "u_range": [ustar / 2, 2 * ustar], "chi": c, "r": r}) for c, r in cells]


def lco_cases(common: dict, lco: dict, cells, t_end: float) -> list[Case]:
    return [Case("lco", {**common, **lco, "t_end": t_end, "chi": c, "r": r}) for c, r in cells]


def first_cases(aero: str, mount: str, model: str = "fom", ustar: float = 7.0, options: dict | None = None,
                march: dict | None = None) -> tuple[list[Case], list[Case]]:
    """The stability case of every cell of the default grid and the 3000-tau limit cycle each would
    have if it were unstable (for an estimate of a map's cost before it runs)."""
    common, lco = _common(aero, mount, model, ustar, options, march)
    cells = [(c, r) for c in default_grid(mount)[0] for r in default_grid(mount)[1]]
    return stability_cases(common, cells), lco_cases(common, lco, cells, T_END)


def _stability(rec: dict, ustar: float) -> str:
    """unstable or stable at U* from a cell's flutter case (module docstring), failed where the
    search did not end with an answer."""
    res = rec["result"] if isinstance(rec["result"], dict) else {}
    u_f, message = res.get("ustar_f"), res.get("message") or ""
    if u_f is not None:  # a message beside it: another mode unstable there, which may have crossed below U*
        return "unstable" if u_f < ustar else "failed" if message else "stable"
    if message.startswith("already unstable"):
        return "unstable"
    return "stable" if message.startswith("no flutter") else "failed"


def _status(rec: dict) -> str:
    """settled, growing, decayed (from the cycle measurement) or failed (the case did not run)."""
    if rec["status"] != "ok" or not isinstance(rec["result"], dict):
        return "failed"
    return rec["result"]["status"]


def _refine(best: dict, chis, rs, common: dict, lco: dict, out: Path, jobs, evaluations: int,
            store) -> dict | None:
    """Nelder-Mead on -power_common over (chi, log10 r) from the best cell, inside the grid's box;
    every evaluation is a cached lco case of 3000 tau (a cell that does not settle, or whose reduced
    model is refused, counts as no power: the full model's march is too dear for an evaluation)."""
    from scipy.optimize import minimize

    lo = np.array([min(chis), math.log10(min(rs))])
    hi = np.array([max(chis), math.log10(max(rs))])
    seen = {}

    def minus_power(x):
        x = np.clip(x, lo, hi)
        chi, r = float(x[0]), float(10.0 ** x[1])
        key = (round(chi, 12), round(r, 12))
        if key not in seen:
            rec = run_cases(lco_cases(common, lco, [key], T_END), ["chi", "r"], out / "refine", jobs, progress=False,
                            store=store)["records"][0]
            ok = _status(rec) == "settled"
            seen[key] = rec["result"]["power_common"] if ok else 0.0
        return -seen[key]

    x0 = np.array([best["chi"], math.log10(best["r"])])
    step = np.array([0.1 * (hi[0] - lo[0]) or 0.05, 0.25])
    res = minimize(minus_power, x0, method="Nelder-Mead", options={
        "maxfev": evaluations, "initial_simplex": [x0, x0 + [step[0], 0], x0 + [0, step[1]]], "xatol": 1e-3,
        "fatol": 1e-4 * best["power_common"]})
    x = np.clip(res.x, lo, hi)
    power = -minus_power(x)
    if power < best["power_common"]:
        return None
    return {"chi": float(x[0]), "r": float(10.0 ** x[1]), "power_common": power, "evaluations": len(seen)}


def plot(result: dict, path: str | Path, contours: dict | None = None) -> Path:
    """The map in the manner of the paper's Figure B: power_common in colour on log r against chi,
    stable cells blank, unsettled cells crossed, cells of a reduced map marched on the full model
    ringed, the optimum cell and the refined optimum marked;
    contours (another map's result on the same grid, e.g. strip theory's) as white lines."""
    from .plots import plt

    chis, rs = np.array(result["chi"]), np.array(result["r"])
    grid = _values(result, chis, rs)
    fig, ax = plt.subplots(figsize=(8, 5.5))
    mesh = ax.pcolormesh(10.0 ** _edges(np.log10(rs)), _edges(chis), grid, shading="flat", cmap="viridis")
    ax.set_xscale("log")
    fig.colorbar(mesh, ax=ax, label=r"mean power $P/(m b^2 \omega_\alpha^3)$")
    if contours is not None and np.isfinite(_values(contours, chis, rs)).sum() >= 4:
        cs = ax.contour(rs, chis, _values(contours, chis, rs), colors="white", linewidths=0.8)
        ax.clabel(cs, fontsize=7, fmt="%.2g")
    bad = [(r["r"], r["chi"]) for r in result["rows"] if r["status"] in ("growing", "decayed", "failed")]
    if bad:
        ax.plot(*zip(*bad), "x", color="red", ms=9, mew=2, ls="none", label="not settled")
    full = [(r["r"], r["chi"]) for r in result["rows"] if r["model"] == "fom" and result["model"] == "rom"]
    if full:
        ax.plot(*zip(*full), "s", mfc="none", mec="magenta", ms=11, mew=2, ls="none",
                label="full model (reduced model refused)")
    if result["optimum"]:
        o = result["optimum"]
        ax.plot(o["r"], o["chi"], "*", color="white", mec="black", ms=16, ls="none", label="optimum cell")
    if result["refined"]:
        o = result["refined"]
        ax.plot(o["r"], o["chi"], "o", color="orange", mec="black", ms=8, ls="none", label="refined optimum")
    ax.set_xlabel(r"load resistance $r = R C_p \omega_\alpha$")
    ax.set_ylabel(r"coupling $\chi$")
    ax.set_title(f"power map: {result['aero']} {result['model']}, {result['mount']}, U* = {result['ustar']:g} "
                 "(blank: stable)", fontsize=10)
    if bad or full or result["optimum"]:  # below the axes: inside, it hid the cells of high chi, where the optima lie
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=4, fontsize=8, frameon=False)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path


def _edges(x: np.ndarray) -> np.ndarray:
    """Cell edges around sorted centres x: the midpoints, and half a spacing beyond the ends (one
    centre: +- 5 %)."""
    x = np.asarray(x, dtype=float)
    if len(x) == 1:
        return np.array([x[0] - 0.05 * abs(x[0]), x[0] + 0.05 * abs(x[0])])
    mid = 0.5 * (x[1:] + x[:-1])
    return np.concatenate(([x[0] - (mid[0] - x[0])], mid, [x[-1] + (x[-1] - mid[-1])]))


def _values(result: dict, chis, rs) -> np.ndarray:
    """power_common on the (chi, r) grid, NaN where there is no value."""
    v = {(row["chi"], row["r"]): row["power_common"] for row in result["rows"]}
    return np.array([[np.nan if v.get((c, r)) is None else v[(c, r)] for r in rs] for c in chis], dtype=float)
