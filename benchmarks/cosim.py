"""Distributed co-simulation timings against the monolithic march, in one run.

Strip theory at the construction point (U* = 7.0, plunge, chi 0.2, r 1.0), 3000 tau at dt 0.2:
  1. the monolithic BDF2 march (aero_struct.integrate.march_bdf2);
  2. the same partitions coupled in one process, no ROS (aero_struct.cosim);
  3. the distributed run over ROS 2: structure_node, flow_node and the recorder as processes.
Prints the wall time per window of each, the ratios to the monolithic march, and the ROS round
trip.  Acceptance (issue 3): the 3000-tau distributed run under 60 s.  With --twin, the same run
with the live twin (rom_node, free): its wall time per window against the run without, and the
twin's windows and its largest lag behind the full model, from the recording.

    .venv/bin/python benchmarks/cosim.py [--t-end T] [--accel newton] [--twin]

With --aero euler (issue 15, items 1 and 2), the flow model on --mesh (default 96x32) at the same
case, 3000 tau at dt 0.2: the monolithic march (euler_flow.march), the distributed run with
interface Newton (--accel, default newton here) and its ratio per window, the cycle of each and
their difference; the partitions in one process over --compare-t-end (default 300 tau) with
interface Newton, IQN-ILS and Aitken: wall per window, exchanges and flow Newton iterations per
window; with --twin the distributed run again with the twin built at start-up (rom_node free, the
flow model's reduced model) and the recorder: wall per window, the twin's windows and lag.

    .venv/bin/python benchmarks/cosim.py --aero euler [--mesh 96x32] [--t-end T] [--compare-t-end T] [--twin]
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
from analysis import recording
from analysis.launch import launch
from analysis.report import analyse, compare
from euler_flow.nodes.flow_node import FlowConfig
from harvester_rom.nodes.rom_node import RomConfig


def euler_benchmark(a):
    from aero_struct.cycles import measure_cycle
    from euler_flow import EulerFlow
    from euler_flow.march import march

    sec, tr = SectionParams(), Transducer("plunge", 0.2, 1.0)
    accel = a.accel
    fl = EulerFlow(sec, mach=0.10, mesh=a.mesh)
    n = int(round(a.t_end / 0.2))
    window = min(1000.0, a.t_end / 3)

    def cycle(t, q, v):
        return measure_cycle(t, q[:, 1], q[:, 0], q[:, 2], v, tr.power(v), window, tr.common_factor(sec))

    print(f"{a.mesh}, M 0.1, U* 7, plunge, chi 0.2, r 1, dt 0.2, {n} windows", flush=True)
    res = march(CoupledSystem(sec, tr, fl, 7.0), 0.2, n, window=n)
    mono = res.stats["wall_s"] / n
    m_mono = cycle(res.t, res.y[:, 0:3], res.y[:, 6])
    print(f"  monolithic march              {1e3 * mono:8.2f} ms/step     ratio 1      Newton iterations/step "
          f"{res.stats['newton_iterations'] / n:.3f}", flush=True)

    n_cmp = int(round(a.compare_t_end / 0.2))
    for acc in ("newton", "iqn-ils", "aitken"):
        st = StructurePartition(sec, tr, 7.0, fl.structural_terms(), 0.2, 0.01)
        fp = FlowPartition(fl, 0.2)
        t0 = time.perf_counter()
        _, its = run_in_process(st, fp, n_cmp, "implicit", acc)
        w = (time.perf_counter() - t0) / n_cmp
        print(f"  in process, {acc:<8s} ({n_cmp} windows) {1e3 * w:8.2f} ms/window   exchanges/window "
              f"{its.mean():.3f} (max {its.max()}), flow Newton iterations/window "
              f"{fp.newton.stats['newton_iterations'] / n_cmp:.3f}, interface Jacobians {fp.interface_jacobians}",
              flush=True)
    runs = [("distributed over ROS 2", None)]
    if a.twin:
        runs.append(("distributed, twin (free) and recorder", RomConfig(t_end=a.t_end, basis_at=7.0, aero="euler",
                                                                        mesh=a.mesh)))
    scfg = StructureConfig(t_end=a.t_end, accel=accel, wait_ready=("recorder",))
    fcfg = FlowConfig(aero="euler", mesh=a.mesh)
    for name, twin in runs:
        with tempfile.TemporaryDirectory() as tmp:
            run = Path(tmp) / "run"
            t0 = time.perf_counter()
            rec = launch(run, scfg, fcfg, quiet=True, twin=twin)
            wall = time.perf_counter() - t0
            if rec["status"] != "ok":
                raise SystemExit(f"{name} failed: {rec['failure']}")
            r = analyse(run, window=window)
            st = recording.committed_states(run / "bag")
            m = cycle(st.tau, st.q, st.v)
            diff = max(abs(getattr(m, k) / getattr(m_mono, k) - 1.0) for k in ("alpha", "xi", "v", "power"))
            print(f"  {name:<29s} {1e3 * r['wall_per_window_s']:8.2f} ms/window   ratio "
                  f"{r['wall_per_window_s'] / mono:5.2f}  exchanges/window {r['coupling_iterations_mean']:.3f} (max "
                  f"{r['coupling_iterations_max']}), round trip median {1e3 * r['round_trip_median_s']:.3f} ms; "
                  f"launch to end {wall:.1f} s; cycle (alpha, xi, v, power) equal to the monolithic to {diff:.1e}",
                  flush=True)
            if twin is not None:
                c = compare(run, window=window)
                print(f"    twin windows {c['twin_windows']} of {c['windows']}, max lag {c['max_lag_windows']} "
                      f"windows, gaps {c['gaps']}", flush=True)
    print(f"  cycle: alpha {m_mono.alpha:.5f}  xi {m_mono.xi:.5f}  v {m_mono.v:.5f}  power {m_mono.power:.4e}  "
          f"{m_mono.status}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--aero", choices=("strip", "euler"), default="strip")
    ap.add_argument("--mesh", default="96x32", help="euler: the mesh (default 96x32)")
    ap.add_argument("--t-end", type=float, default=3000.0)
    ap.add_argument("--compare-t-end", type=float, default=300.0,
                    help="euler: the in-process comparison of the accelerations over this long (default 300)")
    ap.add_argument("--accel", default="newton", help="the distributed run's acceleration (default newton)")
    ap.add_argument("--twin", action="store_true", help="also the distributed run with rom_node (free twin)")
    a = ap.parse_args()
    if a.aero == "euler":
        return euler_benchmark(a)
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
