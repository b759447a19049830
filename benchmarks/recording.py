"""The recording writers on one message stream, in one run: the pre-change writer against the
current one (analysis.recording.BagWriter, through mcap's Writer).

The stream is every message of a real strip-theory co-simulation recording (3000 tau at the
construction point: U* = 7.0, plunge, chi 0.2, r 1.0, implicit coupling with IQN-ILS), recorded by
the distributed run in a temporary folder first (about 40 s), or of the recording given with
--bag.  Every writer gets the same serialized messages with their recorded log times, publish
times and sequences:

  baseline   benchmarks/baseline_writer.py: the pre-change writer (commit 5c58522), unchunked and
             uncompressed, the file flushed after every message (as the recorder ran it)
  zstd, lz4, none   the current writer at the default chunk bounds with each chunk compression
  zstd T=...        the current writer at other sim-time chunk bounds (chunk size against file size)

Prints per writer the file size, the writer's cost per message (the writes and the close divided
by the messages, as CPU time of this process and as wall time; each the median over --repeats
rounds, every round running every writer once, so that the load of a shared machine falls on all
of them alike), the chunks, the time to read the committed states back
(analysis.recording.committed_states), and the ratios to the baseline.  Each output is checked to
read back the same messages as the stream.

    .venv/bin/python benchmarks/recording.py [--bag DIR] [--repeats 5]
"""
import aero_struct  # noqa: F401  # isort: skip  (before numpy: one BLAS thread, aero_struct/__init__.py)
import argparse
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from baseline_writer import BaselineBagWriter  # noqa: E402

from analysis import recording  # noqa: E402
from analysis.recording.conventions import CHUNK_MESSAGES, CHUNK_SIM_TIME  # noqa: E402


def record_cosim(tmp: Path) -> Path:
    from aero_struct.nodes.structure_node import StructureConfig
    from analysis.launch import launch
    from euler_flow.nodes.flow_node import FlowConfig

    run = tmp / "cosim"
    rec = launch(run, StructureConfig(t_end=3000.0, accel="iqn-ils", wait_ready=("recorder",)), FlowConfig(),
                 quiet=True)
    if rec["status"] != "ok":
        raise SystemExit(f"co-simulation failed: {rec['failure']}")
    return run / "bag"


def write(make, out: Path, topics, stream) -> tuple[float, float]:
    """(CPU seconds, wall seconds) of the writes and the close of one writer made by make(out, topics)."""
    w = make(out, topics)
    c0, t0 = time.process_time(), time.perf_counter()
    for topic, log, pub, seq, data in stream:
        w.write(topic, data, log, pub, seq)
    w.close(reason="benchmark")
    return time.process_time() - c0, time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bag", help="a recording to take the stream from (default: record the co-simulation)")
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        src = Path(a.bag) if a.bag else record_cosim(tmp)
        inf = recording.info(src)
        topics = dict(inf["types"])
        stream = [(m.topic, m.log_time_ns, m.publish_time_ns, m.sequence, m.data) for m in recording.read_raw(src)]
        n = len(stream)
        counts = {t: c for t, c in inf["topics"].items() if c}
        sizes = sorted({len(s[4]) for s in stream})
        tau = (stream[-1][2] - stream[0][2]) * 1e-9 if n else 0.0
        where = f"--bag {src}" if a.bag else "a 3000-tau strip co-simulation"
        print(f"stream: {n} messages over {tau:.0f} tau of sim time from {where}")
        print("  " + ", ".join(f"{t} {c}" for t, c in counts.items()) + f"; payloads {sizes[0]}-{sizes[-1]} bytes")
        writers = [
            ("baseline (pre-change)", lambda out, tp: BaselineBagWriter(out, tp, flush_every=1)),
            *[(f"{c} (current)", lambda out, tp, c=c: recording.BagWriter(out, tp, compression=c))
              for c in ("zstd", "lz4", "none")],
            *[(f"zstd T={t:g}", lambda out, tp, t=t: recording.BagWriter(out, tp, chunk_sim_time=t,
                                                                          chunk_messages=1 << 30))
              for t in (10.0, 100.0)],
        ]
        want = recording.committed_states(src)
        cpu = {name: [] for name, _ in writers}
        wall = {name: [] for name, _ in writers}
        for _ in range(a.repeats):
            for k, (name, make) in enumerate(writers):
                out = tmp / f"w{k}"
                if out.exists():
                    shutil.rmtree(out)
                c, t = write(make, out, topics, stream)
                cpu[name].append(c / n)
                wall[name].append(t / n)
        rows = []
        for k, (name, _) in enumerate(writers):
            out = tmp / f"w{k}"
            got = recording.info(out)
            if got["message_count"] != n or not got["finalised"]:
                raise SystemExit(f"{name}: read back {got['message_count']} of {n} messages")
            t0 = time.perf_counter()
            st = recording.committed_states(out)
            read_s = time.perf_counter() - t0
            if not (st.step == want.step).all() or not (st.q == want.q).all():
                raise SystemExit(f"{name}: committed states differ from the stream's")
            rows.append((name, recording.mcap_path(out).stat().st_size, statistics.median(cpu[name]),
                         statistics.median(wall[name]), got["chunks"], read_s))
        base_size, base_cpu, base_wall = rows[0][1:4]
        print(f"chunk bounds of the current writer: {CHUNK_MESSAGES} messages or {CHUNK_SIM_TIME:g} tau; "
              f"cost per message: writes + close, median of {a.repeats} rounds")
        print(f"  {'writer':<22s} {'file':>10s} {'size ratio':>10s} {'CPU us/msg':>10s} {'CPU ratio':>9s} "
              f"{'wall us/msg':>11s} {'wall ratio':>10s} {'chunks':>7s} {'read states':>11s}")
        for name, size, c, t, chunks, read_s in rows:
            print(f"  {name:<22s} {size / 1e6:7.3f} MB {size / base_size:10.3f} {1e6 * c:10.2f} {c / base_cpu:9.2f} "
                  f"{1e6 * t:11.2f} {t / base_wall:10.2f} {chunks:7d} {1e3 * read_s:8.0f} ms")


if __name__ == "__main__":
    main()
