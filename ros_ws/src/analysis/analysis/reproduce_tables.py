"""The tables (CSV and markdown) and DIR/index.md of `aeroharvest reproduce`, from the finished
cases of analysis.reproduce; the figures are in analysis.reproduce_figures.  No ROS.

Fixed file names and columns (for other tools to read):
    flutter_table.csv  aero, mount, chi, r, ustar_f, omega_f (the baselines as mount none)
    lco_table.csv      aero, model, ustar, alpha, xi, delta, v, power, power_common, period, status
    power_table.csv    aero, model, mount, chi, r, power_common
and beside them modes_table, baseline_table, nrom_table, variants_table, span_table and
shape_table (.csv and .md), each with the paper's printed value and the difference where it
prints one.
"""
from __future__ import annotations

import math
from pathlib import Path

from aero_struct.cycles import differences
from aero_struct.stability import match_one_to_one

from . import paper_values as pv
from . import powermap as pm
from . import reproduce_figures as figures
from .campaign import code_version
from .reproduce import (
    LCO_USTAR,
    MOUNTS,
    PAPER_MESH,
    SPAN_BASES,
    USTAR,
    VARIANTS,
    flutter_label,
    lco_label,
    span_label,
    write_csv,
)

LCO_COLUMNS = ("aero", "model", "ustar", "alpha", "xi", "delta", "v", "power", "power_common", "period", "status")
FLUTTER_COLUMNS = ("aero", "mount", "chi", "r", "ustar_f", "omega_f")
POWER_COLUMNS = ("aero", "model", "mount", "chi", "r", "power_common")
ERRORS = pv.NROM_KEYS  # alpha, xi, delta, v, power, period: the reduced model's percent differences
NAMES = {"strip": "strip theory", "euler": "flow model"}
TITLES = {"modes": "Table 1: modes at U* 7", "baseline": "Table 2: baseline flutter boundary",
          "flutter": "Table 3 and Figure A: flutter boundary against load resistance",
          "power": "Table 7 and Figure B: power maps at U* 7",
          "lco": "Tables 4 and 5, Figure C: limit cycle against U*",
          "variants": "Table 6: the bases examined", "span": "Section 4.7: what the basis can represent",
          "shape": "Section 4.8: the orbit shape", "response": "Figure D: the response at U* 7"}


def fmt(x, digits: int = 4) -> str:
    """A number in `digits` significant digits; -- for none or not finite."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "--"
    if isinstance(x, str):
        return x
    if x == 0:
        return "0"
    if 1e-3 <= abs(x) < 1e5:
        return f"{x:.{max(digits - 1 - int(math.floor(math.log10(abs(x)))), 0)}f}"
    return f"{x:.{digits - 1}e}"


def pct(x) -> str:
    return "--" if x is None or not math.isfinite(x) else f"{x:+.1f}"


def diff_pct(ours, paper):
    if ours is None or paper is None or paper == 0 or not math.isfinite(ours):
        return None
    return 100.0 * (ours / paper - 1.0)


def write_md(path: Path, title: str, header, rows, notes: str = "") -> Path:
    lines = [f"# {title}", ""]
    if notes:
        lines += [notes, ""]
    lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


class Results:
    """The finished cases by label, and the rows of the power maps."""

    def __init__(self, plan, records: dict, maps: dict):
        self.plan, self.records, self.maps = plan, records, maps

    def get(self, label: str) -> dict | None:
        """The case's JSON if it ran and succeeded, else None."""
        rec = self.records.get(label)
        return rec["result"] if rec is not None and rec["status"] == "ok" else None

    def error(self, label: str) -> str:
        rec = self.records.get(label)
        return "not run" if rec is None else (rec["error"] or rec["status"])

    def lco(self, *args, **kwargs) -> dict | None:
        """The settled cycle of a limit-cycle case (reproduce.lco_label's arguments), else None."""
        res = self.get(lco_label(*args, **kwargs))
        return res if res is not None and res["status"] == "settled" else None

    def flutter(self, *args, **kwargs) -> dict | None:
        return self.get(flutter_label(*args, **kwargs))


def write_all(plan, records: dict, maps: dict, names, aeros) -> dict[str, list[Path]]:
    res = Results(plan, records, maps)
    out = plan.out
    writers = {"modes": _modes, "baseline": _baseline, "flutter": _flutter, "power": _power, "lco": _lco,
               "variants": _variants, "span": _span, "shape": _shape, "response": _response}
    return {name: writers[name](res, out, aeros) for name in names}


def _modes(res: Results, out: Path, aeros) -> list[Path]:
    rows, md = [], []
    for aero in aeros:
        got = res.get(f"modes/{aero}")
        if got is None:
            md.append((NAMES[aero], f"failed: {res.error(f'modes/{aero}')}", "", "", "", ""))
            continue
        ours = [m for m in got["modes"] if m["imag"] >= 0.0]
        paper = pv.MODES if aero == "euler" else ()
        # each printed mode against the nearest of ours, one to one, nearest pairs first
        pairs = match_one_to_one([complex(o["real"], o["imag"]) for o in ours], [complex(*p[:2]) for p in paper])
        match = {i: paper[j] for i, j in pairs.items()}
        for i, m in enumerate(ours):
            p = match.get(i)
            rows.append({"aero": aero, **{k: m[k] for k in ("real", "imag", "type", "kind", "share_plunge",
                                                              "share_pitch", "share_flap")},
                         "paper_real": p[0] if p else None, "paper_imag": p[1] if p else None})
            shares = f"{m['share_plunge']:.2f} / {m['share_pitch']:.2f} / {m['share_flap']:.2f}"
            lam = f"{m['real']:+.5f} {'+-' if m['imag'] > 0 else ''} {m['imag']:.5f}i" if m["imag"] > 0 else \
                f"{m['real']:+.5f}"
            printed = "" if p is None else (f"{p[0]:+.5f} +- {p[1]:.5f}i" if p[1] else f"{p[0]:+.5f}")
            d = "" if p is None else f"{m['real'] - p[0]:+.5f}, {m['imag'] - p[1]:+.5f}i"
            md.append((NAMES[aero], lam, m["kind"], shares, printed, d))
    csv = write_csv(out / "modes_table.csv", ("aero", "real", "imag", "type", "kind", "share_plunge", "share_pitch",
                                               "share_flap", "paper_real", "paper_imag"), rows)
    return [csv, write_md(out / "modes_table.md", TITLES["modes"], (
        "model", "eigenvalue (ours)", "kind", "plunge / pitch / flap", "paper", "ours - paper"), md,
        "Plunge mounting, chi 0.2, r 1, U* 7, M 0.1; pairs once (+- i). Each printed mode (the paper's Table 1, "
        "the flow model) stands beside the nearest of ours, one to one (nearest pairs first).")]


def _baseline(res: Results, out: Path, aeros) -> list[Path]:
    strip = res.flutter("strip")
    cases = [("strip", None, None, {})]
    if "euler" in aeros:
        mesh = res.plan.euler.get("mesh", PAPER_MESH)
        cases += [("euler", m, mesh, {"mach": m} if m != 0.1 else {}) for m in (0.1, 0.2, 0.3)]
        if "mesh" not in res.plan.euler:
            cases += [("euler", 0.1, mesh, {"mesh": mesh}) for mesh in ("64x24", "128x48")]
    rows, md = [], []
    for aero, mach, mesh, extra in cases:
        got = res.flutter(aero, **extra)
        paper = pv.BASELINE.get((aero, mach, mesh), (None, None))
        u, w = (got["ustar_f"], got["omega_f"]) if got else (None, None)
        shift = diff_pct(u, strip["ustar_f"]) if strip and aero == "euler" else None
        row = {"aero": aero, "mach": mach, "mesh": mesh, "ustar_f": u, "omega_f": w, "shift_percent": shift,
               "paper_ustar_f": paper[0], "paper_omega_f": paper[1], "ustar_f_diff_percent": diff_pct(u, paper[0]),
               "omega_f_diff_percent": diff_pct(w, paper[1])}
        rows.append(row)
        md.append((NAMES[aero], "incompressible" if mach is None else f"{mach:g}", mesh or "", fmt(u, 6), fmt(w, 4),
                   pct(shift), fmt(paper[0], 5), fmt(paper[1], 3), pct(row["ustar_f_diff_percent"]),
                   pct(row["omega_f_diff_percent"])))
    csv = write_csv(out / "baseline_table.csv", rows[0].keys(), rows)
    return [csv, write_md(out / "baseline_table.md", TITLES["baseline"], (
        "model", "M", "mesh", "U*_F", "omega_F", "shift from strip [%]", "paper U*_F", "paper omega_F",
        "U*_F diff [%]", "omega_F diff [%]"), md, "No transducer; shift: the flow model from strip theory.")]


def _flutter(res: Results, out: Path, aeros) -> list[Path]:
    rows = []
    for aero in aeros:
        base = res.flutter(aero)
        rows.append({"aero": aero, "mount": "none", "chi": None, "r": None,
                     "ustar_f": base and base["ustar_f"], "omega_f": base and base["omega_f"]})
        for mount in MOUNTS:
            for chi in pv.FLUTTER_CHI:
                for r in pv.FLUTTER_R:
                    got = res.flutter(aero, mount, chi, r)
                    rows.append({"aero": aero, "mount": mount, "chi": chi, "r": r,
                                 "ustar_f": got and got["ustar_f"], "omega_f": got and got["omega_f"]})
    csv = write_csv(out / "flutter_table.csv", FLUTTER_COLUMNS, rows)
    value = {(r["aero"], r["mount"], r["chi"], r["r"]): r["ustar_f"] for r in rows}
    base = " / ".join(fmt(value.get((a, "none", None, None)), 5) for a in aeros)
    md = [("baseline", "", *[base] * len(pv.FLUTTER_R))]
    for mount in MOUNTS:
        for chi in pv.FLUTTER_CHI:
            md.append((mount, f"{chi:.2f}", *[" / ".join(fmt(value.get((a, mount, chi, r)), 5) for a in aeros)
                                               for r in pv.FLUTTER_R]))
    text = write_md(out / "flutter_table.md", TITLES["flutter"], ("mounting", "chi", *[f"r = {r:g}" for r in
                                                                                        pv.FLUTTER_R]), md,
                    f"U*_F, {' / '.join(NAMES[a] for a in aeros)} (the paper withholds its values).")
    return [csv, text, figures.figure_a(rows, aeros, out / "figure_A.png")]


def _power(res: Results, out: Path, aeros) -> list[Path]:
    files, rows, md = [], [], []
    cell_power = {}
    for (aero, mount), m in res.maps.items():
        for row in m["rows"]:
            # keyed by the model that gave the cell: a reduced map's cell marched on the full model
            # (its reduced model refused, analysis.powermap) is no reduced value
            cell_power[(aero, row["model"], mount, row["chi"], row["r"])] = row["power_common"]
    for (mount, chi, k), (p_rom, p_fom, p_diff) in pv.POWER.items():
        r = pm.DEFAULT_R[k + 4]
        anchor = res.lco("euler", "fom", USTAR, mount=mount, chi=chi, r=r) if "euler" in aeros else None
        strip = cell_power.get(("strip", "fom", mount, chi, r))
        rom = cell_power.get(("euler", "rom", mount, chi, r))
        fom = anchor and anchor["power_common"]
        for aero, model, value in (("strip", "fom", strip), ("euler", "rom", rom), ("euler", "fom", fom)):
            if aero in aeros:
                rows.append({"aero": aero, "model": model, "mount": mount, "chi": chi, "r": r, "power_common": value})
        scale = lambda x: None if x is None else 1e5 * x  # noqa: E731
        md.append((mount, f"{chi:.2f}", fmt(r, 3), fmt(scale(strip)), f"{fmt(scale(rom))} ({p_rom:.2f})",
                   f"{fmt(scale(fom))} ({p_fom:.2f})", pct(diff_pct(fom, strip)), pct(diff_pct(rom, fom)),
                   pct(p_diff)))
    optima = []
    for (aero, mount), m in res.maps.items():
        best = m["optimum"]
        rows_ = [r for r in m["rows"] if r["status"] != "stable"]
        if best:
            rows.append({"aero": aero, "model": best["model"], "mount": mount, "chi": best["chi"], "r": best["r"],
                         "power_common": best["power_common"]})
        paper = pv.OPTIMUM[mount]
        statuses = [f"{k} {v}" for k, v in m["counts"].items() if v]
        if m["full_model_cells"]:
            statuses.append(pm.full_model_phrase(m["full_model_cells"]))
        optimum = "--" if not best else f"chi {best['chi']:g}, r {best['r']:.3g}: {fmt(1e5 * best['power_common'])}" + (
            f" ({best['model']})" if best["model"] != m["model"] else "")
        optima.append((NAMES[aero], m["model"], mount, f"{len(rows_)} of {len(m['rows'])}", ", ".join(statuses),
                       optimum, f"chi {paper[0]:g}, r {paper[1]:g}"))
        png = out / f"figure_B_{aero}_{mount}.png"
        contours = res.maps.get(("strip", mount)) if aero == "euler" else None
        files.append(pm.plot(m, png, contours))
        files.append(out / "power" / f"{aero}_{mount}" / "powermap.csv")
    csv = write_csv(out / "power_table.csv", POWER_COLUMNS, rows)
    text = write_md(out / "power_table.md", TITLES["power"], (
        "mounting", "chi", "r", "strip, full", "flow, reduced (paper)", "flow, full (paper)", "full, flow to strip [%]",
        "flow, reduced to full [%]", "paper: reduced to full [%]"), md,
        "Mean power x 1e5 on the common mechanical reference at the paper's anchor cells (r = 10^(k/4)); the "
        "paper's value in brackets (its strip column is withheld). The maps' optima (the best settled cell; "
        "the paper: the same cell in both models):\n\n| model | map | mounting | unstable cells | statuses | optimum "
        "(x 1e5) | paper's optimum |\n|---|---|---|---|---|---|---|\n" + "\n".join(
            "| " + " | ".join(o) + " |" for o in optima) + f"\n\nThe paper: {pv.PITCH_UNSTABLE_CELLS} of the 104 "
        "pitch cells unstable on the flow model; the flap optimum 0.0151e-5 at chi 1, r 1.")
    return [csv, text, *files]


def _lco(res: Results, out: Path, aeros) -> list[Path]:
    rows, md, err_rows, err_md = [], [], [], []
    for aero in aeros:
        for u in LCO_USTAR[aero]:
            got = {}
            for model in ("fom", "rom"):
                label = lco_label(aero, model, u)
                r = res.get(label)
                got[model] = res.lco(aero, model, u)
                status = r["status"] if r else f"failed: {res.error(label)}"
                vals = got[model] or {}
                rows.append({"aero": aero, "model": model, "ustar": u, **{k: vals.get(k) for k in LCO_COLUMNS[3:-1]},
                             "status": status})
                paper = pv.LCO.get(u, {}).get(model) if aero == "euler" else None
                cells = []
                for i, k in enumerate(pv.LCO_KEYS):
                    p = paper[i] if paper else None
                    paper_cell = "" if p is None else f" ({fmt(p, 3)}, {pct(diff_pct(vals.get(k), p))})"
                    cells.append(fmt(vals.get(k)) + paper_cell)
                md.append((NAMES[aero], model, f"{u:g}", *cells, fmt(vals.get("period"), 5), status))
            if got["fom"] and got["rom"]:
                d = differences(got["rom"], got["fom"], ERRORS)
                paper = pv.NROM.get(u) if aero == "euler" else None
                err_rows.append({"aero": aero, "ustar": u, **d,
                                 **{f"paper_{k}": (paper[i] if paper else None) for i, k in enumerate(ERRORS)}})
                err_md.append((NAMES[aero], f"{u:g}", *[pct(d[k]) + ("" if not paper else f" ({paper[i]:+.1f})")
                                                         for i, k in enumerate(ERRORS)]))
    files = [write_csv(out / "lco_table.csv", LCO_COLUMNS, rows),
             write_md(out / "lco_table.md", TITLES["lco"], ("model", "", "U*", "alpha", "xi", "v", "<p>", "period",
                                                            "status"), md,
                      "Plunge mounting, chi 0.2, r 1, beta_alpha 100; strip theory by Heun dt 0.05, the flow model by "
                      "BDF2 dt 0.2, 3000 tau, measured over whole cycles in the last 1000; <p> on the mounting's own "
                      "reference. In brackets the paper's value and our difference from it in percent (its strip "
                      "rows are withheld); -- where the response decays (below the boundary).")]
    if err_rows:
        files += [write_csv(out / "nrom_table.csv", err_rows[0].keys(), err_rows),
                  write_md(out / "nrom_table.md", "Table 5: the reduced model's differences from the full model",
                           ("model", "U*", *ERRORS), err_md,
                           "Percent of the full-model value (the period too); in brackets the paper's (the flow "
                           "model's two-pair model).")]
    return [*files, figures.figure_c(rows, aeros, out / "figure_C.png")]


#: where the flow model's rows of the paper's bases come from when the run's far field is the wake
FREE_STREAM_NOTE = ("Where the run's flow model has the wake far field (the default), its rows are on the free "
                    "stream (`--far-field freestream`): the paper's bases need a second pair that the wake's "
                    "spectrum does not have (docs/rom_method.md, section 2).")


def _variants(res: Results, out: Path, aeros) -> list[Path]:
    rows, md = [], []
    for aero in aeros:
        ff = res.plan.paper_far_field(aero)
        for basis, u in VARIANTS[aero]:
            fom, rom = res.lco(aero, "fom", u, far_field=ff), res.lco(aero, "rom", u, basis, far_field=ff)
            d = differences(rom, fom, ERRORS) if fom and rom else {}
            words, _, paper = pv.VARIANTS[(basis, u)] if aero == "euler" else (basis, None, None)
            rows.append({"aero": aero, "basis": basis, "ustar": u, "rom_states": rom and rom["rom_modes"],
                         **{k: d.get(k) for k in ERRORS},
                         **{f"paper_{k}": (paper[i] if paper else None) for i, k in enumerate(ERRORS)}})
            md.append((NAMES[aero], f"{basis} ({words})" if aero == "euler" else basis, f"{u:g}",
                       rom["rom_modes"] if rom else "--",
                       *[pct(d.get(k)) + ("" if not paper else f" ({paper[i]:+.1f})") for i, k in enumerate(ERRORS)]))
    return [write_csv(out / "variants_table.csv", rows[0].keys(), rows),
            write_md(out / "variants_table.md", TITLES["variants"], ("model", "basis", "U*", "states", *ERRORS), md,
                     "The reduced model's differences from the full model in percent, plunge mounting, chi 0.2, r 1; "
                     "in brackets the paper's (the flow model). " + FREE_STREAM_NOTE)]


def _span(res: Results, out: Path, aeros) -> list[Path]:
    rows, md = [], []
    for aero in aeros:
        for basis in SPAN_BASES[aero]:
            got = res.get(span_label(aero, basis, res.plan.paper_far_field(aero)))
            paper = pv.SPAN.get(basis, {}) if aero == "euler" else {}
            for k in ERRORS:
                proj = got["projected_error_percent"].get(k) if got else None
                rom = got["rom_error_percent"].get(k) if got else None
                pp, pr = paper.get("projected", {}).get(k), paper.get("rom", {}).get(k)
                rows.append({"aero": aero, "basis": basis, "quantity": k, "projected_percent": proj,
                             "rom_percent": rom, "paper_projected_percent": pp, "paper_rom_percent": pr})
                md.append((NAMES[aero], basis, k, pct(proj) + ("" if pp is None else f" ({pp:+.1f})"),
                           pct(rom) + ("" if pr is None else f" ({pr:+.1f})")))
    return [write_csv(out / "span_table.csv", rows[0].keys(), rows),
            write_md(out / "span_table.md", TITLES["span"], ("model", "basis", "quantity", "projected [%]",
                                                             "reduced march [%]"), md,
                     "U* 7: the full model's cycle projected onto the basis (the best it can represent) and the "
                     "reduced model's own march, both from the full model in percent (the reduced march here by "
                     "BDF2 dt 0.2, as `aeroharvest project` does); in brackets the paper's. " + FREE_STREAM_NOTE)]


def _shape(res: Results, out: Path, aeros) -> list[Path]:
    rows, md = [], []
    for aero in aeros:
        for beta in pv.SHAPE_BETA:
            fom, rom = res.lco(aero, "fom", USTAR, beta=beta), res.lco(aero, "rom", USTAR, beta=beta)
            row = {"aero": aero, "beta": beta, "fom_alpha": fom and fom["alpha"],
                   "fom_ratio": fom and fom["ratio_xi_alpha"], "fom_phase_deg": fom and fom["phase_xi_alpha_deg"],
                   "rom_ratio": rom and rom["ratio_xi_alpha"], "rom_phase_deg": rom and rom["phase_xi_alpha_deg"],
                   "rom_ratio_error_percent": diff_pct(rom and rom["ratio_xi_alpha"], fom and fom["ratio_xi_alpha"]),
                   "rom_xi_error_percent": diff_pct(rom and rom["xi"], fom and fom["xi"])}
            rows.append(row)
            md.append((NAMES[aero], fmt(beta), fmt(row["fom_alpha"]),
                       f"{fmt(row['fom_ratio'])}, {fmt(row['fom_phase_deg'], 2)} deg",
                       f"{fmt(row['rom_ratio'])}, {fmt(row['rom_phase_deg'], 3)} deg",
                       pct(row["rom_ratio_error_percent"]), pct(row["rom_xi_error_percent"])))
        got = res.get(f"rom/{aero}")
        flutter = next((m for m in got["modes"] if m["role"] == "flutter"), None) if got else None
        rows.append({"aero": aero, "beta": "eigenvector", "fom_alpha": None, "fom_ratio": None, "fom_phase_deg": None,
                     "rom_ratio": flutter and flutter["ratio_xi_alpha"],
                     "rom_phase_deg": flutter and flutter["phase_xi_alpha_deg"]})
        md.append((NAMES[aero], "flutter eigenvector", "", "",
                   "--" if not flutter else f"{fmt(flutter['ratio_xi_alpha'])}, "
                   f"{fmt(flutter['phase_xi_alpha_deg'], 3)} deg", "", ""))
    s = pv.SHAPE
    notes = ("U* 7, plunge mounting, chi 0.2, r 1: the plunge-to-pitch amplitude ratio and the phase of xi on "
             "alpha (positive: the plunge, positive down, leads) of the settled cycle, full and reduced model, as "
             "the cubic spring makes the cycle four times larger. The paper (the flow model): full "
             f"{s['fom'][0]}, {s['fom'][1]} deg; reduced {s['rom'][0]}, {s['rom'][1]} deg; eigenvector "
             f"{s['eigenvector'][0]}, {s['eigenvector'][1]} deg; the full ratio "
             f"{', '.join(map(str, pv.SHAPE_FOM_RATIO))} "
             f"and the reduced plunge error +{pv.SHAPE_ROM_XI_ERROR[0]} to +{pv.SHAPE_ROM_XI_ERROR[1]} % over the "
             "fourfold range.")
    return [write_csv(out / "shape_table.csv", rows[0].keys(), rows),
            write_md(out / "shape_table.md", TITLES["shape"], ("model", "beta_alpha", "full alpha", "full ratio, phase",
                                                               "reduced ratio, phase", "ratio error [%]",
                                                               "plunge error [%]"), md, notes)]


def _response(res: Results, out: Path, aeros) -> list[Path]:
    histories = {(a, m): res.plan.history(a, m) for a in aeros for m in ("fom", "rom")}
    return [figures.figure_d({k: p for k, p in histories.items() if p.exists()}, out / "figure_D.png")]


def write_index(out: Path, files: dict, names, aeros, wall: float, estimate: float, failed: int,
                euler: dict) -> Path:
    from .reproduce import duration

    lines = ["# aeroharvest reproduce", "",
             f"The paper's results (section 4) on {' and '.join(NAMES[a] for a in aeros)}; code version "
             f"{code_version()}" + (f"; the flow model with {', '.join(f'{k} {v}' for k, v in euler.items())}"
                                    if euler else "") + ".",
             f"Wall time {duration(wall)} (estimated {duration(estimate)}); "
             + (f"**{failed} case{'s' if failed > 1 else ''} failed** (their error lines in the tables and "
                "campaign/results.csv)."
                if failed else "every case finished."), ""]
    for name in names:
        lines.append(f"## {TITLES[name]}")
        lines.append("")
        for path in files.get(name, []):
            path = Path(path)
            rel = path.relative_to(out) if path.is_relative_to(out) else path
            lines.append(f"- ![{rel}]({rel})" if path.suffix == ".png" else f"- [{rel}]({rel})")
        lines.append("")
    index = out / "index.md"
    index.write_text("\n".join(lines))
    return index
