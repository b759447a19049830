"""Rung 8, the co-simulation resumed (aeroharvest cosim --resume): a run whose flow_node or
structure_node was killed with SIGKILL at a random window, resumed from the checkpoints, equals the
run that was not interrupted bit for bit in every committed state, and its recording holds every
window's messages once (strip theory, and the flow model on 16x6); a finished run is extended with a
later --t-end; a run with the twin resumes with the twin; what cannot be resumed is one line and exit
code 2."""
import json
import os
import random
import signal
import subprocess
from collections import Counter

import numpy as np
import pytest
from lifecycle import BASE_DOMAIN, BIN, node_pid, wait_for, window_reached

from analysis import recording
from analysis.recording.conventions import CHUNK_SIM_TIME

pytestmark = pytest.mark.ros
T_END = 600.0  # 3000 windows of strip theory: about 4 s, long enough to kill a node in the middle
WINDOWS = 3000
#: the flow model's runs (16x6) are half as long: 1500 windows, their windows of the kill halved
T_END_OF = {"strip": T_END, "euler": T_END / 2}
#: the runs whose node is killed (or whose launcher gets SIGINT, Ctrl-C; a killed recorder loses its open
#: chunk, so the run continues from a checkpoint its recording holds), and the windows they stop at,
#: drawn once (a seed of its own: the test is deterministic); the flow model on 16x6 (its partition keeps
#: factors and interface Jacobians)
KILLED = (("strip", "flow_node"), ("strip", "structure_node"), ("euler", "flow_node"), ("strip", "launcher"),
          ("strip", "recorder"))
KILL_AT = {case: at * round(T_END_OF[case[0]] / 0.2) // WINDOWS
           for case, at in zip(KILLED, random.Random(20261217).sample(range(600, 2400), len(KILLED)))}
MODEL = {"strip": ["--aero", "strip"], "euler": ["--aero", "euler", "--mesh", "16x6"]}


def domain(offset: int) -> int:
    return 1 + (BASE_DOMAIN + 215 + offset) % 232


def cosim(*args: str, timeout: float = 180) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / "aeroharvest"), "cosim", "--window", "100", "--json", *args],
                          capture_output=True, text=True, timeout=timeout)


def exchanges(bag) -> Counter:
    """(topic, step, iteration) of every Motion and Loads, and the clock's and states' stamps, counted."""
    seen = Counter()
    for topic, _, m in recording.read_messages(bag, ["/aeroharvest/motion", "/aeroharvest/loads",
                                                    "/aeroharvest/state", "/clock"]):
        key = (m.clock.sec, m.clock.nanosec) if topic == "/clock" else (m.step, getattr(m, "iteration", -1))
        seen[(topic, *key)] += 1
    return seen


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The uninterrupted run of each model, made once when first asked for."""
    made = {}

    def run(aero: str):
        if aero not in made:
            run_dir = tmp_path_factory.mktemp("whole") / aero
            out = cosim(*MODEL[aero], "--t-end", f"{T_END_OF[aero]:g}", "--bag", str(run_dir), "--domain-id",
                        str(domain(6 if aero == "euler" else 0)))
            assert out.returncode == 0, out.stderr
            made[aero] = recording.committed_states(run_dir / "bag"), exchanges(run_dir / "bag")
        return made[aero]

    return run


def assert_equal_runs(run_dir, reference):
    states, seen = reference
    got = recording.committed_states(run_dir / "bag")
    assert np.array_equal(got.step, np.arange(len(states.step)))  # every window once
    for name in ("tau", "q", "qd", "v", "power", "f", "coupling_iterations", "interface_residual"):
        assert np.array_equal(getattr(got, name), getattr(states, name)), name  # bit for bit
    assert exchanges(run_dir / "bag") == seen  # every exchange once, none missing or repeated


@pytest.mark.parametrize("aero,node", KILLED)
def test_a_run_whose_node_was_killed_resumes_to_the_uninterrupted_run_bit_for_bit(tmp_path, runs, aero, node):
    run_dir, dom, at = tmp_path / "run", domain(1 + KILLED.index((aero, node))), KILL_AT[aero, node]
    windows = round(T_END_OF[aero] / 0.2)
    launcher = subprocess.Popen([str(BIN / "aeroharvest"), "cosim", *MODEL[aero], "--window", "100", "--json",
                                 "--t-end", f"{T_END_OF[aero]:g}", "--bag", str(run_dir), "--domain-id", str(dom)],
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wait_for(lambda: window_reached(run_dir, at), 120, f"window {at}")
    if node == "launcher":
        launcher.send_signal(signal.SIGINT)
    else:
        os.kill(node_pid(run_dir, node), signal.SIGKILL)
    _, err = launcher.communicate(timeout=120)
    assert launcher.returncode == 1, err
    assert ("interrupted" if node == "launcher" else f"{node}: killed by signal SIGKILL") in err, err
    killed = json.loads((run_dir / "run.json").read_text())["end"]["last_window"]
    # a killed recorder loses its open chunk (at most CHUNK_SIM_TIME, 250 windows); one chunk more allows
    # for the recorder's lag behind the structure when the kill lands
    lost = 2 * round(CHUNK_SIM_TIME / 0.2) if node == "recorder" else 0
    assert at - lost <= killed < windows, (at, killed)

    out = cosim("--resume", str(run_dir), "--domain-id", str(dom))
    assert out.returncode == 0, out.stderr
    run = json.loads((run_dir / "run.json").read_text())
    assert run["status"] == "ok"
    resumed = run["resumed"]
    # the newest checkpoint (every 100 windows) that both nodes wrote and the recording holds
    assert resumed["window"] % 100 == 0 and killed - 500 < resumed["window"] <= killed, (resumed, killed)
    assert resumed["earlier"][0]["status"] == ("interrupted" if node == "launcher" else "failed")
    assert (run_dir / "history" / "1" / "run.json").is_file()
    info = recording.info(run_dir / "bag")
    assert len(info["files"]) == 2 and info["finalised"]
    assert_equal_runs(run_dir, runs(aero))


def test_a_finished_run_is_extended_with_a_later_t_end(tmp_path, runs):
    run_dir, dom = tmp_path / "run", domain(8)
    out = cosim("--t-end", f"{T_END / 2:g}", "--bag", str(run_dir), "--domain-id", str(dom))
    assert out.returncode == 0, out.stderr
    again = cosim("--resume", str(run_dir), "--domain-id", str(dom))
    assert again.returncode == 2 and again.stderr.count("\n") == 1, again.stderr
    assert "give a --t-end beyond it" in again.stderr
    out = cosim("--resume", str(run_dir), "--t-end", f"{T_END:g}", "--domain-id", str(dom))
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    assert report["last_step"] == report["windows_expected"] == WINDOWS and report["complete"]  # the new t_end's
    assert json.loads((run_dir / "run.json").read_text())["resumed"]["window"] == WINDOWS // 2
    assert_equal_runs(run_dir, runs("strip"))
    st = subprocess.run([str(BIN / "aeroharvest"), "status", str(run_dir), "--json"], capture_output=True, text=True,
                        timeout=60)
    st = json.loads(st.stdout)
    progress = json.loads((run_dir / "progress.json").read_text())
    assert st["resumed_from"] == WINDOWS // 2 and st["windows_done"] == WINDOWS
    # the rate of the resumed start: its wall time over its own windows
    assert st["wall_per_window_s"] == pytest.approx(progress["wall_s"] / (WINDOWS // 2), rel=1e-12)


def test_what_cannot_be_resumed_is_one_line_and_exit_code_2(tmp_path):
    (tmp_path / "empty").mkdir()
    for args, words in ((["--resume", str(tmp_path / "empty")], "not the folder of a co-simulation"),
                        (["--resume", str(tmp_path / "empty"), "--ustar", "7.5"], "--ustar cannot be given"),
                        (["--resume", str(tmp_path / "empty"), "--bag", str(tmp_path / "b")], "--bag cannot be given"),
                        ([], "--bag DIR")):
        out = cosim(*args)
        assert out.returncode == 2 and out.stderr.count("\n") == 1 and words in out.stderr, (args, out.stderr)


def test_a_run_with_the_twin_resumes_and_the_twin_retraces_its_windows(tmp_path):
    """The twin keeps no checkpoint: the resumed rom_node retraces windows 1..N from the recorded
    full-model states, so that its states equal those of the twin of the run that was not interrupted."""
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    out = cosim("--t-end", "300", "--twin", "free", "--bag", str(whole), "--domain-id", str(domain(11)))
    assert out.returncode == 0, out.stderr
    launcher = subprocess.Popen([str(BIN / "aeroharvest"), "cosim", "--window", "100", "--json", "--t-end", "300",
                                 "--twin", "free", "--bag", str(cut), "--domain-id", str(domain(7))],
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wait_for(lambda: window_reached(cut, 700), 120, "window 700")
    os.kill(node_pid(cut, "flow_node"), signal.SIGKILL)
    _, err = launcher.communicate(timeout=120)
    assert launcher.returncode == 1, err
    out = cosim("--resume", str(cut), "--domain-id", str(domain(7)))
    assert out.returncode == 0, out.stderr
    for topic in ("/aeroharvest/state", "/aeroharvest/twin/state"):
        a, b = (recording.committed_states(d / "bag", topic=topic) for d in (whole, cut))
        assert np.array_equal(b.step, np.arange(1501)), topic  # every window once
        for name in ("q", "qd", "v", "power"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), (topic, name)


@pytest.mark.slow
def test_the_paper_mesh_run_resumes_bit_for_bit(tmp_path):
    """96x32 (slow): flow_node killed at window 700 of 1500, the run resumed from window 600 (its
    flow partition's kept factors made again from their points) equals the run that was not
    interrupted bit for bit."""
    paper = ["--aero", "euler", "--mesh", "96x32", "--t-end", "300"]
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    out = cosim(*paper, "--bag", str(whole), "--domain-id", str(domain(9)), timeout=900)
    assert out.returncode == 0, out.stderr
    launcher = subprocess.Popen([str(BIN / "aeroharvest"), "cosim", *paper, "--window", "100", "--json", "--bag",
                                 str(cut), "--domain-id", str(domain(10))],
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wait_for(lambda: window_reached(cut, 700), 900, "window 700")
    os.kill(node_pid(cut, "flow_node"), signal.SIGKILL)
    _, err = launcher.communicate(timeout=120)
    assert launcher.returncode == 1, err
    out = cosim("--resume", str(cut), "--domain-id", str(domain(10)), timeout=900)
    assert out.returncode == 0, out.stderr
    assert json.loads((cut / "run.json").read_text())["resumed"]["window"] >= 600
    a, b = (recording.committed_states(d / "bag") for d in (whole, cut))
    assert np.array_equal(b.step, np.arange(1501))
    for name in ("q", "qd", "v", "f", "coupling_iterations"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
