"""`aeroharvest reproduce` (analysis.reproduce): the whole strip-theory part, its fixed files and
columns, the physics its tables must show, its figures and index, and a rerun that computes
nothing; the flow model's tables on a coarse mesh; bad input refused before any case runs."""
import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from analysis import paper_values as pv
from analysis import reproduce as rp
from analysis.reproduce_tables import FLUTTER_COLUMNS, LCO_COLUMNS, POWER_COLUMNS

BIN = Path(sys.executable).parent


def aeroharvest(*argv, timeout=900):
    return subprocess.run([str(BIN / "aeroharvest"), *argv], capture_output=True, text=True, timeout=timeout)


def table(path: Path) -> list[dict]:
    with open(path) as f:
        return list(csv.DictReader(f))


def num(x: str) -> float | None:
    return None if x in ("", "None") else float(x)


@pytest.fixture(scope="module")
def strip_run(tmp_path_factory):
    """The whole strip-theory part, once, on two workers (about 15 s on 2 cores)."""
    out = tmp_path_factory.mktemp("reproduce")
    p = aeroharvest("reproduce", "--aero", "strip", "--jobs", "2", "--out", str(out), "--json")
    assert p.returncode == 0, p.stderr[-2000:]
    return out, json.loads(p.stdout), p.stderr


def test_the_flutter_table_has_its_columns_and_the_paper_s_trends(strip_run):
    out, _, _ = strip_run
    rows = table(out / "flutter_table.csv")
    assert list(rows[0]) == list(FLUTTER_COLUMNS)
    assert len(rows) == 1 + 3 * 4 * 5  # the baseline and 3 mountings x 4 couplings x 5 resistances
    base = num(rows[0]["ustar_f"])
    assert rows[0]["mount"] == "none" and base == pytest.approx(6.32459194, abs=1e-8)
    cells = {(r["mount"], float(r["chi"]), float(r["r"])): num(r["ustar_f"]) for r in rows[1:]}
    assert all(u is not None for u in cells.values())
    for (mount, chi, r), u in cells.items():
        if r == 0.01:  # a short-circuited transducer exerts (almost) no force
            assert abs(u / base - 1) < 1e-3, (mount, chi)
        elif r >= 1.0:  # pitch stabilising; plunge and flap destabilising (the paper, section 4.3)
            assert (u > base) if mount == "pitch" else (u < base), (mount, chi, r)
    # each cell is the flutter command's own answer
    p = aeroharvest("flutter", "--mount", "pitch", "--chi", "0.5", "--r", "10", "--json")
    assert cells[("pitch", 0.5, 10.0)] == json.loads(p.stdout)["ustar_f"]


def test_the_limit_cycle_table_decays_below_the_boundary_and_settles_above(strip_run):
    out, _, _ = strip_run
    rows = table(out / "lco_table.csv")
    assert list(rows[0]) == list(LCO_COLUMNS)
    assert [(r["model"], float(r["ustar"])) for r in rows] == [(m, u) for u in pv.LCO_USTAR_STRIP
                                                                for m in ("fom", "rom")]
    for r in rows:
        below = float(r["ustar"]) < 6.32459194  # the plunge cell chi 0.2, r 1 flutters at 6.3069
        assert r["status"] == ("decayed" if below else "settled"), r
    fom = {float(r["ustar"]): r for r in rows if r["model"] == "fom"}
    rom = {float(r["ustar"]): r for r in rows if r["model"] == "rom"}
    # the companion paper's march (Heun, dt 0.05) through the command line gives the same cycle
    p = aeroharvest("lco", "--scheme", "heun", "--dt", "0.05", "--beta", "100", "--json")
    cycle = json.loads(p.stdout)
    for k in ("alpha", "xi", "v", "power", "period"):
        assert float(fom[7.0][k]) == pytest.approx(cycle[k], rel=1e-12)
    # strip theory's four-state model: the pitch to a percent, a fifth of the voltage lost (the paper, 4.6)
    assert float(rom[7.0]["alpha"]) == pytest.approx(float(fom[7.0]["alpha"]), rel=0.01)
    assert -0.25 < float(rom[7.0]["v"]) / float(fom[7.0]["v"]) - 1 < -0.15
    # the amplitude grows as the square root of the excess velocity: alpha^2 linear in U* near onset
    a2 = [float(fom[u]["alpha"]) ** 2 for u in (6.4, 6.6, 6.8)]
    assert (a2[2] - a2[1]) / (a2[1] - a2[0]) == pytest.approx(1.0, abs=0.3)
    nrom = table(out / "nrom_table.csv")
    assert len(nrom) == 8 and float(nrom[3]["v"]) == pytest.approx(
        100 * (float(rom[7.0]["v"]) / float(fom[7.0]["v"]) - 1), rel=1e-9)


def test_the_power_table_and_maps_put_the_optimum_in_the_paper_s_cells(strip_run):
    out, _, _ = strip_run
    rows = table(out / "power_table.csv")
    assert list(rows[0]) == list(POWER_COLUMNS)
    for r, (mount, chi, k) in zip(rows[:6], pv.POWER):
        assert (r["aero"], r["model"], r["mount"], float(r["chi"])) == ("strip", "fom", mount, chi)
        assert float(r["r"]) == pytest.approx(10 ** (k / 4), rel=1e-12) and float(r["power_common"]) > 0
    optima = {r["mount"]: (float(r["chi"]), float(r["r"]), float(r["power_common"])) for r in rows[6:]}
    for mount in ("plunge", "pitch", "flap"):  # the paper: the same optimum cell in both models
        chi, r = pv.OPTIMUM[mount]
        assert optima[mount][0] == chi and optima[mount][1] == pytest.approx(r, rel=2e-3), mount
    assert 2e2 < optima["plunge"][2] / optima["flap"][2] < 2e3  # "three orders below"
    mapped = table(out / "power" / "strip_plunge" / "powermap.csv")
    assert len(mapped) == 8 * 13


def test_the_orbit_shape_of_strip_theory_is_self_similar_in_the_cubic_spring(strip_run):
    """With linear aerodynamics the cubic spring is the only nonlinearity: x -> s x maps the cycle of
    beta onto that of beta / s^2, so four times the amplitude at beta / 16 and the same shape."""
    out, _, _ = strip_run
    rows = [r for r in table(out / "shape_table.csv") if r["beta"] != "eigenvector"]
    alpha = {float(r["beta"]): float(r["fom_alpha"]) for r in rows}
    assert alpha[25.0] / alpha[100.0] == pytest.approx(2.0, rel=1e-4)
    assert alpha[6.25] / alpha[100.0] == pytest.approx(4.0, rel=1e-4)
    for key in ("fom_ratio", "rom_ratio"):
        assert float(rows[2][key]) == pytest.approx(float(rows[0][key]), rel=1e-4)


def test_figures_index_and_a_rerun_that_computes_nothing(strip_run):
    out, res, err = strip_run
    assert err.splitlines()[0].startswith("reproduce: modes, baseline, flutter, power, lco, variants, span, shape, "
                                          "response on strip: ") and "about" in err.splitlines()[0]
    assert res["failed"] == 0
    index = (out / "index.md").read_text()
    files = [Path(f) for fs in res["files"].values() for f in fs]
    for name in ("figure_A", "figure_C", "figure_D", "figure_B_strip_plunge", "figure_B_strip_pitch",
                 "figure_B_strip_flap"):
        png = out / f"{name}.png"
        assert png in files and png.stat().st_size > 10_000 and f"]({name}.png)" in index
    for f in files:
        assert f.exists() and str(f.relative_to(out)) in index, f
    before = (out / "lco_table.csv").read_text()
    p = aeroharvest("reproduce", "--aero", "strip", "--only", "lco", "--out", str(out), "--json")
    assert p.returncode == 0, p.stderr
    assert ": 0 cases to run, 20 done before" in p.stderr.splitlines()[0]
    assert (out / "lco_table.csv").read_text() == before
    # the estimate knows the maps' cases: left are the limit cycles of the 42 stable pitch cells,
    # counted as if they would run (an upper bound), never run
    plan = rp.Plan(out, {})
    rp.plan_cases(plan, ("power",), ("strip",))
    assert rp.estimate(plan, ("power",), ("strip",), jobs=1)[1:] == (42, 2 * (104 + 104 + 28) - 42)


@pytest.mark.parametrize("argv, message", [
    (["--only", "tables"], "--only: unknown artifact 'tables'"),
    (["--aero", "strip", "--mesh", "32x10"], "--mesh and --far-field are options of the flow model"),
    (["--aero", "euler", "--mesh", "32"], "mesh label must look like NIxNJ"),
    (["--jobs", "0"], "--jobs must be >= 1"),
])
def test_bad_input_is_one_line_and_exit_code_2_before_any_case_runs(tmp_path, argv, message):
    p = aeroharvest("reproduce", *argv, "--out", str(tmp_path / "r"))
    assert p.returncode == 2 and message in p.stderr and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert not (tmp_path / "r" / "cases").exists()


def test_the_flow_model_s_tables_on_a_coarse_mesh(tmp_path):
    out = tmp_path / "r"
    p = aeroharvest("reproduce", "--aero", "euler", "--mesh", "16x6", "--only", "modes", "baseline", "flutter",
                    "--out", str(out), "--jobs", "2")
    # on 16x6 the boundary is 8.21 and the strongest pitch transducers push theirs beyond the flow
    # model's range (5.5 to 10): two failed cases, recorded, the rest written
    assert p.returncode == 1 and "reproduce: 2 of 65 cases failed" in p.stderr.splitlines()[-1], p.stderr[-2000:]
    flutter_rows = table(out / "flutter_table.csv")
    missing = [(r["mount"], r["chi"], r["r"]) for r in flutter_rows if not r["ustar_f"]]
    assert missing == [("pitch", "0.5", "10.0"), ("pitch", "0.5", "100.0")]
    errors = [r["error"] for r in table(out / "campaign" / "results.csv") if r["status"] == "failed"]
    assert errors == ["no flutter for U* in [5.5, 10]"] * 2
    modes = table(out / "modes_table.csv")
    matched = [r for r in modes if r["paper_real"]]
    assert {(float(r["paper_real"]), float(r["paper_imag"])) for r in matched} <= {m[:2] for m in pv.MODES}
    assert len(matched) >= 5  # nine printed modes, each beside the nearest of ours (some share one)
    pole = min(modes, key=lambda r: abs(float(r["real"]) + 1 / 7.0) + abs(float(r["imag"])))
    assert pole["kind"] == "electrical" and float(pole["real"]) == pytest.approx(-1 / 7.0, rel=0.05)
    base = table(out / "baseline_table.csv")
    assert [(r["aero"], r["mach"], r["mesh"]) for r in base] == [
        ("strip", "", ""), ("euler", "0.1", "16x6"), ("euler", "0.2", "16x6"), ("euler", "0.3", "16x6")]
    assert all(r["paper_ustar_f"] == "" for r in base[1:])  # the paper's values belong to its mesh only
    u = [float(r["ustar_f"]) for r in base[1:]]
    assert u[0] > u[1] > u[2]  # compressibility lowers the boundary
    p = aeroharvest("flutter", "--aero", "euler", "--mesh", "16x6", "--json")
    assert len(flutter_rows) == 61 and float(flutter_rows[0]["ustar_f"]) == json.loads(p.stdout)["ustar_f"]
    assert math.isclose(float(base[1]["ustar_f"]), float(flutter_rows[0]["ustar_f"]), rel_tol=0)


def test_the_estimate_counts_what_is_left(tmp_path):
    plan = rp.Plan(tmp_path, {})
    rp.plan_cases(plan, ("lco",), ("strip", "euler"))
    assert len(plan.cases) == 2 * len(pv.LCO_USTAR_STRIP) + 2 * len(pv.LCO)
    seconds, todo, done = rp.estimate(plan, ("lco",), ("strip", "euler"), jobs=2)
    expect = (len(pv.LCO) * (rp.COST_S[("euler", "lco", "fom")] + rp.COST_S[("euler", "lco", "rom")])
              + len(pv.LCO_USTAR_STRIP) * (rp.COST_S[("strip", "lco", "fom")] + rp.COST_S[("strip", "lco", "rom")]))
    assert (todo, done) == (len(plan.cases), 0) and seconds == pytest.approx(expect / 2)
    coarse = rp.Case("lco", {"aero": "euler", "mesh": "48x16", "model": "fom"})
    assert rp.case_cost(coarse) == pytest.approx(rp.COST_S[("euler", "lco", "fom")] / 4 ** 1.2)


@pytest.mark.parametrize("given, moved", [({}, "freestream"), ({"far_field": "wake"}, "freestream"),
                                          ({"far_field": "freestream"}, None)])
def test_the_paper_s_bases_are_studied_where_they_exist(tmp_path, given, moved):
    """The flow model's reduced model takes the default basis ('auto'); the studies of the paper's bases
    (variants, span) need its second pair, which the wake far field's spectrum has not: on the wake
    (the default) they run on the free stream, on the free stream on the run's own far field."""
    plan = rp.Plan(tmp_path, dict(given))
    rp.plan_cases(plan, ("lco", "variants", "span"), ("euler",))
    own = given.get("far_field")
    for u in pv.LCO:
        params = plan.cases[rp.lco_label("euler", "rom", u)].params
        assert params["basis"] == "auto" and params.get("far_field") == own
    for basis, u in rp.VARIANTS["euler"]:
        params = plan.cases[rp.lco_label("euler", "rom", u, basis, far_field=moved)].params
        assert params["basis"] == basis and params.get("far_field") == (moved or own)
    for basis in rp.SPAN_BASES["euler"]:
        assert plan.cases[rp.span_label("euler", basis, moved)].params.get("far_field") == (moved or own)
