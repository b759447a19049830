"""Rung 6 (the co-simulation beyond one host): flow_node in a network namespace of its own,
structure_node and the recorder in another, joined by a veth pair with addresses of their own,
discovery on the subnet and UDP the only transport (docs/cosim_protocol.md, Discovery, domains,
hosts).  The test talks to nothing but the two namespaces it creates (they hold only their loopback
and the veth ends; multicast goes out on the veth alone) and removes them at the end."""
import json
import os
import subprocess
import sys
import time
import uuid
from pathlib import Path

import numpy as np
import pytest
import yaml

from aero_struct import SectionParams
from aero_struct.nodes.parameters import parameter_file
from aero_struct.nodes.structure_node import StructureConfig
from analysis import recording
from analysis.launch import FAST_DISCOVERY, launch
from euler_flow.nodes.flow_node import FlowConfig

pytestmark = pytest.mark.ros

BIN = Path(sys.executable).parent
BASE_DOMAIN = int(os.environ.get("ROS_DOMAIN_ID", "100"))
SEC = SectionParams()
HOSTS = {"a": "10.213.7.1", "b": "10.213.7.2"}


def domain(offset: int) -> int:
    return 1 + (BASE_DOMAIN + 200 + offset) % 232


def sh(*cmd: str) -> None:
    subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=30)


@pytest.fixture
def two_hosts():
    """Network namespaces a and b, each with lo and one end of a veth pair (10.213.7.1/24 and .2/24),
    multicast routed to the veth; skipped with the reason where they cannot be made."""
    tag = uuid.uuid4().hex[:6]
    ns = {h: f"ah{h}{tag}" for h in HOSTS}
    made = []
    try:
        for h in HOSTS:
            sh("ip", "netns", "add", ns[h])
            made.append(ns[h])
        sh("ip", "link", "add", f"va{tag}", "netns", ns["a"], "type", "veth", "peer", "name", f"vb{tag}",
           "netns", ns["b"])
    except (OSError, subprocess.CalledProcessError) as err:
        for n in made:
            subprocess.run(["ip", "netns", "del", n], capture_output=True)
        detail = err.stderr.strip() if isinstance(err, subprocess.CalledProcessError) else err
        pytest.skip(f"network namespaces cannot be made here (needs root and ip netns): {detail}")
    try:
        for h, dev in (("a", f"va{tag}"), ("b", f"vb{tag}")):
            sh("ip", "-n", ns[h], "link", "set", "lo", "up")
            sh("ip", "-n", ns[h], "addr", "add", f"{HOSTS[h]}/24", "dev", dev)
            sh("ip", "-n", ns[h], "link", "set", dev, "up", "multicast", "on")
            sh("ip", "-n", ns[h], "route", "add", "224.0.0.0/4", "dev", dev)
        yield ns
    finally:
        for n in ns.values():
            subprocess.run(["ip", "netns", "del", n], capture_output=True)


def test_flow_node_on_another_host(two_hosts, tmp_path):
    """The run at U* 7 (strip theory, 200 tau) with flow_node in namespace b equals the same run
    launched on one host, bit for bit, and the recording made in namespace a holds every window."""
    dom = domain(0)
    s = StructureConfig(ustar=7.0, section=SEC.as_dict(), t_end=200.0, wait_ready=("recorder",))
    f = FlowConfig(section=SEC.as_dict())
    alone = launch(tmp_path / "alone", s, f, domain_id=domain(1), quiet=True)
    assert alone["status"] == "ok", alone
    for cfg in (s, f):
        (tmp_path / f"{cfg.NAME}.yaml").write_text(yaml.safe_dump(parameter_file(cfg)))
    env = {**os.environ, "ROS_DOMAIN_ID": str(dom), "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET",
           "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4", "FASTDDS_DEFAULT_PROFILES_FILE": str(FAST_DISCOVERY)}
    env.pop("RMW_IMPLEMENTATION", None)

    def on(host, *cmd):
        return subprocess.Popen(["ip", "netns", "exec", two_hosts[host], *cmd], env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)

    procs = {
        "recorder": on("a", str(BIN / "aeroharvest-recorder"), "--bag", str(tmp_path / "bag"), "--metadata-json",
                       json.dumps({"hosts": HOSTS}), "--startup-timeout", "120", "--idle-timeout", "30"),
        "flow_node": on("b", str(BIN / "aeroharvest-flow"), "--ros-args", "--params-file",
                        str(tmp_path / "flow_node.yaml")),
    }
    time.sleep(1.0)
    procs["structure_node"] = on("a", str(BIN / "aeroharvest-structure"), "--ros-args", "--params-file",
                                 str(tmp_path / "structure_node.yaml"))
    try:
        for name, p in procs.items():
            _, err = p.communicate(timeout=180)
            assert p.returncode == 0, f"{name}: {err}"
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
    # every window crossed the veth: a Motion and a Loads at least, each way (no shared-memory path)
    for host, dev in (("a", "va"), ("b", "vb")):
        link = json.loads(subprocess.run(["ip", "-n", two_hosts[host], "-s", "-j", "link", "show"], check=True,
                                         capture_output=True, text=True).stdout)
        stats = next(x["stats64"] for x in link if x["ifname"].startswith(dev))
        assert stats["tx"]["packets"] > 1000 and stats["rx"]["packets"] > 1000, (host, stats)
    there, here = recording.committed_states(tmp_path / "bag"), recording.committed_states(tmp_path / "alone" / "bag")
    np.testing.assert_array_equal(there.step, np.arange(1001))
    np.testing.assert_array_equal(there.q, here.q)
    np.testing.assert_array_equal(there.v, here.v)


def test_discovery_stays_on_this_host_unless_asked(monkeypatch):
    from analysis.launch import node_env

    monkeypatch.delenv("ROS_AUTOMATIC_DISCOVERY_RANGE", raising=False)
    assert node_env(5)["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert node_env(5, "subnet")["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")
    assert node_env(5)["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"  # the environment's, where set
    assert node_env(5, "localhost")["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"  # the option wins
