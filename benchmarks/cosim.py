"""Distributed co-simulation timings against the monolithic march, in one run.

Strip theory at the construction point (U* = 7.0, plunge, chi 0.2, r 1.0), 3000 tau at dt 0.2:
  1. the monolithic BDF2 march (aero_struct.integrate.march_bdf2);
  2. the same partitions coupled in one process, no ROS (aero_struct.cosim);
  3. the distributed run over ROS 2: structure_node, flow_node and the recorder as processes.
Prints the wall time per window of each, the ratios to the monolithic march, and the ROS round
trip.  Acceptance (issue 3): the 3000-tau distributed run under 60 s.  With --twin, the same run
with the live twin (rom_node, free): its wall time per window against the run without, and the
twin's windows and its largest lag behind the full model, from the recording.

    .venv/bin/python benchmarks/cosim.py [--t-end T] [--accel iqn-ils] [--twin]
"""
import aero_struct  # noqa: F401  # isort: skip  (before numpy: one BLAS thread, aero_struct/__init__.py)
import argparse
import tempfile
import time
from pathlib import Path

from aero_struct import CoupledSystem, SectionParams, StripTheory, Transducer
from aero_struct.cosim import FlowPartition, StructurePartition, run_in_process
from aero_struct.integrate import march_bdf2
from aero_struct.nodes.structure_node import StructureConfig
from analysis.launch import launch
from analysis.report import analyse, compare
from euler_flow.nodes.flow_node import FlowConfig
from harvester_rom.nodes.rom_node import RomConfig


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--t-end", type=float, default=3000.0)
    ap.add_argument("--accel", default="iqn-ils")
    ap.add_argument("--twin", action="store_true", help="also the distributed run with rom_node (free twin)")
    a = ap.parse_args()
    sec, tr = SectionParams(), Transducer("plunge", 0.2, 1.0)
    aero = StripTheory(sec)
    n = int(round(a.t_end / 0.2))

    s = CoupledSystem(sec, tr, aero, 7.0)
    t0 = time.perf_counter()
    march_bdf2(s.F, s.jacobian, s.initial_state(), 0.2, n)
    mono = (time.perf_counter() - t0) / n

    st = StructurePartition(sec, tr, 7.0, aero.structural_terms(), 0.2, 0.01)
    t0 = time.perf_counter()
    _, its = run_in_process(st, FlowPartition(aero, 0.2), n, "implicit", a.accel)
    part = (time.perf_counter() - t0) / n
    exchanges = int(its.sum())

    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "run"
        scfg = StructureConfig(t_end=a.t_end, accel=a.accel, wait_ready=("recorder",))
        t0 = time.perf_counter()
        rec = launch(run, scfg, FlowConfig(), quiet=True)
        wall = time.perf_counter() - t0
        if rec["status"] != "ok":
            raise SystemExit(f"co-simulation failed: {rec['failure']}")
        r = analyse(run)
    dist = r["wall_per_window_s"]
    print(f"{n} windows of 0.2 tau (strip theory, U* = 7, plunge, chi 0.2, r 1, implicit, {a.accel})")
    print(f"  monolithic BDF2 march         {1e6 * mono:8.1f} us/window   ratio 1")
    print(f"  partitioned, one process      {1e6 * part:8.1f} us/window   ratio {part / mono:6.1f}   "
          f"exchanges/window {exchanges / n:.3f}")
    print(f"  distributed over ROS 2        {1e6 * dist:8.1f} us/window   ratio {dist / mono:6.1f}   "
          f"exchanges/window {r['coupling_iterations_mean']:.3f}, round trip median "
          f"{1e3 * r['round_trip_median_s']:.3f} ms")
    print(f"  distributed run, launch to end {wall:.1f} s (acceptance: under 60 s for 3000 tau)")
    if a.twin:
        with tempfile.TemporaryDirectory() as tmp:
            run = Path(tmp) / "run"
            t0 = time.perf_counter()
            rec = launch(run, scfg, FlowConfig(), quiet=True, twin=RomConfig(t_end=a.t_end, basis_at=7.0))
            wall_t = time.perf_counter() - t0
            if rec["status"] != "ok":
                raise SystemExit(f"co-simulation with the twin failed: {rec['failure']}")
            r_t, c = analyse(run), compare(run)
        print(f"  with the live twin (free)     {1e6 * r_t['wall_per_window_s']:8.1f} us/window   ratio "
              f"{r_t['wall_per_window_s'] / dist:6.2f} to the run without; twin windows {c['twin_windows']} of "
              f"{c['windows']}, max lag {c['max_lag_windows']} windows; launch to end {wall_t:.1f} s")


if __name__ == "__main__":
    main()
