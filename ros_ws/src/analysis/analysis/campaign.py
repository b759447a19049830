"""Campaigns: many cases of one command, each cached by its hash, run on a local process pool.
No ROS.

A case is one computation the command line already does (`flutter`, `modes`, `lco`, `project`,
`rom`) with all its options; its result is the JSON that command prints with `--json`, and it runs
through the command line itself (`analysis.cli.main`), so a case is checked and computed exactly as
the command would.  A SPEC (YAML, read with yaml.safe_load):

    command: flutter              # flutter, modes, lco, project or rom
    fixed:                        # its options, as on the command line without the dashes
      aero: strip
      mount: plunge
      set: {zeta_xi: 0.01}        # --set NAME=VALUE for each entry
    axes:                         # crossed, in this order
      chi: [0.1, 0.2, 0.5]        # a list of values,
      r: {log: [0.1, 100, 13]}    # 13 log-spaced values from 0.1 to 100, or {linear: [a, b, n]}
      set.mu: [50, 100]           # one section parameter as an axis

    cluster:                      # optional: run on a Dask cluster it starts (else --scheduler or a pool)
      kind: slurm                 # slurm, pbs, sge, lsf, htcondor, moab, oar (dask-jobqueue), or local
      jobs: 4                     # batch jobs (dask-jobqueue's scale(jobs=...)); local: workers: N
      options: {cores: 1, processes: 1, memory: 4GB, walltime: "01:00:00"}   # the cluster class's own

DIR/cases/HASH.json holds one finished case (its options, the code version, status, wall time, the
error line of a failed case, the result); HASH is a hash of the command, its options and the code
version (a hash of the source that computes cases: `case_sources`), so a rerun skips what is done
and a change of that code recomputes every case (the files of the older code stay, unread).
DIR/results.csv and DIR/results.jsonl hold one row per case of the SPEC.

Executors: a local process pool (`--jobs`, one BLAS thread a worker), a running Dask scheduler
(`--scheduler tcp://HOST:PORT`), or the SPEC's cluster.  Every case is computed by the same code
from the same words, so the results are the same whichever runs them; a case whose Dask worker is
lost is run again by the scheduler on another, and only the finished case is written, by this
process.  Dask workers should run one thread each (`--nthreads 1`) with OPENBLAS_NUM_THREADS=1;
cases on a worker with more threads wait for one another.
"""
from __future__ import annotations

import contextlib
import csv
import hashlib
import io
import itertools
import json
import math
import os
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from aero_struct import InputError
from aero_struct.checks import read_yaml_mapping
from aero_struct.nodes.runfolder import write_json

COMMANDS = ("flutter", "modes", "lco", "project", "rom")
SPEC_KEYS = {"command", "fixed", "axes", "cluster"}
#: how long to try to reach a Dask scheduler (seconds)
CONNECT_TIMEOUT_S = 10
#: cluster kinds: dask-jobqueue's batch schedulers, and a LocalCluster on this machine
CLUSTERS = {"slurm": "SLURMCluster", "pbs": "PBSCluster", "sge": "SGECluster", "lsf": "LSFCluster",
            "htcondor": "HTCondorCluster", "moab": "MoabCluster", "oar": "OARCluster", "local": "LocalCluster"}
#: the packages whose source makes a case's result (the code version)
PACKAGES = ("aero_struct", "euler_flow", "harvester_rom", "analysis")
#: the modules of analysis that plan campaigns and write their tables and figures but never compute
#: a case (a case runs through analysis.cli): left out of the code version, so that a change to a
#: table or a figure does not recompute hours of cases
ORCHESTRATION = ("campaign.py", "powermap.py", "reproduce.py", "reproduce_tables.py", "reproduce_figures.py",
                 "paper_values.py", "flutter_test.py", "identify.py", "bifurcation.py")
#: the modules and folders of analysis that run and read co-simulations (the launcher, the
#: recordings, their reports, resume and stop) or studies run by hand, and every package's
#: nodes/ (the ROS 2 nodes): no case imports them (test_campaign.py runs every command and
#: looks), so they are left out of the code version too, and work on the nodes recomputes nothing
RUN_TOOLING = ("launch.py", "recording", "replay.py", "report.py", "resume.py", "runstate.py", "farfield_study.py",
               "study.py")


def case_sources() -> dict[str, Path]:
    """The source files the code version hashes, by their names from the packages' folder
    (analysis/cli/case.py): every Python file of PACKAGES but those under a nodes/ folder and
    analysis's ORCHESTRATION and RUN_TOOLING."""
    import importlib

    sources = {}
    for name in PACKAGES:
        root = Path(importlib.import_module(name).__file__).parent
        for path in sorted(root.rglob("*.py")):
            top = path.relative_to(root).parts[0]
            if top == "nodes" or (name == "analysis" and top in ORCHESTRATION + RUN_TOOLING):
                continue
            sources[str(path.relative_to(root.parent))] = path
    return sources


def code_version() -> str:
    """A hash of case_sources(), their paths and contents (12 hexadecimal digits)."""
    h = hashlib.sha256()
    for name, path in case_sources().items():
        h.update(name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:12]


def forget_lost_histories(cases, store: Path) -> None:
    """Forget a finished case whose `history` file is gone, so that it runs again."""
    code = code_version()
    for case in cases:
        hist = case.params.get("history")
        if hist and not Path(hist).exists():
            (Path(store) / f"{case.key(code)}.json").unlink(missing_ok=True)


def _axis(name: str, values) -> list:
    """The values of one axis: a list (of scalars, or of lists of scalars for an option that takes
    several, as u_range), or {linear|log: [first, last, n]}."""
    scalar = (int, float, str, bool)
    if isinstance(values, list):
        if not values or not all(isinstance(v, scalar) or (isinstance(v, list) and v and all(
                isinstance(w, scalar) for w in v)) for v in values):
            raise InputError(f"SPEC: axis {name!r} must be a non-empty list of numbers or words (or of lists of them)")
        return values
    if isinstance(values, dict) and len(values) == 1 and next(iter(values)) in ("linear", "log"):
        kind, args = next(iter(values.items()))
        if not (isinstance(args, list) and len(args) == 3 and all(isinstance(a, (int, float)) for a in args)
                and isinstance(args[2], int) and args[2] >= 1 and all(math.isfinite(a) for a in args)):
            raise InputError(f"SPEC: axis {name!r}: {kind} takes [first, last, n] with n a whole number >= 1")
        first, last, n = args
        if kind == "log":
            if first <= 0 or last <= 0:
                raise InputError(f"SPEC: axis {name!r}: log bounds must be > 0, got {first:g}, {last:g}")
            return [float(v) for v in np.geomspace(first, last, n)]
        return [float(v) for v in np.linspace(first, last, n)]
    raise InputError(f"SPEC: axis {name!r} must be a list or {{linear: [a, b, n]}} or {{log: [a, b, n]}}")


def _option(name: str, value) -> list[str]:
    """The command-line words of one option."""
    flag = "--" + name.replace("_", "-")
    if name.startswith("set."):  # one section parameter, e.g. an axis set.mu: [50, 100]
        return ["--set", f"{name[4:]}={value}"]
    if name == "set":
        if not isinstance(value, dict):
            raise InputError("SPEC: 'set' must be a mapping NAME: VALUE")
        return [w for k, v in value.items() for w in ("--set", f"{k}={v}")]
    if isinstance(value, bool):
        return [flag] if value else []
    if isinstance(value, list):
        return [flag, *map(str, value)]
    return [flag, str(value)]


@dataclass(frozen=True)
class Case:
    command: str
    params: dict  # the fixed options and this case's axis values

    @property
    def argv(self) -> list[str]:
        return [self.command, *[w for k, v in self.params.items() for w in _option(k, v)], "--json"]

    def key(self, code: str) -> str:
        text = json.dumps({"command": self.command, "params": self.params, "code": code}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class Spec:
    cases: list
    axes: list  # the axes' names, in order
    cluster: dict | None = None


def _cluster(c) -> dict | None:
    if c is None:
        return None
    if not isinstance(c, dict) or c.get("kind") not in CLUSTERS:
        raise InputError(f"SPEC: cluster must be a mapping with kind one of {', '.join(CLUSTERS)}")
    unknown = sorted(set(c) - {"kind", "jobs", "workers", "options"})
    if unknown:
        raise InputError(f"SPEC: cluster: unknown key {unknown[0]!r}; known: kind, jobs, workers, options")
    for key in ("jobs", "workers"):
        if key in c and not (isinstance(c[key], int) and c[key] >= 1):
            raise InputError(f"SPEC: cluster: {key} must be a whole number >= 1, got {c[key]!r}")
    if not isinstance(c.get("options", {}), dict):
        raise InputError("SPEC: cluster: options must be a mapping (the cluster class's own arguments)")
    return c


def load_spec(path: str | Path) -> Spec:
    """The cases of a SPEC file, the names of its axes and its cluster; InputError (one line) for a
    bad SPEC, including a case the command's own parser refuses."""
    spec = read_yaml_mapping(path, "SPEC")
    unknown = sorted(set(spec) - SPEC_KEYS)
    if unknown:
        raise InputError(f"SPEC: unknown key {unknown[0]!r}; known: {', '.join(sorted(SPEC_KEYS))}")
    command = spec.get("command")
    if command not in COMMANDS:
        raise InputError(f"SPEC: command must be one of {', '.join(COMMANDS)}, got {command!r}")
    fixed, axes = spec.get("fixed") or {}, spec.get("axes") or {}
    if not isinstance(fixed, dict) or not isinstance(axes, dict):
        raise InputError("SPEC: fixed and axes must be mappings")
    if "json" in fixed or "json" in axes:
        raise InputError("SPEC: 'json' is not an option of a case (every case prints its JSON)")
    both = sorted(set(fixed) & set(axes))
    if both:
        raise InputError(f"SPEC: {both[0]!r} is both fixed and an axis")
    values = {name: _axis(name, v) for name, v in axes.items()}
    cases = [Case(command, {**fixed, **dict(zip(values, combo))}) for combo in itertools.product(*values.values())]
    for i, case in enumerate(cases):
        _check(case, i)
    return Spec(cases, list(values), _cluster(spec.get("cluster")))


def _check(case: Case, i: int) -> None:
    """The command's parser on the case's words: its one-line refusal, as a SPEC error."""
    from .cli.parser import build_parser

    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err):
            build_parser().parse_args(case.argv)
    except SystemExit:
        line = err.getvalue().strip().splitlines()[-1] if err.getvalue().strip() else "refused"
        line = line.split(": error: ", 1)[-1]  # the parser's own prefix off
        raise InputError(f"SPEC: case {i + 1} ({' '.join(case.argv[:-1])}): {line}") from None


_ONE_AT_A_TIME = threading.Lock()  # redirect_stdout is process-wide: a worker's threads take turns


def run_case(argv: list[str]) -> dict:
    """Run one case through the command line in this process: status ('ok' or 'failed'), wall
    time, the error line of a failed case and the JSON it printed (if any)."""
    from .cli import main

    out, err = io.StringIO(), io.StringIO()
    with _ONE_AT_A_TIME:
        t0 = time.perf_counter()
        code = _main_quietly(main, argv, out, err)
        wall = time.perf_counter() - t0
    text = out.getvalue().strip()
    try:
        result = json.loads(text) if text else None
    except ValueError:
        result = None
    lines = [ln.strip() for ln in err.getvalue().splitlines() if ln.strip()]
    message = result.get("message") if isinstance(result, dict) else None
    error = None if code == 0 else (lines[-1] if lines else message or f"exit code {code}")
    return {"status": "ok" if code == 0 else "failed", "exit_code": code, "wall_s": wall, "error": error,
            "result": result}


def _main_quietly(main, argv, out, err) -> int:
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            return main(argv)
        except SystemExit as exc:  # the parser's refusal
            return exc.code
        except Exception as exc:  # noqa: BLE001 - a defect of one case must not end the campaign
            err.write(f"{type(exc).__name__}: {exc}\n")
            return 1


def _figures(result) -> dict:
    """The scalar entries of a case's JSON (its figures for the table)."""
    if not isinstance(result, dict):
        return {}
    return {k: v for k, v in result.items() if isinstance(v, (int, float, str, bool)) or v is None}


class Progress:
    """done/total, failures and the time left: a tqdm bar on a terminal, else a line per case."""

    def __init__(self, total: int, done: int, stream=sys.stderr, name: str = "sweep"):
        """stream None: count, print nothing; name: the lines' prefix."""
        self.total, self.done, self.failed, self.stream, self.name = total, done, 0, stream, name
        self.t0, self.start_done = time.monotonic(), done
        self.bar = None
        if stream is not None and stream.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=done, file=stream, unit="case", dynamic_ncols=True)

    def step(self, failed: bool) -> None:
        self.done += 1
        self.failed += failed
        if self.bar is not None:
            self.bar.set_postfix(failed=self.failed)
            self.bar.update(1)
            return
        if self.stream is None:
            return
        ran = self.done - self.start_done
        left = (time.monotonic() - self.t0) / ran * (self.total - self.done)
        print(f"{self.name}: {self.done}/{self.total} done, {self.failed} failed, about {left:.0f} s left",
              file=self.stream, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _jobs(jobs: int | None) -> int:
    n = (os.cpu_count() or 1) if jobs is None else int(jobs)
    if n < 1:
        raise InputError(f"--jobs must be >= 1, got {jobs}")
    return n


def sweep(spec_path: str | Path, out: str | Path, jobs: int | None = None, retry_failed: bool = False,
          scheduler: str | None = None) -> dict:
    """Run every case of SPEC not yet in out/cases/ (a failed one again with retry_failed) on a pool
    of `jobs` processes (default the number of cores), on the Dask scheduler at `scheduler`, or on
    the SPEC's cluster; then write results.csv and results.jsonl.  Returns the counts (total, ran,
    skipped, ok, failed), the code version and the rows."""
    spec = load_spec(spec_path)
    if scheduler is not None and spec.cluster is not None:
        raise InputError("--scheduler and the SPEC's cluster: section exclude each other")
    return run_cases(spec.cases, spec.axes, out, jobs, retry_failed, scheduler, spec.cluster)


def run_cases(cases: list[Case], axes: list[str], out: str | Path, jobs: int | None = None,
              retry_failed: bool = False, scheduler: str | None = None, cluster: dict | None = None,
              progress: bool = True, store: str | Path | None = None, name: str = "sweep") -> dict:
    """sweep() on cases made by a program (a power map, reproduce) rather than read from a SPEC;
    progress: False for no progress lines; store: the folder of the case files (default
    out/cases), which campaigns sharing cases share; name: the progress lines' prefix."""
    n_jobs = _jobs(jobs)
    out = Path(out)
    store = out / "cases" if store is None else Path(store)
    for folder in (out, store):
        folder.mkdir(parents=True, exist_ok=True)
    code = code_version()
    keys = [c.key(code) for c in cases]
    done = {}
    for k in keys:
        rec = _read_case(store / f"{k}.json")
        if rec is not None and (rec["status"] == "ok" or not retry_failed):
            done[k] = rec
    todo = {}
    for k, c in zip(keys, cases):
        if k not in done:
            todo.setdefault(k, c)  # a case listed twice runs once
    todo = list(todo.items())
    bar = Progress(len(set(keys)), len(set(keys)) - len(todo), sys.stderr if progress else None, name)
    runner = _run_dask(todo, scheduler, cluster) if scheduler or cluster else _run(todo, n_jobs)
    try:
        for k, c, res in runner:
            rec = {"key": k, "command": c.command, "params": c.params, "code": code, **res}
            write_json(store / f"{k}.json", rec)
            done[k] = rec
            bar.step(res["status"] != "ok")
    finally:
        bar.close()
    rows = [_row(done[k], axes) for k in keys]
    _write_results(out, rows)
    failed = sum(r["status"] != "ok" for r in rows)
    return {"total": len(rows), "ran": len(todo), "skipped": len(set(keys)) - len(todo), "ok": len(rows) - failed,
            "failed": failed, "code": code, "rows": rows, "records": [done[k] for k in keys]}


def _run(todo: list, n_jobs: int):
    """(key, case, result) of each case as it finishes: in this process for one job, else a pool."""
    if n_jobs == 1 or len(todo) <= 1:
        for k, c in todo:
            yield k, c, run_case(c.argv)
        return
    with ProcessPoolExecutor(max_workers=n_jobs) as pool:
        futures = {pool.submit(run_case, c.argv): (k, c) for k, c in todo}
        for f in as_completed(futures):
            k, c = futures[f]
            try:
                res = f.result()
            except Exception as exc:  # noqa: BLE001 - a worker that died (BrokenProcessPool): recorded, not fatal
                res = _lost(exc)
            yield k, c, res


def _lost(exc: Exception) -> dict:
    """The record of a case whose worker could not finish it (a pool's worker that died, a case
    whose Dask workers were lost more often than the scheduler allows)."""
    line = f"{type(exc).__name__}: {exc}".splitlines()[0]
    return {"status": "failed", "exit_code": None, "wall_s": 0.0, "error": line, "result": None}


def _run_dask(todo: list, scheduler: str | None, cluster: dict | None):
    """(key, case, result) of each case as it finishes on a Dask cluster: the running scheduler at
    `scheduler`, or the SPEC's cluster, started here and closed at the end."""
    from distributed import Client, as_completed

    made = _start_cluster(cluster) if cluster is not None else None
    try:
        try:
            client = Client(scheduler if made is None else made, timeout=f"{CONNECT_TIMEOUT_S}s")
        except OSError as err:
            raise InputError(f"cannot reach the Dask scheduler {scheduler}: {err}") from None
        with client:
            futures = client.map(run_case, [c.argv for _, c in todo], key=[f"aeroharvest-case-{k}" for k, _ in todo],
                                 pure=False)
            which = {f.key: (k, c) for f, (k, c) in zip(futures, todo)}
            for f in as_completed(futures):
                k, c = which[f.key]
                try:
                    res = f.result()
                except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker: recorded, the campaign goes on
                    res = _lost(exc)
                yield k, c, res
    finally:
        if made is not None:
            made.close()


def _start_cluster(cluster: dict):
    """The SPEC's cluster: a dask-jobqueue cluster of `jobs` batch jobs, or a LocalCluster of
    `workers` processes of one thread."""
    kind, options = cluster["kind"], dict(cluster.get("options", {}))
    if kind == "local":
        from distributed import LocalCluster

        return LocalCluster(n_workers=cluster.get("workers", os.cpu_count() or 1), threads_per_worker=1,
                            processes=True, dashboard_address=None, **options)
    import dask_jobqueue

    try:
        made = getattr(dask_jobqueue, CLUSTERS[kind])(**options)
    except (TypeError, ValueError) as err:
        raise InputError(f"SPEC: cluster {kind}: {err}") from None
    made.scale(jobs=cluster.get("jobs", 1))
    return made


def _read_case(path: Path) -> dict | None:
    try:
        rec = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return rec if isinstance(rec, dict) and rec.get("status") in ("ok", "failed") else None


def _row(rec: dict, axes: list[str]) -> dict:
    """The case's hash, its axis values, status, wall time and error, then its figures (a figure
    named like one of those columns, e.g. lco's cycle `status`, as result_NAME; the command's echo
    of an axis left out)."""
    row = {"case": rec["key"], **{a: rec["params"][a] for a in axes}, "status": rec["status"],
           "wall_s": rec["wall_s"], "error": rec["error"]}
    for k, v in _figures(rec["result"]).items():
        if k not in axes:  # the command's echo of an axis is the axis itself
            row[f"result_{k}" if k in row else k] = v
    return row


def _write_results(out: Path, rows: list[dict]) -> None:
    columns = list(dict.fromkeys(k for r in rows for k in r))
    tmp = out / ".results.csv.tmp"
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns)
        w.writeheader()
        w.writerows(rows)
    os.replace(tmp, out / "results.csv")
    tmp = out / ".results.jsonl.tmp"
    tmp.write_text("".join(json.dumps(r) + "\n" for r in rows))
    os.replace(tmp, out / "results.jsonl")
