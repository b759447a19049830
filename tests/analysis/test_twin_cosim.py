"""The live twin on real processes: no window dropped, its live figures equal those recomputed
from the recording, and a twin driven by a replay equals the twin that ran live."""
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from aero_struct import CoupledSystem, SectionParams, Transducer
from aero_struct.nodes import protocol
from aero_struct.nodes.structure_node import StructureConfig
from analysis import recording
from analysis.launch import launch
from analysis.report import compare
from euler_flow import EulerFlow
from euler_flow.nodes.flow_node import FlowConfig
from harvester_rom import build_rom
from harvester_rom.nodes.rom_node import RomConfig

pytestmark = pytest.mark.ros

SEC = SectionParams().as_dict()
BIN = Path(sys.executable).parent
BASE_DOMAIN = int(os.environ.get("ROS_DOMAIN_ID", "100"))
T_END = 600.0


def domain(offset: int) -> int:
    return 1 + (BASE_DOMAIN + 31 + offset) % 232


@pytest.fixture(scope="module")
def twin_run(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("twin") / "run"
    rec = launch(run_dir, StructureConfig(section=SEC, t_end=T_END), FlowConfig(section=SEC),
                 domain_id=domain(0), quiet=True, twin=RomConfig(section=SEC, t_end=T_END, basis_at=7.0))
    assert rec["status"] == "ok", rec
    return run_dir


def test_the_twin_keeps_up_and_its_live_figures_equal_the_recording(twin_run):
    res = compare(twin_run, window=300.0)
    assert res["twin_windows"] == res["windows"] == 3000 and res["gaps"] == 0
    assert res["max_lag_windows"] <= 1  # never more than one window behind
    live = [m for _, _, m in recording.read_messages(twin_run / "bag", topics=[protocol.TWIN_METRICS])]
    assert [m.step for m in live] == list(range(3001))
    last = [m for m in live if not math.isnan(m.fom_alpha)][-1]
    lc = res["last_cycle"]
    assert lc["step"] == last.step
    for key, value in lc.items():  # the same code on the same numbers
        if key != "step":
            assert value == getattr(last, key), key
    # the strip ROM's character (the companion paper): pitch to a percent, a fifth of the voltage lost
    assert abs(res["difference"]["alpha"]) < 2.0 and -30.0 < res["difference"]["v"] < -10.0


def test_aeroharvest_compare_prints_the_comparison_and_draws_the_twin_beside_the_full_model(twin_run, capsys):
    from analysis.cli import main

    assert main(["compare", str(twin_run), "--window", "300", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["difference"] == compare(twin_run, window=300.0)["difference"]
    png = Path(out["plot"])
    assert png == twin_run / "compare.png" and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_twin_driven_by_replay_equals_the_live_twin(twin_run, tmp_path):
    import rclpy
    from rclpy.experimental import EventsExecutor

    from aeroharvest_msgs.msg import CommittedState

    dom = domain(1)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=dom)
    node = rclpy.create_node("twin_listener", context=ctx)
    ex = EventsExecutor(context=ctx)
    ex.add_node(node)
    got = []
    node.create_subscription(CommittedState, protocol.TWIN_STATE, got.append, protocol.DATA_QOS)
    procs = []
    try:
        procs.append(subprocess.Popen([str(BIN / "aeroharvest-rom"), "--domain-id", str(dom), "--ros-args",
                                       "--params-file", str(twin_run / "params" / "rom.yaml")],
                                      stderr=subprocess.PIPE, text=True))
        time.sleep(1.0)
        procs.append(subprocess.Popen([str(BIN / "aeroharvest"), "replay", str(twin_run), "--topics", protocol.STATE,
                                       "--domain-id", str(dom)], stderr=subprocess.PIPE, text=True))
        deadline = time.monotonic() + 120
        while len(got) < 3001 and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.1)
        for p in procs:
            _, err = p.communicate(timeout=60)
            assert p.returncode == 0, err
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    live = recording.committed_states(twin_run / "bag", topic=protocol.TWIN_STATE)
    assert [m.step for m in got] == list(range(3001))
    np.testing.assert_array_equal(np.array([m.q for m in got]), live.q)
    np.testing.assert_array_equal(np.array([m.v for m in got]), live.v)


def test_a_twin_on_the_flow_model_keeps_up(tmp_path):
    """The rom_node builds the reduced model of the flow model (16x6 here, the default wake far field;
    the flutter pair alone, since on this coarse mesh the forced pair is refused) and follows the
    co-simulation window by window; its state is the reduced model's own march."""
    run_dir = tmp_path / "run"
    t_end = 40.0
    rec = launch(run_dir, StructureConfig(section=SEC, t_end=t_end), FlowConfig(aero="euler", mesh="16x6", section=SEC),
                 domain_id=domain(7), quiet=True,
                 twin=RomConfig(aero="euler", mesh="16x6", section=SEC, t_end=t_end, basis="pairs:1", basis_at=7.0))
    assert rec["status"] == "ok", rec
    res = compare(run_dir, window=20.0)
    assert res["twin_windows"] == res["windows"] == 200 and res["gaps"] == 0
    assert res["max_lag_windows"] <= 1
    twin = recording.committed_states(run_dir / "bag", topic=protocol.TWIN_STATE)
    sec = SectionParams()
    flow = EulerFlow(sec, mach=0.10, mesh="16x6")
    rom = build_rom(lambda u: CoupledSystem(sec, Transducer("plunge", 0.2, 1.0), flow, u), 7.0, "pairs:1", 7.0)
    alone = rom.march(t_end, 0.2, "bdf2")
    # the same reduced model and stepper in another process: equal to round-off
    np.testing.assert_allclose(twin.q, alone.q, rtol=0, atol=1e-12)


@pytest.mark.slow  # the paper mesh: about 3 minutes distributed and 1.5 minutes monolithic on 2 cores
def test_the_whole_distributed_flow_model_run_with_the_twin(tmp_path):
    """3000 tau on 96x32 distributed by interface Newton, the twin (free, the flow model's reduced
    model built at start-up) and the recorder: every window recorded and followed by the twin, and
    the cycle the monolithic march's to 1e-6 relative (issue 15's acceptance)."""
    from aero_struct.cycles import measure_cycle
    from analysis.report import analyse
    from euler_flow.march import march

    run_dir, t_end, window = tmp_path / "run", 3000.0, 1000.0
    rec = launch(run_dir, StructureConfig(section=SEC, t_end=t_end, accel="newton"),
                 FlowConfig(aero="euler", section=SEC), domain_id=domain(8), quiet=True,
                 twin=RomConfig(aero="euler", section=SEC, t_end=t_end, basis_at=7.0))
    assert rec["status"] == "ok", rec
    res, cmp = analyse(run_dir, window=window), compare(run_dir, window=window)
    assert res["complete"] and res["gaps"] == 0 and res["windows"] == 15000
    assert cmp["twin_windows"] == 15000 and cmp["gaps"] == 0 and cmp["max_lag_windows"] <= 1
    sec, tr = SectionParams(), Transducer("plunge", 0.2, 1.0)
    mono = march(CoupledSystem(sec, tr, EulerFlow(sec, mach=0.10, mesh="96x32"), 7.0), 0.2, 15000, window=15000)
    y = mono.y
    m = measure_cycle(mono.t, y[:, 1], y[:, 0], y[:, 2], y[:, 6], tr.power(y[:, 6]), window, tr.common_factor(sec))
    for key in ("alpha", "xi", "v", "power", "period"):  # measured 2.3e-7 at most (benchmarks/cosim.py)
        assert res[key] == pytest.approx(getattr(m, key), rel=1e-6), key
