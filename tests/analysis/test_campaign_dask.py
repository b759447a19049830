"""The campaign layer on a real Dask cluster on this machine (loopback only): a dask.distributed
scheduler and two worker processes of one thread.  The results equal the local pool's bit for bit;
a worker killed in the middle of a campaign loses nothing and records nothing twice; the SPEC's
cluster section starts a cluster of its own."""
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from aero_struct import InputError
from analysis import campaign

BIN = Path(sys.executable).parent
LCO = """
command: lco
fixed: {aero: strip, mount: plunge, t_end: 6000, window: 1000}
axes:
  ustar: [6.6, 6.8, 7.0, 7.2, 7.4, 7.6]
"""


def short(ustars: str) -> str:
    """LCO over these U* and 300 tau: quick cases."""
    return LCO.replace("[6.6, 6.8, 7.0, 7.2, 7.4, 7.6]", ustars).replace("t_end: 6000, window: 1000",
                                                                        "t_end: 300, window: 100")


def _wait(predicate, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, f"{what} within {timeout:g} s"
        time.sleep(0.05)


@pytest.fixture
def dask_cluster(tmp_path):
    """(address, {name: worker process}) of a scheduler on 127.0.0.1 and workers w0, w1 (no nanny,
    so a killed worker stays dead)."""
    from distributed import Client

    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    sched_file = tmp_path / "scheduler.json"
    logs = tmp_path / "dask"
    logs.mkdir()
    procs = [subprocess.Popen([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--scheduler-file", str(sched_file), "--no-dashboard"], env=env,
                              stdout=subprocess.DEVNULL, stderr=open(logs / "scheduler.log", "w"))]
    workers = {}
    try:
        _wait(lambda: sched_file.exists() and sched_file.stat().st_size > 0, 60, "the scheduler's address")
        address = json.loads(sched_file.read_text())["address"]
        for name in ("w0", "w1"):
            workers[name] = subprocess.Popen(
                [str(BIN / "dask"), "worker", address, "--nthreads", "1", "--no-nanny", "--name", name,
                 "--no-dashboard", "--host", "127.0.0.1"], env=env, stdout=subprocess.DEVNULL,
                stderr=open(logs / f"{name}.log", "w"))
        procs += workers.values()
        with Client(address, timeout="30s") as client:
            _wait(lambda: len(client.scheduler_info()["workers"]) == 2, 60, "two workers")
        yield address, workers
    finally:
        for p in procs:
            p.kill()
            p.wait(30)


def _figures(rows):
    """Every column but the wall times (the case's and lco's own)."""
    return [{k: v for k, v in r.items() if not k.endswith("wall_s")} for r in rows]


def test_a_killed_worker_loses_nothing_and_the_results_equal_the_local_pool(tmp_path, dask_cluster):
    from distributed import Client

    address, workers = dask_cluster
    spec = tmp_path / "spec.yaml"
    spec.write_text(LCO)
    out = tmp_path / "dask"
    done = {}
    thread = threading.Thread(target=lambda: done.update(campaign.sweep(spec, out, scheduler=address)))
    with Client(address, timeout="30s") as client:
        thread.start()

        def w0_busy():
            info = client.scheduler_info()["workers"]
            w0 = [addr for addr, w in info.items() if w["name"] == "w0"]
            return bool(w0) and bool(client.processing(workers=w0)[w0[0]])

        _wait(w0_busy, 60, "w0 computing a case")
        workers["w0"].send_signal(signal.SIGKILL)  # in the middle of its case
        thread.join(180)
        assert not thread.is_alive()
        assert [w["name"] for w in client.scheduler_info()["workers"].values()] == ["w1"]
    assert (done["total"], done["ran"], done["ok"], done["failed"]) == (6, 6, 6, 0)
    assert len(list((out / "cases").glob("*.json"))) == 6  # each case once
    local = campaign.sweep(spec, tmp_path / "local", jobs=2)
    assert _figures(done["rows"]) == _figures(local["rows"])  # bit for bit, whoever computed them
    assert {r["result_status"] for r in local["rows"]} == {"settled"}


def test_the_scheduler_option_reaches_a_running_cluster_and_a_bad_address_is_one_line(tmp_path, dask_cluster):
    address, _ = dask_cluster
    spec = tmp_path / "spec.yaml"
    spec.write_text(short("[7.0]"))
    run = subprocess.run([str(BIN / "aeroharvest"), "sweep", str(spec), "--out", str(tmp_path / "o"), "--scheduler",
                          address, "--json"], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout)["ok"] == 1
    bad = subprocess.run([str(BIN / "aeroharvest"), "sweep", str(spec), "--out", str(tmp_path / "b"), "--scheduler",
                          "tcp://127.0.0.1:9"], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1, bad.stderr
    assert "cannot reach the Dask scheduler tcp://127.0.0.1:9" in bad.stderr


def test_the_spec_cluster_section_starts_a_local_cluster_and_a_bad_one_is_refused(tmp_path):
    spec = tmp_path / "spec.yaml"
    spec.write_text(short("[6.8, 7.0]") + "cluster: {kind: local, workers: 2}\n")
    res = campaign.sweep(spec, tmp_path / "c")
    assert (res["ok"], res["failed"]) == (2, 0)
    spec.write_text(spec.read_text().replace("cluster: {kind: local, workers: 2}\n", ""))
    assert _figures(res["rows"]) == _figures(campaign.sweep(spec, tmp_path / "d", jobs=1)["rows"])
    for text, words in (("cluster: {kind: cloud}\n", "kind one of slurm, pbs"),
                        ("cluster: {kind: slurm, jobs: 0}\n", "jobs must be a whole number >= 1"),
                        ("cluster: {kind: slurm, nodes: 2}\n", "unknown key 'nodes'")):
        spec.write_text(LCO + text)
        with pytest.raises(InputError, match=words):
            campaign.load_spec(spec)
