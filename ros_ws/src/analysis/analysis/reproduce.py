"""`aeroharvest reproduce`: every table and figure of the paper's results (section 4), as
campaigns of the command line's own cases (analysis.campaign: cached, resumable, on the local pool
or Dask).  No ROS.

Artifacts (`--only NAME ...`), each for strip theory, the flow model or both (`--aero`):

    modes     Table 1, the modes at U* 7 (plunge, chi 0.2, r 1)
    baseline  Table 2, the baseline flutter boundary (the flow model at M 0.1, 0.2, 0.3 and the
              mesh check 64x24, 128x48)
    flutter   Table 3 and Figure A, the flutter boundary against r for each mounting and chi
    power     Table 7 and Figure B, the power maps at U* 7 (strip theory's full model, the flow
              model's reduced model rebuilt per cell) and the flow model's full-model anchors
    lco       Table 4 and Figure C, the limit cycle against U*, full and reduced model, and Table 5,
              the reduced model's differences from the full one
    variants  Table 6, the reduced model's differences for the bases examined
    span      section 4.7, the full cycle projected onto the basis (what it can represent)
    shape     section 4.8, the orbit shape against the cycle size, and the flutter eigenvector's
    response  Figure D, pitch and plunge from rest and over two settled cycles

Every case the artifacts need is one command-line case; artifacts that need the same computation
share it (one case file in DIR/cases).  Strip theory marches as the companion paper did (Heun,
dt 0.05, its reduced model on the eigenvectors at U* 7 for every U*), the flow model with BDF2,
dt 0.2 (its reduced model built at each U*, as the paper does); all over 3000 tau, measured over
the last 1000.
The paper's printed values (analysis.paper_values) stand beside ours with the difference.
"""
from __future__ import annotations

import csv
import re
import time
from dataclasses import dataclass, field
from pathlib import Path

from aero_struct import InputError
from euler_flow.params import FlowParams

from . import paper_values as pv
from . import powermap as pm
from .campaign import Case, _jobs, code_version, forget_lost_histories, run_cases

ARTIFACTS = ("modes", "baseline", "flutter", "power", "lco", "variants", "span", "shape", "response")
AEROS = ("strip", "euler")
PAPER_MESH = "96x32"
#: the construction point of the paper's studies
POINT = {"mount": "plunge", "chi": 0.2, "r": 1.0}
USTAR = 7.0
BETA = 100.0
LCO_USTAR = {"strip": pv.LCO_USTAR_STRIP, "euler": tuple(pv.LCO)}
MARCH = {"strip": {"scheme": "heun", "dt": 0.05}, "euler": {"scheme": "bdf2", "dt": 0.2}}
T_END, WINDOW = 3000.0, 1000.0
#: the bases of Table 6 on each model (strip theory has two eligible pairs only)
VARIANTS = {"strip": tuple((b, u) for b, u in pv.VARIANTS if not b.startswith("pairs")), "euler": tuple(pv.VARIANTS)}
SPAN_BASES = {"strip": ("paper",), "euler": ("paper", "pairs:4")}
MOUNTS = ("plunge", "pitch", "flap")
#: the power maps: the model of each aerodynamic model's map (the paper maps the flow model with
#: its reduced model, strip theory with its full model)
MAP_MODEL = {"strip": "fom", "euler": "rom"}
#: typical seconds per case on one core of a 2-core machine (strip theory; the flow model on
#: 96x32, scaled with the cells to the power 1.2), for the estimate printed before a run: measured
#: (docs/campaigns.md), the reduced model's the mean over a run's reduced cycles, the tables' 15 and
#: the maps' 195 cells together (1.9 s on 2026-12-18)
COST_S = {("strip", "flutter"): 0.1, ("strip", "modes"): 0.05, ("strip", "lco", "fom"): 0.06,
          ("strip", "lco", "rom"): 0.1, ("strip", "project"): 0.2, ("strip", "rom"): 0.05,
          ("euler", "flutter"): 5.0, ("euler", "modes"): 20.0, ("euler", "lco", "fom"): 170.0,
          ("euler", "lco", "rom"): 2.0, ("euler", "project"): 190.0, ("euler", "rom"): 15.0}


@dataclass
class Plan:
    """The cases of a run by label (label -> Case), the power maps' apart (they run after, in
    stages); euler: the flow model's options given (mesh, far_field)."""

    out: Path
    euler: dict
    cases: dict = field(default_factory=dict)

    def add(self, label: str, command: str, params: dict) -> str:
        self.cases[label] = Case(command, params)
        return label

    def common(self, aero: str) -> dict:
        return {"aero": aero, **(self.euler if aero == "euler" else {})}

    def paper_far_field(self, aero: str) -> str | None:
        """The far field of the studies of the paper's bases (variants, span) where it is not the run's:
        the free stream when the flow model's is the wake, whose spectrum has no second pair of the
        section (docs/rom_method.md, section 2); else None."""
        ff = self.euler.get("far_field") or FlowParams().far_field
        return "freestream" if aero == "euler" and ff == "wake" else None

    def flutter(self, aero: str, mount: str = "none", chi: float = 0.2, r: float = 1.0, **extra) -> str:
        params = {**self.common(aero), **extra, "mount": mount, "chi": chi, "r": r}
        return self.add(flutter_label(aero, mount, chi, r, **extra), "flutter", params)

    def lco(self, aero: str, model: str, ustar: float, basis: str = "auto", beta: float = BETA,
            far_field: str | None = None, **point) -> str:
        """A limit cycle (far_field: another than the run's); the default basis and the paper's cubic
        spring at U* 7 carry the history Figure D draws."""
        point = {**POINT, **point}
        params = {**self.common(aero), **point, "ustar": ustar, "beta": beta, "model": model, **MARCH[aero],
                  "t_end": T_END, "window": WINDOW}
        if far_field is not None:
            params["far_field"] = far_field
        if model == "rom":
            params["basis"] = basis
            if aero == "strip":  # the companion paper's eigenvectors are those at U* 7 for every U*
                params["basis_at"] = USTAR
        if ustar == USTAR and beta == BETA and basis == "auto" and far_field is None and point == POINT:
            params["history"] = str(self.history(aero, model).resolve())
        return self.add(lco_label(aero, model, ustar, basis, beta, far_field, **point), "lco", params)

    def history(self, aero: str, model: str) -> Path:
        return self.out / "histories" / f"{aero}_{model}_ustar7.npz"


def flutter_label(aero: str, mount: str = "none", chi: float = 0.2, r: float = 1.0, **extra) -> str:
    return f"flutter/{aero}/{mount}/{chi!r}/{r!r}/" + "_".join(f"{k}{v}" for k, v in extra.items())


def lco_label(aero: str, model: str, ustar: float, basis: str = "auto", beta: float = BETA,
              far_field: str | None = None, **point) -> str:
    p = {**POINT, **point}
    return (f"lco/{aero}/{model}/{ustar!r}/{basis}/{beta!r}/{p['mount']}/{p['chi']!r}/{p['r']!r}"
            + ("" if far_field is None else f"/{far_field}"))


def span_label(aero: str, basis: str, far_field: str | None = None) -> str:
    return f"project/{aero}/{basis}" + ("" if far_field is None else f"/{far_field}")


def plan_cases(plan: Plan, names, aeros) -> None:
    """Every independent case of the artifacts `names` on the models `aeros`."""
    if "baseline" in names:  # the flow model's shift is from strip theory's baseline
        plan.flutter("strip")
    for aero in aeros:
        if "modes" in names:
            plan.add(f"modes/{aero}", "modes", {**plan.common(aero), **POINT, "ustar": USTAR})
        if "baseline" in names or "flutter" in names:
            plan.flutter(aero)
        if "baseline" in names and aero == "euler":
            for mach in (0.2, 0.3):
                plan.flutter(aero, mach=mach)
            if "mesh" not in plan.euler:
                for mesh in ("64x24", "128x48"):
                    plan.flutter(aero, mesh=mesh)
        if "flutter" in names:
            for mount in MOUNTS:
                for chi in pv.FLUTTER_CHI:
                    for r in pv.FLUTTER_R:
                        plan.flutter(aero, mount, chi, r)
        if "lco" in names:
            for u in LCO_USTAR[aero]:
                for model in ("fom", "rom"):
                    plan.lco(aero, model, u)
        ff = plan.paper_far_field(aero)
        if "variants" in names:
            for basis, u in VARIANTS[aero]:
                plan.lco(aero, "fom", u, far_field=ff)
                plan.lco(aero, "rom", u, basis, far_field=ff)
        if "span" in names:
            for basis in SPAN_BASES[aero]:
                plan.add(span_label(aero, basis, ff), "project", {**plan.common(aero), **POINT, "ustar": USTAR,
                                                                  "beta": BETA, "basis": basis,
                                                                  **({} if ff is None else {"far_field": ff})})
        if "shape" in names:
            for beta in pv.SHAPE_BETA:
                for model in ("fom", "rom"):
                    plan.lco(aero, model, USTAR, beta=beta)
            plan.add(f"rom/{aero}", "rom", {**plan.common(aero), **POINT, "ustar": USTAR, "beta": BETA})
        if "response" in names:
            for model in ("fom", "rom"):
                plan.lco(aero, model, USTAR)
        if "power" in names and aero == "euler":  # the full-model anchors
            for (mount, chi, k) in pv.POWER:
                plan.lco(aero, "fom", USTAR, mount=mount, chi=chi, r=pm.DEFAULT_R[k + 4])


def _cells(mesh: str | None) -> float:
    m = re.match(r"(\d+)x(\d+)", mesh or PAPER_MESH)
    return int(m.group(1)) * int(m.group(2))


def case_cost(case: Case) -> float:
    """Typical seconds of one case (COST_S), the flow model's scaled with its cells."""
    p = case.params
    aero = p["aero"]
    key = (aero, case.command, p.get("model", "fom")) if case.command == "lco" else (aero, case.command)
    cost = COST_S[key]
    if aero == "euler":
        cost *= (_cells(p.get("mesh")) / _cells(PAPER_MESH)) ** 1.2
    return cost


def _done(case: Case, store: Path, code: str) -> bool:
    return (store / f"{case.key(code)}.json").exists()


def map_cases(plan: Plan, aero: str, mount: str) -> tuple[list[Case], list[Case]]:
    """The power map's stability cases and the limit cycles its cells would have if all were unstable."""
    return pm.first_cases(aero, mount, MAP_MODEL[aero], USTAR, plan.euler if aero == "euler" else None,
                          MARCH[aero] if aero == "strip" else None)


def estimate(plan: Plan, names, aeros, jobs: int) -> tuple[float, int, int]:
    """(seconds, cases to run, cases done before) for the plan and the power maps, the maps' limit
    cycles counted for every cell not done (an upper bound on their number: a stable cell is not
    marched; not counted: a reduced map's cell whose reduced model is refused, which is marched
    again on the full model, analysis.powermap)."""
    store, code = plan.out / "cases", code_version()
    cases = list(plan.cases.values())
    if "power" in names:
        cases += [c for aero in aeros for mount in MOUNTS for group in map_cases(plan, aero, mount) for c in group]
    unique = {c.key(code): c for c in cases}
    todo = [c for c in unique.values() if not _done(c, store, code)]
    return sum(case_cost(c) for c in todo) / jobs, len(todo), len(unique) - len(todo)


def reproduce(aero: str = "all", only=None, out: str | Path = "results/reproduce", jobs: int | None = None,
              scheduler: str | None = None, euler: dict | None = None, say=print) -> dict:
    """Run every case the artifacts need, then write their tables (CSV and markdown), figures (PNG)
    and DIR/index.md.  Returns {artifact: [files]}, the counts and the wall time."""
    from . import reproduce_tables as tables

    if aero not in (*AEROS, "all"):
        raise InputError(f"--aero must be strip, euler or all, got {aero!r}")
    names = tuple(only) if only else ARTIFACTS
    unknown = [n for n in names if n not in ARTIFACTS]
    if unknown:
        raise InputError(f"--only: unknown artifact {unknown[0]!r}; known: {', '.join(ARTIFACTS)}")
    aeros = AEROS if aero == "all" else (aero,)
    n_jobs = _jobs(jobs)
    out = Path(out)
    plan = Plan(out, dict(euler or {}))
    plan_cases(plan, names, aeros)
    forget_lost_histories(plan.cases.values(), out / "cases")
    seconds, n_todo, n_done = estimate(plan, names, aeros, n_jobs)
    say(f"reproduce: {', '.join(names)} on {' and '.join(aeros)}: {n_todo} cases to run, {n_done} done before; "
        f"about {duration(seconds)} on {n_jobs} worker{'s' * (n_jobs > 1)} (typical case costs on a 2-core machine"
        + ("; every power-map cell not done counted as marched, and none refused by the reduced model)"
           if "power" in names else ")"))
    wall0 = time.perf_counter()
    res = run_cases(list(plan.cases.values()), [], out / "campaign", n_jobs, scheduler=scheduler,
                    store=out / "cases", name="reproduce")
    records = dict(zip(plan.cases, res["records"]))
    maps = {}
    if "power" in names:
        for a in aeros:
            for mount in MOUNTS:
                maps[(a, mount)] = pm.power_map(
                    a, mount, MAP_MODEL[a], ustar=USTAR, out=out / "power" / f"{a}_{mount}", jobs=n_jobs,
                    scheduler=scheduler, options=plan.euler if a == "euler" else None, refine=0, progress=say,
                    march=MARCH[a] if a == "strip" else None, store=out / "cases")
    files = tables.write_all(plan, records, maps, names, aeros)
    wall = time.perf_counter() - wall0
    failed = sum(r["status"] != "ok" for r in records.values())
    index = tables.write_index(out, files, names, aeros, wall, seconds, failed, plan.euler)
    say(f"reproduce: {sum(len(f) for f in files.values())} tables and figures in {out} ({duration(wall)}); "
        f"{index}")
    return {"files": {k: [str(p) for p in v] for k, v in files.items()}, "failed": failed, "wall_s": wall,
            "estimate_s": seconds, "cases": len(plan.cases), "index": str(index)}


def duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def write_csv(path: Path, columns, rows) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(columns), extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    return path
