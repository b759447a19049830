"""Message definitions for the recording, without ROS: the ``.msg`` files installed under
``<prefix>/share/<package>/msg`` (each prefix of AMENT_PREFIX_PATH, then sys.prefix), the ros2msg
schema text with its dependencies as rosbag2 writes it, the RIHS01 type hash from the installed
``<Name>.json``, and a QoS profile in the rosbag2 metadata form."""
from __future__ import annotations

import json
import os
import re
import sys
from pathlib import Path
from typing import Any, Iterator

from .conventions import RecordingError

_SEP = "=" * 80
_PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
               "int32", "uint32", "int64", "uint64", "string", "wstring"}
#: types whose CDR payload starts with a builtin_interfaces/Time (directly or as header.stamp)
_STAMPED_FIRST = {"std_msgs/msg/Header", "builtin_interfaces/msg/Time"}
_INFINITE = {"sec": 9223372036, "nsec": 854775807}


def full_name(name: str, package: str | None = None) -> str:
    """'pkg/Name', 'pkg/msg/Name' or 'Name' (relative to package) -> 'pkg/msg/Name'."""
    parts = name.split("/")
    if len(parts) == 1:
        if package is None:
            raise ValueError(f"message type {name!r} without package")
        return f"{package}/msg/{name}"
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    if len(parts) == 3 and parts[1] == "msg":
        return name
    raise ValueError(f"not a message type name: {name!r}")


def _share_dirs() -> list[Path]:
    dirs = [Path(p) / "share" for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    dirs.append(Path(sys.prefix) / "share")
    return dirs


def _msg_file(full: str) -> Path:
    pkg, _, name = full.split("/")
    for d in _share_dirs():
        f = d / pkg / "msg" / f"{name}.msg"
        if f.is_file():
            return f
    raise RecordingError(f"no installed definition for {full} (looked for share/{pkg}/msg/{name}.msg "
                         f"under AMENT_PREFIX_PATH and {sys.prefix})")


def _fields(text: str) -> Iterator[tuple[str, bool]]:
    """(base type, is_array) of each field of a .msg text, in order (constants skipped)."""
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.split(None, 1)
        if len(parts) < 2 or re.match(r"^\w+\s*=", parts[1]):
            continue  # constant NAME=VALUE (or malformed)
        ftype = parts[0]
        yield re.sub(r"\[.*\]$", "", ftype).split("<=")[0], "[" in ftype


def _field_types(text: str, package: str) -> list[str]:
    """Full names of the non-primitive field types of a .msg text, in order."""
    return [full_name(base, package) for base, _ in _fields(text) if base not in _PRIMITIVES]


def _first_field_type(text: str, package: str) -> str | None:
    """Full name of the type of the first field if it is a single (non-array) message, else None."""
    for base, is_array in _fields(text):
        if is_array or base in _PRIMITIVES:
            return None
        return full_name(base, package)
    return None


def message_definition(msgtype: str) -> tuple[str, list[str]]:
    """The ``ros2msg`` schema text of ``msgtype`` and the full names of its first-field chain.

    The text is the type's .msg followed by each dependency (depth first, once each) after a line
    of 80 '=' and ``MSG: pkg/Name``, as rosbag2 writes it.  The returned list starts with the
    type's first field type, then that type's first field type, ... (used to tell whether the
    payload starts with a time stamp).
    """
    full = full_name(msgtype)
    main = _msg_file(full).read_text()
    seen: dict[str, str] = {}

    def visit(name: str, text: str) -> None:
        for dep in _field_types(text, name.split("/")[0]):
            if dep not in seen and dep != full:
                seen[dep] = _msg_file(dep).read_text()
                visit(dep, seen[dep])

    visit(full, main)
    parts = [main.rstrip("\n")]
    for dep, text in seen.items():
        pkg, _, name = dep.split("/")
        parts.append(f"{_SEP}\nMSG: {pkg}/{name}\n{text.rstrip(chr(10))}")
    chain, name, text = [], full, main
    while True:
        first = _first_field_type(text, name.split("/")[0])
        if first is None:
            break
        chain.append(first)
        name, text = first, seen.get(first) or _msg_file(first).read_text()
    return "\n".join(parts) + "\n", chain


def starts_with_stamp(msgtype: str, chain: list[str]) -> bool:
    """Whether a CDR payload of ``msgtype`` (first-field chain ``chain``) starts with a Time."""
    return full_name(msgtype) in _STAMPED_FIRST or (bool(chain) and chain[0] in _STAMPED_FIRST)


def type_hash(msgtype: str) -> str:
    """RIHS01 hash from the installed <Name>.json, or '' when not available."""
    full = full_name(msgtype)
    try:
        f = _msg_file(full).with_suffix(".json")
        for entry in json.loads(f.read_text()).get("type_hashes", []):
            if entry.get("type_name") == full:
                return str(entry.get("hash_string", ""))
    except (RecordingError, OSError, ValueError):
        pass
    return ""


def qos_dict(depth: int, reliable: bool = True, transient_local: bool = False,
             keep_all: bool = False) -> dict[str, Any]:
    """One QoS profile in the rosbag2 v9 metadata form."""
    return {"history": "keep_all" if keep_all else "keep_last", "depth": int(depth),
            "reliability": "reliable" if reliable else "best_effort",
            "durability": "transient_local" if transient_local else "volatile",
            "deadline": dict(_INFINITE), "lifespan": dict(_INFINITE), "liveliness": "automatic",
            "liveliness_lease_duration": dict(_INFINITE), "avoid_ros_namespace_conventions": False}
