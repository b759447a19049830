"""Rung 6 (the nodes): a node's configuration as declared ROS 2 parameters, read from
--ros-args --params-file and -p the ROS way (aero_struct/nodes/parameters.py)."""
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from aero_struct import InputError
from aero_struct.nodes.parameters import declare_config, parameter_file
from aero_struct.nodes.structure_node import StructureConfig
from euler_flow.nodes.flow_node import FlowConfig
from harvester_rom.nodes.rom_node import RomConfig

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
#: a domain of this module's own (only participants are made, nothing is published)
DOMAIN = 1 + (int(os.environ.get("ROS_DOMAIN_ID", "100")) + 190) % 232


class ParamNode:
    """An rclpy node named `name` with the ROS arguments `ros_args` (context manager)."""

    def __init__(self, name: str, *ros_args: str):
        import rclpy

        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, args=["test", "--ros-args", *ros_args], domain_id=DOMAIN)
        self.node = rclpy.create_node(name, context=self.ctx)

    def __enter__(self):
        return self.node

    def __exit__(self, *exc):
        import rclpy

        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)


def config(cls, *ros_args):
    with ParamNode(cls.NAME, *ros_args) as node:
        return declare_config(node, cls)


@pytest.mark.parametrize("cls, file", [(StructureConfig, "structure_node.yaml"), (FlowConfig, "flow_node.yaml")])
def test_the_example_parameter_files_give_the_defaults(cls, file):
    assert config(cls, "--params-file", str(ROOT / "config" / file)) == cls()


def test_parameters_from_both_file_layouts_and_the_command_line(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text(yaml.safe_dump({
        "/**": {"ros__parameters": {"chi": 0.5, "dt": 0.1}},
        "structure_node": {"ros__parameters": {"ustar": 7, "section": {"mu": 80.0}, "wait_ready": ["recorder"],
                                               "t_end": 100.0}},
        "flow_node": {"ros__parameters": {"aero": "euler"}},  # another node's: not this one's business
    }))
    cfg = config(StructureConfig, "--params-file", str(f), "-p", "r:=10.0", "-p", "chi:=0.75")
    assert cfg == StructureConfig(ustar=7.0, chi=0.75, r=10.0, dt=0.1, t_end=100.0, section={"mu": 80.0},
                                  wait_ready=("recorder",))
    assert isinstance(cfg.ustar, float)  # an integer given for a real is that real


def test_the_launcher_s_files_give_back_the_config(tmp_path):
    for cfg in (StructureConfig(ustar=6.5, mount="pitch", section={"beta_alpha": 50.0, "zeta_alpha": 0.01},
                                wait_ready=("recorder", "rom_node"), wait_done=("rom_node",), t_end=10.0),
                FlowConfig(aero="euler", mach=0.2, mesh="16x6", far_field="wake", gust="1-cos:amp=0.01,length=20"),
                RomConfig(basis="+electrical", basis_at=7.5, mode="assimilate", every=5)):
        f = tmp_path / f"{cfg.NAME}.yaml"
        f.write_text(yaml.safe_dump(parameter_file(cfg)))
        assert config(type(cfg), "--params-file", str(f)) == cfg
        assert config(type(cfg), "--params-file", str(f), "-r", "__ns:=/case_a") == cfg  # in any namespace


@pytest.mark.parametrize("arg, words", [
    ("bogus:=1", "unknown parameter 'bogus' for structure_node; known: ustar, mount, chi, r, section.NAME, dt,"),
    ("section.muu:=80.0", "unknown parameter 'section.muu' for structure_node"),
    ("r:=-1.0", "parameter r: -1.0 is out of its range (a real >= 0)"),
    ("max_iterations:=0", "parameter max_iterations: 0 is out of its range (an integer >= 1)"),
    ("ustar:=fast", "parameter ustar: 'fast' is a string, not a double"),
    ("r:=0.0", "r must be > 0, got 0"),  # in the descriptor's range, refused by the config's own check
    ("mount:=wing", "unknown mounting 'wing'; choose one of none, plunge, pitch, flap"),
])
def test_bad_parameters_are_one_line_errors(arg, words):
    with pytest.raises(InputError) as err:
        config(StructureConfig, "-p", arg)
    assert str(err.value).startswith(words) and "\n" not in str(err.value)


def test_every_parameter_is_described_read_only_and_ranged():
    from rcl_interfaces.msg import ParameterType

    with ParamNode(StructureConfig.NAME) as node:
        declare_config(node, StructureConfig)
        d = {name: node.describe_parameter(name) for name in StructureConfig.PARAMETERS}
        sec = node.describe_parameter("section.mu")
    assert all(x.description and x.read_only for x in d.values())
    assert d["ustar"].type == ParameterType.PARAMETER_DOUBLE and d["ustar"].floating_point_range[0].from_value == 0.0
    assert d["max_iterations"].integer_range[0].from_value == 1
    assert d["wait_ready"].type == ParameterType.PARAMETER_STRING_ARRAY
    assert sec.read_only and "SectionParams" in sec.description and sec.type == ParameterType.PARAMETER_DOUBLE


def test_a_node_refuses_a_bad_parameter_with_one_line_and_exit_code_2():
    p = subprocess.run([str(BIN / "aeroharvest-flow"), "--domain-id", str(DOMAIN), "--ros-args", "-p", "dt:=-0.2"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    assert p.stderr.strip().splitlines() == ["flow_node: error: parameter dt: -0.2 is out of its range (a real >= 0)"]


def test_a_missing_parameter_file_is_one_line_with_exit_code_2(tmp_path):
    p = subprocess.run([str(BIN / "aeroharvest-structure"), "--ros-args", "--params-file", str(tmp_path / "no.yaml")],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("aeroharvest-structure: error: Failed to parse ROS arguments: ")
    assert "no.yaml" in lines[0]
