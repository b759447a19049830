"""The Foxglove layout of a co-simulation recording (config/foxglove_cosim.json) names only what
the recording holds: every message path's topic is a protocol topic (protocol.TOPIC_TYPES) and
every field along the path exists in that topic's .msg definition, with array indices inside the
declared fixed length.  A misspelt field, a wrong index or a topic the protocol does not publish
fails here, not silently as an empty plot in Foxglove.

The .msg files are parsed from ros_ws/src/aeroharvest_msgs/msg; the three standard ROS 2 types the
protocol uses (std_msgs/Header, builtin_interfaces/Time, rosgraph_msgs/Clock) are written out below.
"""
from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from aero_struct.nodes import protocol

ROOT = Path(__file__).resolve().parents[2]
LAYOUT = ROOT / "config" / "foxglove_cosim.json"
MSG_DIR = ROOT / "ros_ws" / "src" / "aeroharvest_msgs" / "msg"
PACKAGE = "aeroharvest_msgs"

#: ROS 2's own definitions of the standard types the protocol's messages use.
STANDARD = {
    "std_msgs/msg/Header": "builtin_interfaces/Time stamp\nstring frame_id\n",
    "builtin_interfaces/msg/Time": "int32 sec\nuint32 nanosec\n",
    "rosgraph_msgs/msg/Clock": "builtin_interfaces/Time clock\n",
}
NUMERIC = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32",
           "int64", "uint64"}
PRIMITIVE = NUMERIC | {"string", "wstring"}
#: a path's end may also be a time (Foxglove plots builtin_interfaces/Time, e.g. .header.stamp)
PLOTTABLE_MESSAGES = {"builtin_interfaces/msg/Time"}
FIELD_LINE = re.compile(r"^(?P<type>[A-Za-z0-9_/]+)(?P<array>\[(?P<bound><=)?(?P<n>\d*)\])?(?:<=\d+)?\s+"
                        r"(?P<name>[a-z][a-z0-9_]*)(?:\s+.*)?$")
SEGMENT = re.compile(r"^(?P<name>[A-Za-z_][A-Za-z0-9_]*)(?:\[(?P<index>\d+)\])?$")


def _full_type(name: str, package: str) -> str:
    if name in PRIMITIVE:
        return name
    parts = name.split("/")
    if len(parts) == 1:
        return f"{package}/msg/{name}"
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    return name


def parse_msg(text: str, package: str) -> dict[str, tuple[str, int | None]]:
    """field -> (full type, array length): None for a single value, 0 for an unbounded or
    bounded (<=N) sequence, N for a fixed array T[N]."""
    fields = {}
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        if re.match(r"^\S+\s+[A-Z][A-Z0-9_]*\s*=", line):
            continue  # a constant
        m = FIELD_LINE.match(line)
        assert m, f"cannot parse the .msg line {raw!r}"
        if m["array"] is None:
            length = None
        elif m["bound"] or not m["n"]:
            length = 0
        else:
            length = int(m["n"])
        fields[m["name"]] = (_full_type(m["type"], package), length)
    return fields


def definitions() -> dict[str, dict[str, tuple[str, int | None]]]:
    defs = {name: parse_msg(text, name.split("/")[0]) for name, text in STANDARD.items()}
    for f in sorted(MSG_DIR.glob("*.msg")):
        defs[f"{PACKAGE}/msg/{f.stem}"] = parse_msg(f.read_text(), PACKAGE)
    return defs


DEFS = definitions()


def check_path(path: str) -> str:
    """The topic of a Foxglove message path, after checking every field and index against the
    .msg definitions (AssertionError naming what is wrong)."""
    assert path.startswith("/") and "." in path, f"{path!r}: not a /topic.field message path"
    topic, _, rest = path.partition(".")
    known = ", ".join(protocol.TOPIC_TYPES)
    assert topic in protocol.TOPIC_TYPES, f"{path!r}: {topic} is not a protocol topic ({known})"
    current = protocol.TOPIC_TYPES[topic]
    for seg in rest.split("."):
        m = SEGMENT.match(seg)
        assert m, f"{path!r}: segment {seg!r} is not 'field' or 'field[N]'"
        fields = DEFS.get(current)
        assert fields is not None, f"{path!r}: no definition of {current}"
        assert m["name"] in fields, f"{path!r}: {current} has no field {m['name']!r} (fields: {', '.join(fields)})"
        current, length = fields[m["name"]]
        if m["index"] is not None:
            assert length is not None, f"{path!r}: {m['name']} is not an array"
            assert length == 0 or int(m["index"]) < length, \
                f"{path!r}: index {m['index']} outside {m['name']}[{length}]"
        else:
            assert length is None, f"{path!r}: {m['name']} is an array; name one element"
    assert current in NUMERIC or current in PLOTTABLE_MESSAGES, f"{path!r} ends at {current}, not a plottable value"
    return topic


def layout() -> dict:
    return json.loads(LAYOUT.read_text())


def panel_paths(config: dict) -> list[tuple[str, str]]:
    """(role, path) of every message path in one panel's config."""
    out = []
    for s in config.get("paths", []):
        out.append(("y", s["value"]))
        for key in ("xValuePath", "timestampPath"):
            if s.get(key):
                out.append((key, s[key]))
    if config.get("xAxisPath", {}).get("value"):
        out.append(("xAxisPath", config["xAxisPath"]["value"]))
    return out


def leaves(node) -> list[str]:
    if isinstance(node, str):
        return [node]
    return leaves(node["first"]) + leaves(node["second"])


def test_the_message_definitions_cover_every_protocol_topic():
    for topic, msgtype in protocol.TOPIC_TYPES.items():
        assert msgtype in DEFS, f"{topic}: no .msg definition of {msgtype}"


def test_every_message_path_names_a_protocol_topic_and_existing_fields():
    doc = layout()
    paths = [p for cfg in doc["configById"].values() for _, p in panel_paths(cfg)]
    assert paths, "the layout holds no message paths"
    for p in paths:
        check_path(p)


def test_every_series_takes_its_x_values_from_its_own_topic():
    """An XY plot pairs x and y by message: both must come from the same topic."""
    for pid, cfg in layout()["configById"].items():
        if cfg.get("xAxisVal") not in ("custom", "currentCustom"):
            continue
        default = cfg.get("xAxisPath", {}).get("value")
        for s in cfg["paths"]:
            x = s.get("xValuePath") or default
            assert x, f"{pid}: series {s['value']} has no x values"
            assert check_path(x) == check_path(s["value"]), f"{pid}: {s['value']} plotted against {x}"


def test_the_layout_tree_places_every_panel_once():
    doc = layout()
    placed = leaves(doc["layout"])
    assert sorted(placed) == sorted(doc["configById"]), "panels in the tree and in configById differ"
    assert all(pid.split("!")[0] == "Plot" for pid in placed)


def test_the_layout_shows_the_twin_beside_the_full_model_and_the_coupling():
    ys = {p for cfg in layout()["configById"].values() for role, p in panel_paths(cfg) if role == "y"}
    for topic in (protocol.STATE, protocol.TWIN_STATE):
        for field in ("q[0]", "q[1]", "q[2]", "v"):
            assert f"{topic}.{field}" in ys, f"{topic}.{field} is not plotted"
    for field in ("coupling_iterations", "interface_residual"):
        assert f"{protocol.STATE}.{field}" in ys
    assert any(p.startswith(protocol.TWIN_METRICS + ".") for p in ys)


@pytest.mark.parametrize("path, words", [
    ("/aeroharvest/state.q[3]", "outside"),
    ("/aeroharvest/state.qq[1]", "no field"),
    ("/aeroharvest/state.q", "an array"),
    ("/aeroharvest/twin/metric.tau", "not a protocol topic"),
    ("/aeroharvest/twin/metrics.error_q[1].x", "no definition"),
    ("/aeroharvest/state.header", "not a plottable"),
    ("/aeroharvest/state.q[:]", "segment"),
])
def test_the_check_catches_a_wrong_path(path, words):
    with pytest.raises(AssertionError, match=re.escape(words)):
        check_path(path)


def test_sim_time_paths_are_valid():
    assert check_path(f"{protocol.STATE}.header.stamp") == protocol.STATE
    assert check_path(f"{protocol.TWIN_METRICS}.tau") == protocol.TWIN_METRICS
    assert check_path(f"{protocol.CLOCK}.clock.sec") == protocol.CLOCK
