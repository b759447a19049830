"""What the co-simulation's checkpoints (cosim --resume) cost, in one run.

1. Each partition in one process, no ROS (aero_struct.cosim), strip theory and the flow model on
   --mesh (default 96x32), at U* 7, plunge, chi 0.2, r 1, dt 0.2, after --windows windows of interface
   Newton: the time to take and write a checkpoint (median of 5), its size, the time to read and
   restore it (median of 3; the flow model's factors made again), and the write's share of a window
   at one checkpoint every 100 windows, against the windows' own time in the same run.
2. The distributed strip-theory run over ROS 2 (--t-end, default 3000 tau), with checkpoints every
   100 windows (the default) and without (checkpoint_every 0: only the last window's), alternated
   --rounds times (default 2): wall time per window of each and their ratio.

    .venv/bin/python benchmarks/checkpoints.py [--mesh 96x32] [--windows 300] [--t-end 3000] [--rounds 2]
"""
import aero_struct  # noqa: F401  # isort: skip  (before numpy: one BLAS thread, aero_struct/__init__.py)
import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

from aero_struct import SectionParams, StripTheory, Transducer
from aero_struct.checkpoint import read_npz, write_npz
from aero_struct.cosim import FlowPartition, StructurePartition, make_accelerator, run_windows
from aero_struct.nodes.structure_node import StructureConfig
from analysis.launch import launch
from euler_flow.nodes.flow_node import FlowConfig

SEC, TR, DT = SectionParams(), Transducer("plunge", 0.2, 1.0), 0.2


def partitions(aero):
    st, fp = StructurePartition(SEC, TR, 7.0, aero.structural_terms(), DT, 0.01), FlowPartition(aero, DT)
    st.start(fp.start(st.s[0:3], st.s[3:6]))
    return st, fp


def median_time(f, n: int) -> float:
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def in_process(label: str, aero, windows: int, tmp: Path) -> None:
    st, fp = partitions(aero)
    t0 = time.perf_counter()
    run_windows(st, fp, windows, make_accelerator("newton"), "implicit", 1e-5)
    per_window = (time.perf_counter() - t0) / windows
    kept = len(fp.library.kept) if fp.library is not None else 0
    print(f"{label}: {windows} windows in one process, {1e3 * per_window:.3f} ms a window, "
          f"{fp.newton.stats['factorisations']} factorisations, {kept} kept", flush=True)
    for name, part in (("structure", st), ("flow", fp)):
        path = tmp / f"{label}-{name}.npz"
        write = median_time(lambda p=part, path=path: write_npz(path, **p.checkpoint()), 5)

        def restore(name=name, path=path):
            fresh = partitions(aero)[0 if name == "structure" else 1]
            fresh.restore(read_npz(path))

        back = median_time(restore, 3)
        print(f"  {name:9s} checkpoint {path.stat().st_size / 1e6:8.3f} MB  take and write {1e3 * write:8.2f} ms  "
              f"read and restore {1e3 * back:8.1f} ms  at every 100 windows {100 * write / (100 * per_window):.2f} % "
              f"of a window", flush=True)


def distributed(t_end: float, rounds: int, tmp: Path) -> None:
    n = int(round(t_end / DT))
    walls = {100: [], 0: []}
    for r in range(rounds):
        for every in (100, 0):
            run_dir = tmp / f"run-{every}-{r}"
            rec = launch(run_dir, StructureConfig(t_end=t_end, checkpoint_every=every),
                         FlowConfig(checkpoint_every=every), quiet=True)
            assert rec["status"] == "ok", rec["end"]
            line = (run_dir / "logs" / "structure_node.log").read_text().strip().splitlines()[-1]
            walls[every].append(json.loads(line.split(" end: ", 1)[1])["wall_per_window_s"])
    a, b = statistics.median(walls[100]), statistics.median(walls[0])
    print(f"strip theory over ROS 2, {n} windows, {rounds} rounds alternated:\n"
          f"  checkpoints every 100 windows {1e3 * a:.3f} ms a window\n"
          f"  only the last window's         {1e3 * b:.3f} ms a window\n"
          f"  ratio {a / b:.3f}", flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--mesh", default="96x32")
    ap.add_argument("--windows", type=int, default=300)
    ap.add_argument("--t-end", type=float, default=3000.0)
    ap.add_argument("--rounds", type=int, default=2)
    a = ap.parse_args()
    from euler_flow import EulerFlow

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        in_process("strip", StripTheory(SEC), a.windows, tmp)
        in_process(a.mesh, EulerFlow(SEC, mach=0.10, mesh=a.mesh), a.windows, tmp)
        distributed(a.t_end, a.rounds, tmp)


if __name__ == "__main__":
    main()
