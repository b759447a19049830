"""The campaign layer (analysis.campaign, `aeroharvest sweep`), without ROS: the cases of a SPEC,
its refusals before any case runs, the cache that a rerun skips, failed cases, and the same
results from one process and from a pool."""
import csv
import io
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aero_struct import InputError
from analysis import campaign

BIN = Path(sys.executable).parent


def spec(tmp_path, text: str) -> Path:
    p = tmp_path / "spec.yaml"
    p.write_text(text)
    return p


FLUTTER = """
command: flutter
fixed: {aero: strip, mount: plunge, chi: 0.2}
axes:
  r: {log: [0.1, 10, 3]}
  u_range: [[5.0, 9.0], [3.0, 4.0]]
"""


def test_the_cases_of_a_spec_are_the_crossed_axes_in_order(tmp_path):
    s = campaign.load_spec(spec(tmp_path, """
command: lco
fixed: {mount: pitch, set: {zeta_xi: 0.01}, t_end: 100}
axes:
  chi: {linear: [0.1, 0.3, 3]}
  set.mu: [50, 100]
"""))
    cases = s.cases
    assert s.axes == ["chi", "set.mu"] and len(cases) == 6 and s.cluster is None
    np.testing.assert_allclose([c.params["chi"] for c in cases], [0.1, 0.1, 0.2, 0.2, 0.3, 0.3], rtol=1e-15)
    assert cases[1].argv == ["lco", "--mount", "pitch", "--set", "zeta_xi=0.01", "--t-end", "100", "--chi",
                             "0.1", "--set", "mu=100", "--json"]
    assert len({c.key("v1") for c in cases}) == 6 and cases[0].key("v1") != cases[0].key("v2")
    r = campaign._axis("r", {"log": [0.1, 100, 13]})
    np.testing.assert_allclose(r, 10.0 ** (np.arange(-4, 9) / 4), rtol=1e-14)  # the paper's resistance grid


@pytest.mark.parametrize("text, words", [
    ("command: nope\n", "command must be one of flutter, modes, lco, project, rom, got 'nope'"),
    ("command: flutter\nextra: 1\n", "unknown key 'extra'"),
    ("command: flutter\naxes: {r: 3}\n", "axis 'r' must be a list"),
    ("command: flutter\naxes: {r: []}\n", "axis 'r' must be a non-empty list"),
    ("command: flutter\naxes: {r: {log: [0, 10, 3]}}\n", "log bounds must be > 0"),
    ("command: flutter\naxes: {r: {linear: [1, 10, 2.5]}}\n", "n a whole number >= 1"),
    ("command: flutter\nfixed: {r: 1}\naxes: {r: [1, 2]}\n", "'r' is both fixed and an axis"),
    ("command: flutter\nfixed: {nope: 1}\n", "case 1 (flutter --nope 1): "),
    ("command: flutter\naxes: {mount: [plunge, wing]}\n", "case 2 (flutter --mount wing): argument --mount: "
                                                         "invalid choice: 'wing'"),
    ("command: [flutter\n", "is not valid YAML"),
], ids=["command", "key", "axis-scalar", "axis-empty", "log-bound", "n", "fixed-and-axis", "option", "choice",
        "yaml"])
def test_a_bad_spec_is_one_line_and_exit_code_2_before_any_case_runs(tmp_path, text, words):
    with pytest.raises(InputError, match="^SPEC") as err:
        campaign.load_spec(spec(tmp_path, text))
    assert words in str(err.value) and "\n" not in str(err.value)
    out = subprocess.run([str(BIN / "aeroharvest"), "sweep", str(tmp_path / "spec.yaml"), "--out",
                          str(tmp_path / "out")], capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert not (tmp_path / "out").exists()


def _rows(out: Path) -> list[dict]:
    with open(out / "results.csv") as f:
        return list(csv.DictReader(f))


def test_a_sweep_records_every_case_skips_what_is_done_and_reruns_the_failed_on_request(tmp_path):
    path = spec(tmp_path, FLUTTER)
    out = tmp_path / "out"
    cmd = [str(BIN / "aeroharvest"), "sweep", str(path), "--out", str(out), "--jobs", "2"]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert run.returncode == 1  # the three cases whose range holds no crossing
    assert run.stderr.strip().splitlines()[-1] == (
        f"aeroharvest: sweep: 3 of 6 cases failed (their error lines in {out / 'results.csv'})")
    assert run.stderr.count("sweep: ") >= 6  # a progress line per case off a terminal
    rows = _rows(out)
    assert [(r["r"], r["u_range"], r["status"]) for r in rows] == [
        (r, u, s) for r in ("0.1", "1.0", "10.0") for u, s in (("[5.0, 9.0]", "ok"), ("[3.0, 4.0]", "failed"))]
    ok = [r for r in rows if r["status"] == "ok"]
    assert all(r["error"] == "" and 6.0 < float(r["ustar_f"]) < 6.5 for r in ok)
    assert all(r["error"] == "no flutter for U* in [3, 4]" and r["ustar_f"] == "" for r in rows if r not in ok)
    assert len(list((out / "cases").glob("*.json"))) == 6
    assert [json.loads(line)["case"] for line in (out / "results.jsonl").read_text().splitlines()] == [
        r["case"] for r in rows]
    again = campaign.sweep(path, out, jobs=2)
    assert (again["ran"], again["skipped"], again["failed"]) == (0, 6, 3)
    retry = campaign.sweep(path, out, jobs=1, retry_failed=True)
    assert (retry["ran"], retry["skipped"], retry["failed"]) == (3, 3, 3)


def test_one_process_and_a_pool_give_the_same_results_and_new_code_recomputes(tmp_path, monkeypatch):
    path = spec(tmp_path, FLUTTER.replace("[[5.0, 9.0], [3.0, 4.0]]", "[[5.0, 9.0]]"))
    one = campaign.sweep(path, tmp_path / "one", jobs=1)
    pool = campaign.sweep(path, tmp_path / "pool", jobs=2)
    strip = lambda rows: [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]  # noqa: E731
    assert strip(one["rows"]) == strip(pool["rows"]) and one["failed"] == 0  # bit for bit
    monkeypatch.setattr(campaign, "code_version", lambda: "another")
    assert campaign.sweep(path, tmp_path / "one", jobs=1)["ran"] == 3  # a change of the code: every case again


def test_the_code_version_is_the_computing_code_not_the_tables_or_the_nodes(tmp_path, monkeypatch):
    """A case's result comes through analysis.cli: the campaign and table modules, the run tooling
    and the ROS 2 nodes are left out of the code version, every other source file is in it."""
    import analysis

    root = Path(analysis.__file__).parent
    assert all((root / name).exists() for name in campaign.ORCHESTRATION + campaign.RUN_TOOLING)
    sources = campaign.case_sources()
    assert "analysis/runs.py" in sources and "euler_flow/residual.py" in sources
    assert not any("/nodes/" in name or name.startswith(("analysis/recording/", "analysis/launch.py"))
                   for name in sources)
    version = campaign.code_version()
    for name, left_out in (("ORCHESTRATION", ()), ("RUN_TOOLING", ())):
        with monkeypatch.context() as m:
            m.setattr(campaign, name, left_out)
            assert campaign.code_version() != version
    monkeypatch.setattr(campaign, "ORCHESTRATION", (*campaign.ORCHESTRATION, "runs.py"))  # a module that computes
    assert campaign.code_version() != version


#: every case command, with the options that import more (--plot, --history, the reduced model,
#: the flow model's eigen-analysis and march on its smallest mesh)
CASE_COMMANDS = (["flutter"], ["modes"],
                 ["lco", "--t-end", "1000", "--plot", "{tmp}/r.png", "--history", "{tmp}/h.npz"],
                 ["lco", "--model", "rom", "--t-end", "1000"], ["project", "--t-end", "1000"], ["rom"],
                 ["flutter", "--aero", "euler", "--mesh", "16x6"],
                 ["lco", "--aero", "euler", "--mesh", "16x6", "--t-end", "20", "--window", "20"])


def test_every_module_a_case_imports_is_in_the_code_version(tmp_path):
    """What the code version leaves out is never imported by a case: every command run in one fresh
    interpreter, then the packages' modules it holds are all among case_sources(), and rclpy is
    not loaded at all."""
    script = f"""
import contextlib, io, json, sys
from analysis.cli import main
for argv in {[[a.replace("{tmp}", str(tmp_path)) for a in c] for c in CASE_COMMANDS]!r}:
    with contextlib.redirect_stdout(io.StringIO()):
        assert main([*argv, "--json"]) in (0, None), argv
print(json.dumps([m.__file__ for n, m in sys.modules.items() if n.split(".")[0] in {campaign.PACKAGES!r}]))
print("rclpy" in sys.modules)
"""
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    files, rclpy = out.stdout.strip().splitlines()[-2:]
    hashed = {path.resolve() for path in campaign.case_sources().values()}
    imported = {Path(f).resolve() for f in json.loads(files)}
    assert len(imported) > 40 and not imported - hashed, sorted(map(str, imported - hashed))
    assert rclpy == "False"


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_on_a_terminal_the_progress_is_a_bar_with_the_failures():
    term, plain = _Terminal(), io.StringIO()
    for stream in (term, plain):
        p = campaign.Progress(total=3, done=1, stream=stream)
        p.step(failed=False)
        p.step(failed=True)
        p.close()
    assert "3/3" in term.getvalue() and "failed=1" in term.getvalue() and "sweep:" not in term.getvalue()
    assert plain.getvalue().splitlines()[-1].startswith("sweep: 3/3 done, 1 failed, about 0 s left")
