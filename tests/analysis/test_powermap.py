"""The power map (analysis.powermap, `aeroharvest powermap`) on strip theory: stable cells found
from their flutter boundaries and not marched, the limit cycle of the others, the optimum, the refined
optimum, the CSV and the figure."""
import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

from aero_struct import SectionParams, Transducer
from analysis import powermap
from analysis.runs import flutter
from euler_flow.registry import make_aero

BIN = Path(sys.executable).parent
U = 6.32  # between the boundaries of the cells at r 0.1 (about 6.325) and at r 10 (6.24, 6.12)


def test_stable_cells_are_blank_and_not_marched_the_others_have_their_cycle(tmp_path):
    sec = SectionParams()
    boundary = {(c, r): flutter(make_aero("strip", sec), sec, Transducer("plunge", c, r)).ustar_f
                for c in (0.2, 0.5) for r in (0.1, 10.0)}
    res = powermap.power_map("strip", "plunge", "fom", [0.5, 0.2], [10.0, 0.1], U, tmp_path, jobs=2, refine=0,
                             progress=lambda line: None)
    assert res["chi"] == [0.2, 0.5] and res["r"] == [0.1, 10.0]  # sorted
    rows = {(row["chi"], row["r"]): row for row in res["rows"]}
    for cell, u_f in boundary.items():
        assert rows[cell]["ustar_f"] == pytest.approx(u_f, abs=1e-8)  # the stage's range is [U/2, 2U]
        if u_f > U:  # the cell is below its flutter boundary
            assert rows[cell]["status"] == "stable" and rows[cell]["power_common"] is None, cell
        else:
            assert rows[cell]["status"] == "settled" and rows[cell]["power_common"] > 0, cell
    assert sum(u_f > U for u_f in boundary.values()) == 2 and res["counts"]["stable"] == 2
    assert len(list((tmp_path / "flutter" / "cases").glob("*.json"))) == 4
    assert len(list((tmp_path / "lco" / "cases").glob("*.json"))) == 2  # only the unstable cells marched
    best = max((row for row in res["rows"] if row["status"] == "settled"), key=lambda row: row["power_common"])
    assert res["optimum"] == best and res["refined"] is None
    with open(tmp_path / "powermap.csv") as f:
        table = list(csv.DictReader(f))
    assert list(table[0]) == list(powermap.COLUMNS) and len(table) == 4
    assert [t["status"] for t in table] == [rows[(float(t["chi"]), float(t["r"]))]["status"] for t in table]
    png = powermap.plot(res, tmp_path / "map.png", contours=res)
    assert png.stat().st_size > 10_000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_cell_not_settled_at_3000_tau_is_marched_to_12000(tmp_path):
    """Just above the boundary of chi 0.2, r 10 (6.238) the cycle is still growing at 3000 tau."""
    res = powermap.power_map("strip", "plunge", "fom", [0.2], [10.0], 6.25, tmp_path, jobs=1, refine=0,
                             progress=lambda line: None)
    first = json.loads(next((tmp_path / "lco" / "cases").glob("*.json")).read_text())
    assert first["result"]["status"] != "settled"
    long = json.loads(next((tmp_path / "lco_long" / "cases").glob("*.json")).read_text())
    assert long["params"]["t_end"] == 12000.0
    assert res["rows"][0]["status"] == long["result"]["status"]
    if long["result"]["status"] != "settled":
        assert res["rows"][0]["power_common"] is None  # marked, not given a value


def test_a_cell_whose_reduced_model_is_refused_is_marched_on_the_full_model(tmp_path):
    """At U* 10 the forced pair's pole of plunge chi 0.2, r 1 grows (+1.37): the reduced model is
    refused (its line recorded), and the cell takes the full model's cycle, the same case as the
    full-model map's to the bit, its row and the figure saying so."""
    res = powermap.power_map("strip", "plunge", "rom", [0.2], [1.0], 10.0, tmp_path / "rom", jobs=1, refine=0,
                             progress=lambda line: None, march={"basis": "forced"})
    first = json.loads(next((tmp_path / "rom" / "lco" / "cases").glob("*.json")).read_text())
    assert first["status"] == "failed" and first["exit_code"] == 2 and "growing pole" in first["error"]
    row = res["rows"][0]
    assert row["status"] == "settled" and row["model"] == "fom" and res["full_model_cells"] == 1
    fom = powermap.power_map("strip", "plunge", "fom", [0.2], [1.0], 10.0, tmp_path / "fom", jobs=1, refine=0,
                             progress=lambda line: None)
    assert fom["rows"][0]["model"] == "fom" and fom["full_model_cells"] == 0
    assert {k: row[k] for k in powermap.FIGURES} == {k: fom["rows"][0][k] for k in powermap.FIGURES}
    assert res["optimum"] == row
    with open(tmp_path / "rom" / "powermap.csv") as f:
        assert next(csv.DictReader(f))["model"] == "fom"
    assert powermap.plot(res, tmp_path / "map.png").stat().st_size > 10_000


def test_a_failed_cell_is_recorded_with_its_line_and_not_marched_again(tmp_path):
    """A march both models refuse (dt < 0): the cell is failed with the full model's line, and a
    longer march, which would be refused alike, is not tried."""
    res = powermap.power_map("strip", "plunge", "rom", [0.2], [1.0], 7.0, tmp_path, jobs=1, refine=0,
                             progress=lambda line: None, march={"dt": -0.2})
    assert res["rows"][0]["status"] == "failed" and res["rows"][0]["power_common"] is None
    assert res["counts"]["failed"] == 1 and res["optimum"] is None
    full = json.loads(next((tmp_path / "lco_fom" / "cases").glob("*.json")).read_text())
    assert full["status"] == "failed" and full["params"]["model"] == "fom" and "dt" in full["error"]
    assert not (tmp_path / "lco_long").exists()


def test_the_refined_optimum_is_at_least_the_best_cell_and_inside_the_grid(tmp_path):
    res = powermap.power_map("strip", "plunge", "fom", [0.5, 1.0], [1.0, 3.16], 7.0, tmp_path, jobs=2, refine=12,
                             progress=lambda line: None)
    best, refined = res["optimum"], res["refined"]
    assert refined is not None and refined["power_common"] >= best["power_common"]
    assert 0.5 <= refined["chi"] <= 1.0 and 1.0 <= refined["r"] <= 3.16 + 1e-9 and refined["evaluations"] <= 13


@pytest.mark.parametrize("args, words", [
    (["--mount", "none"], "argument --mount: invalid choice: 'none'"),
    (["--r", "-1"], "--r values must be finite and > 0"),
    (["--refine", "-1"], "--refine must be >= 0 evaluations"),
    (["--basis", "paper"], "--basis is for the reduced model"),
    (["--model", "rom", "--basis", "bogus"], "unknown basis 'bogus'"),
])
def test_bad_input_is_one_line_and_exit_code_2(tmp_path, args, words):
    out = subprocess.run([str(BIN / "aeroharvest"), "powermap", "--out", str(tmp_path / "o"), *args],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], out.stderr


def test_a_failed_cell_makes_the_command_exit_1_with_the_count(tmp_path):
    """A softening pitch spring (beta_alpha = -100) has no stable cycle past the boundary: the cell
    is unstable, its march runs away and fails; the map is written, the cell marked failed and not
    marched again, and the command ends with the count and exit code 1."""
    out = subprocess.run([str(BIN / "aeroharvest"), "powermap", "--chi", "0.2", "--r", "1", "--set", "beta_alpha=-100",
                          "--refine", "0", "--jobs", "1", "--out", str(tmp_path / "o")],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 1, out.stderr
    assert out.stderr.strip().splitlines()[-1].startswith("aeroharvest: powermap: 1 of 1 cells failed"), out.stderr
    with open(tmp_path / "o" / "powermap.csv") as f:
        row = next(csv.DictReader(f))
    assert row["status"] == "failed" and row["power_common"] == "" and float(row["ustar_f"]) < 7.0
    with open(tmp_path / "o" / "lco" / "results.csv") as f:
        assert "march failed" in next(csv.DictReader(f))["error"]
    assert not (tmp_path / "o" / "lco_long").exists()


def test_the_command_names_the_cells_marched_on_the_full_model(tmp_path):
    ok = subprocess.run([str(BIN / "aeroharvest"), "powermap", "--model", "rom", "--basis", "forced", "--chi", "0.2",
                         "--r", "1", "--ustar", "10", "--refine", "0", "--out", str(tmp_path / "o")],
                        capture_output=True, text=True, timeout=300)
    assert ok.returncode == 0, ok.stderr
    assert "1 settled" in ok.stdout, ok.stdout
    assert "1 cell marched on the full model: its reduced model was refused" in ok.stdout, ok.stdout


@pytest.mark.parametrize("result, status", [
    ({"ustar_f": 6.3, "message": ""}, "unstable"),
    ({"ustar_f": 7.4, "message": ""}, "stable"),
    ({"ustar_f": None, "message": "already unstable at U* = 3.5"}, "unstable"),
    ({"ustar_f": None, "message": "no flutter for U* in [3.5, 14]"}, "stable"),
    # another mode unstable at a boundary above U*: it may have crossed below U*, so no answer
    ({"ustar_f": 7.4, "message": "another oscillatory mode is unstable at the boundary: (0.01+0.3j)"}, "failed"),
    ({"ustar_f": 6.3, "message": "another oscillatory mode is unstable at the boundary: (0.01+0.3j)"}, "unstable"),
    (None, "failed"),  # the case did not run to an answer
])
def test_the_stability_stage_reads_the_flutter_case(result, status):
    assert powermap._stability({"status": "ok", "result": result}, 7.0) == status
