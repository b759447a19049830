"""A node's configuration as declared ROS 2 parameters (docs/cosim_protocol.md, Parameters).

Every field of a node's frozen config dataclass (runtime.NodeConfig) is a parameter of the node,
declared with a descriptor: its description, its range where it has one, read-only (the nodes read
their configuration once, at start-up, so a change mid-run would mean nothing).  Values come the
standard way, from `--ros-args --params-file FILE` (the `node_name: ros__parameters:` and `/**`
layouts) and `-p name:=value`; the defaults are the dataclass's, the paper's.  The section's
overrides are the parameters section.NAME, one per field of aero_struct.SectionParams.  An integer
given for a real parameter is taken as that real (`ustar: 7`); any other mismatch of type, a value
out of range or a parameter the node does not declare is an InputError (one line, exit code 2).
"""
from __future__ import annotations

import math
from dataclasses import MISSING, fields

from ..checks import InputError
from ..section import SectionParams

#: The ranges a descriptor can carry, in the words of the errors (ROS ranges are closed, so a real
#: that must be positive has [0, inf] and its dataclass refuses 0 itself).
REAL = "a real >= 0"
COUNT = "an integer >= 1"
NATURAL = "an integer >= 0"
INT_MAX = 2**31 - 1

#: The parameters that flow_node and rom_node share: the flow model's options and the start-up wait.
FLOW_MODEL = {
    "mach": ("euler: Mach number (default 0.10)", REAL),
    "mesh": ("euler: mesh label NIxNJ[:radius=R][:first=H][:far=H] (default 96x32)", None),
    "far_field": ("euler: far-field reference state, wake, freestream or vortex (default wake)", None),
}
STARTUP = {"startup_timeout": ("seconds to wait for the peers at start-up", REAL)}
#: The parameters that structure_node and flow_node share: their checkpoints and the resume.
RESUME = {
    "checkpoint_every": ("windows between checkpoints in the run folder (0: only the run's last window)", NATURAL),
    "resume_window": ("continue from the checkpoints of this window (0: a fresh start; aeroharvest cosim --resume)",
                      NATURAL),
}


def _default(f):
    return f.default if f.default is not MISSING else f.default_factory()


def _ptype(f):
    """The ROS parameter type of a dataclass field, from its default or its annotation."""
    from rclpy.parameter import Parameter

    T = Parameter.Type
    default = _default(f)
    for py, t in ((bool, T.BOOL), (int, T.INTEGER), (float, T.DOUBLE), (str, T.STRING), (tuple, T.STRING_ARRAY)):
        if isinstance(default, py):
            return t
    annotation = str(f.type)
    for word, t in (("float", T.DOUBLE), ("str", T.STRING), ("int", T.INTEGER)):
        if annotation.startswith(word):
            return t
    raise TypeError(f"parameter {f.name}: no ROS type for {annotation}")


def _descriptor(name: str, ptype, description: str, bound: str | None):
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

    d = ParameterDescriptor(name=name, type=int(ptype), description=description, read_only=True)
    if bound == REAL:
        d.floating_point_range = [FloatingPointRange(from_value=0.0, to_value=math.inf)]
    elif bound in (COUNT, NATURAL):
        d.integer_range = [IntegerRange(from_value=int(bound == COUNT), to_value=INT_MAX, step=1)]
    return d


def _declare(node, name: str, ptype, default, descriptor, bound: str | None = None):
    """The parameter's value: its override (an integer taken as a real where a real is declared)
    or the default; None for an optional parameter without either."""
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
    from rclpy.parameter import Parameter

    given = node._parameter_overrides.get(name)  # rclpy has no public accessor for the overrides
    value, ignore = (Parameter.Type(ptype) if default in (None, ()) else default), False
    if given is not None and ptype == Parameter.Type.DOUBLE and given.type_ == Parameter.Type.INTEGER:
        value, ignore = float(given.value), True
    try:
        p = node.declare_parameter(name, value, descriptor, ignore_override=ignore)
    except InvalidParameterTypeException:
        raise InputError(f"parameter {name}: {given.value!r} is a {given.type_.name.lower()}, "
                         f"not a {Parameter.Type(ptype).name.lower()}") from None
    except InvalidParameterValueException:
        v = given.value if not ignore else value
        raise InputError(f"parameter {name}: {v!r} is out of its range ({bound})") from None
    if ptype == Parameter.Type.STRING_ARRAY:
        return tuple(p.value or ())
    return p.value


def as_parameters(cfg) -> dict:
    """cfg (a NodeConfig) as the `ros__parameters` mapping of a parameter file: tuples as lists,
    the section's overrides nested (section.NAME), None and empty values left out (the defaults)."""
    out = {}
    for f in fields(cfg):
        v = getattr(cfg, f.name)
        if v is None or v == () or v == {}:
            continue
        out[f.name] = list(v) if isinstance(v, tuple) else dict(v) if isinstance(v, dict) else v
    return out


def parameter_file(cfg) -> dict:
    """The parameter file of cfg's node: its as_parameters() under /**/NAME, which matches the node
    in any namespace (a bare NAME matches it in the root namespace only)."""
    return {f"/**/{cfg.NAME}": {"ros__parameters": as_parameters(cfg)}}


def declare_config(node, config_cls):
    """config_cls (a NodeConfig dataclass) from the parameters of the rclpy node `node`, each
    declared with its descriptor (module docstring)."""
    from rclpy.parameter import Parameter

    words = config_cls.PARAMETERS
    values = {}
    for f in fields(config_cls):
        if f.name == "section":
            section = {}
            for s in fields(SectionParams):
                name = f"section.{s.name}"
                d = _descriptor(name, Parameter.Type.DOUBLE, f"section parameter {s.name} (aero_struct.SectionParams; "
                                f"default the paper's, {s.default:g})", None)
                v = _declare(node, name, Parameter.Type.DOUBLE, s.default, d)
                if name in node._parameter_overrides:
                    section[s.name] = v
            values["section"] = section
            continue
        description, bound = words[f.name]
        ptype = _ptype(f)
        d = _descriptor(f.name, ptype, description, bound)
        values[f.name] = _declare(node, f.name, ptype, _default(f), d, bound)
    unknown = sorted(set(node._parameter_overrides) - set(node._parameters))
    if unknown:
        known = [f.name if f.name != "section" else "section.NAME" for f in fields(config_cls)]
        raise InputError(f"unknown parameter {unknown[0]!r} for {config_cls.NAME}; known: {', '.join(known)}")
    return config_cls.from_dict(values)
