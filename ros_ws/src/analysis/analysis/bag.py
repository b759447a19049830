"""Recordings: rosbag2-format directories with one MCAP file, read (and written) without ROS.

A recording directory holds ``metadata.yaml`` (rosbag2 format version 9) and ``<dir>_0.mcap``
(profile ``ros2``, ``ros2msg`` schemas with their dependencies, CDR messages).  It opens with
``rosbags`` (``rosbags.rosbag2.Reader``, ``rosbags.highlevel.AnyReader``), with the ``mcap`` reader,
with Foxglove and with ``ros2 bag``.  :class:`BagWriter` is what the recorder node uses.

Conventions of the files written here (aeroharvest recorder):

* MCAP log time = receive time (ns since the Unix epoch, made non-decreasing); MCAP publish time =
  the message's own sim-time stamp (``header.stamp``, or the value of a ``rosgraph_msgs/Clock``),
  as ``sec * 1e9 + nanosec`` with tau in the seconds field.  Offline analysis uses the latter only.
* The file is unchunked and flushed after every message, so a recorder killed with SIGKILL leaves
  a file that ends after its last complete record (no summary, no footer).  The readers here stop
  at that point; :func:`repair` writes a finalised copy that any MCAP/rosbag2 tool opens.
* The run's parameters, software version and git commit are in an MCAP metadata record named
  ``aeroharvest`` (written first, so it survives truncation) and in ``metadata.yaml`` custom_data
  under ``aeroharvest.*`` keys.  A preliminary ``metadata.yaml`` (``aeroharvest.status: recording``)
  is written at start and replaced at close (``closed``).

This module imports no rclpy: message definitions come from the ``.msg`` files installed under
``<prefix>/share/<package>/msg`` and decoding uses ``rosbags``' typestore built from the schemas
stored in the file.
"""
from __future__ import annotations

import json
import os
import re
import struct
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping, NamedTuple

import numpy as np
import yaml

__all__ = [
    "BagError", "BagWriter", "CommittedStates", "RawMessage", "STATE_TYPE",
    "committed_states", "info", "mcap_path", "message_definition", "read_messages", "read_raw",
    "repair", "run_metadata",
]

STATE_TYPE = "aeroharvest_msgs/msg/CommittedState"
METADATA_RECORD = "aeroharvest"          # MCAP metadata record holding the run's information
END_RECORD = "aeroharvest_end"           # written at close: how the recording ended
CUSTOM_PREFIX = "aeroharvest."           # metadata.yaml custom_data keys
ROSBAG2_VERSION = 9
_SEP = "=" * 80
_PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
               "int32", "uint32", "int64", "uint64", "string", "wstring"}
#: types whose CDR payload starts with a builtin_interfaces/Time (directly or as header.stamp)
_STAMPED_FIRST = {"std_msgs/msg/Header", "builtin_interfaces/msg/Time"}
_INFINITE = {"sec": 9223372036, "nsec": 854775807}


class BagError(Exception):
    """A recording that cannot be read (missing, not MCAP, corrupt before its end)."""


# ---------------------------------------------------------------------------------------------
# message definitions (from the installed .msg files)


def _full_name(name: str, package: str | None = None) -> str:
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
    raise BagError(f"no installed definition for {full} (looked for share/{pkg}/msg/{name}.msg "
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
    return [_full_name(base, package) for base, _ in _fields(text) if base not in _PRIMITIVES]


def _field_types_first(text: str, package: str) -> str | None:
    """Full name of the type of the first field if it is a single (non-array) message, else None."""
    for base, is_array in _fields(text):
        if is_array or base in _PRIMITIVES:
            return None
        return _full_name(base, package)
    return None


def message_definition(msgtype: str) -> tuple[str, list[str]]:
    """The ``ros2msg`` schema text of ``msgtype`` and the full names of its first-field chain.

    The text is the type's .msg followed by each dependency (depth first, once each) after a line
    of 80 '=' and ``MSG: pkg/Name``, as rosbag2 writes it.  The returned list starts with the
    type's first field type, then that type's first field type, ... (used to tell whether the
    payload starts with a time stamp).
    """
    full = _full_name(msgtype)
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
        first = _field_types_first(text, name.split("/")[0])
        if first is None:
            break
        chain.append(first)
        name, text = first, seen.get(first) or _msg_file(first).read_text()
    return "\n".join(parts) + "\n", chain



def _type_hash(msgtype: str) -> str:
    """RIHS01 hash from the installed <Name>.json, or '' when not available."""
    full = _full_name(msgtype)
    try:
        f = _msg_file(full).with_suffix(".json")
        for entry in json.loads(f.read_text()).get("type_hashes", []):
            if entry.get("type_name") == full:
                return str(entry.get("hash_string", ""))
    except (BagError, OSError, ValueError):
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


# ---------------------------------------------------------------------------------------------
# writing


def sim_stamp_ns(data: bytes) -> int | None:
    """The Time at the start of a CDR payload (after the 4-byte encapsulation) in ns, or None."""
    if len(data) < 12:
        return None
    fmt = "<iI" if data[1] & 1 else ">iI"
    sec, nsec = struct.unpack_from(fmt, data, 4)
    return max(0, sec * 1_000_000_000 + nsec)


_MAGIC = b"\x89MCAP0\r\n"
_MSG_HEAD = struct.Struct("<BQHIQQ")   # opcode, record length, channel id, sequence, log time, publish time


class _McapStream:
    """A minimal unchunked MCAP writer: records go straight to the file in call order.

    Messages are packed by hand (about 3 us each with a flush, against about 17 us through
    ``mcap.writer.Writer``); the other records use the ``mcap`` package's record classes.  The
    summary (schemas, channels, statistics, metadata index, summary offsets) and footer are
    written by :meth:`finish`.
    """

    def __init__(self, f, profile: str, library: str) -> None:
        from mcap.records import Header

        self.f = f
        self.schemas: list = []
        self.channels: list = []
        self.meta_index: list = []
        self.counts: dict[int, int] = {}
        self.message_count = 0
        self.start = 0
        self.end = 0
        f.write(_MAGIC)
        self._record(Header(profile=profile, library=library))

    def _record(self, record) -> tuple[int, int]:
        from mcap.data_stream import RecordBuilder

        b = RecordBuilder()
        record.write(b)
        data = b.end()
        offset = self.f.tell()
        self.f.write(data)
        return offset, len(data)

    def schema(self, name: str, encoding: str, data: bytes) -> int:
        from mcap.records import Schema

        s = Schema(id=len(self.schemas) + 1, name=name, encoding=encoding, data=data)
        self.schemas.append(s)
        self._record(s)
        return s.id

    def channel(self, topic: str, encoding: str, schema_id: int, metadata: dict[str, str]) -> int:
        from mcap.records import Channel

        c = Channel(id=len(self.channels) + 1, topic=topic, message_encoding=encoding, schema_id=schema_id,
                    metadata=dict(metadata))
        self.channels.append(c)
        self.counts[c.id] = 0
        self._record(c)
        return c.id

    def metadata(self, name: str, data: dict[str, str]) -> None:
        from mcap.records import Metadata, MetadataIndex

        offset, length = self._record(Metadata(name=name, metadata=dict(data)))
        self.meta_index.append(MetadataIndex(offset=offset, length=length, name=name))

    def message(self, channel_id: int, log_time: int, publish_time: int, sequence: int, data: bytes) -> None:
        self.f.write(_MSG_HEAD.pack(5, 22 + len(data), channel_id, sequence & 0xFFFFFFFF, log_time, publish_time))
        self.f.write(data)
        if not self.message_count:
            self.start = log_time
        self.end = log_time
        self.message_count += 1
        self.counts[channel_id] += 1

    def finish(self) -> None:
        import zlib

        from mcap.data_stream import RecordBuilder
        from mcap.opcode import Opcode
        from mcap.records import DataEnd, Footer, Statistics, SummaryOffset

        self._record(DataEnd(data_section_crc=0))
        summary_start = self.f.tell()
        b = RecordBuilder()
        offsets = []

        def group(opcode, records) -> None:
            if records:
                start = b.count
                for r in records:
                    r.write(b)
                offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + start,
                                             group_length=b.count - start))

        group(Opcode.SCHEMA, self.schemas)
        group(Opcode.CHANNEL, self.channels)
        group(Opcode.STATISTICS, [Statistics(
            message_count=self.message_count, schema_count=len(self.schemas), channel_count=len(self.channels),
            attachment_count=0, metadata_count=len(self.meta_index), chunk_count=0,
            message_start_time=self.start, message_end_time=self.end, channel_message_counts=dict(self.counts))])
        group(Opcode.METADATA_INDEX, self.meta_index)
        summary_offset_start = summary_start + b.count
        for o in offsets:
            o.write(b)
        summary = b.end()
        crc = zlib.crc32(summary)
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, summary_offset_start), crc)
        self.f.write(summary)
        self._record(Footer(summary_start=summary_start, summary_offset_start=summary_offset_start, summary_crc=crc))
        self.f.write(_MAGIC)


class BagWriter:
    """Writes a rosbag2 directory (version 9) with one unchunked MCAP file.

    ``topics`` maps topic -> message type; ``qos`` maps topic -> list of QoS dicts (see
    :func:`qos_dict`); ``info`` is the run's information (str values) stored in the MCAP metadata
    record ``aeroharvest`` and in metadata.yaml custom_data.  ``flush_every``: flush the file after
    this many messages (1: every message; what a SIGKILL can lose).  Messages are written in call
    order; log times are made non-decreasing (rosbags refuses unindexed files that go back).
    """

    def __init__(self, bag_dir: str | os.PathLike, topics: Mapping[str, str], *,
                 qos: Mapping[str, list[dict]] | None = None, info: Mapping[str, str] | None = None,
                 flush_every: int = 1, library: str = "aeroharvest") -> None:
        self.dir = Path(bag_dir)
        if self.dir.exists():
            raise FileExistsError(f"{self.dir} already exists")
        self.dir.mkdir(parents=True)
        self.file_name = f"{self.dir.name}_0.mcap"
        self.path = self.dir / self.file_name
        self.info = {str(k): str(v) for k, v in (info or {}).items()}
        self.flush_every = max(1, int(flush_every))
        self._f = open(self.path, "wb")
        self._w = _McapStream(self._f, profile="ros2", library=library)
        self._w.metadata(METADATA_RECORD, self.info)
        self.topics: dict[str, dict[str, Any]] = {}
        schema_ids: dict[str, int] = {}
        for topic, msgtype in topics.items():
            msgtype = _full_name(msgtype)
            text, chain = message_definition(msgtype)
            rihs = _type_hash(msgtype)
            if msgtype not in schema_ids:
                schema_ids[msgtype] = self._w.schema(msgtype, "ros2msg", text.encode())
            profiles = list((qos or {}).get(topic, []))
            meta = {"offered_qos_profiles": yaml.safe_dump(profiles, sort_keys=False).strip() if profiles else ""}
            if rihs:
                meta["topic_type_hash"] = rihs
            cid = self._w.channel(topic, "cdr", schema_ids[msgtype], meta)
            stamped = msgtype in _STAMPED_FIRST or (bool(chain) and chain[0] in _STAMPED_FIRST)
            self.topics[topic] = {"type": msgtype, "channel": cid, "count": 0, "qos": profiles,
                                  "hash": rihs, "stamped": stamped}
        self.count = 0
        self._unflushed = 0
        self.first_ns: int | None = None
        self.last_ns = 0
        self.last_sim_ns = 0
        self.closed = False
        self._write_yaml(status="recording")
        self.flush()

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None,
              sequence: int | None = None) -> None:
        """Write one serialized message.  publish_time defaults to its sim-time stamp (see module)."""
        t = self.topics[topic]
        log_time_ns = max(int(log_time_ns), self.last_ns)
        if publish_time_ns is None:
            stamp = sim_stamp_ns(data) if t["stamped"] else None
            publish_time_ns = self.last_sim_ns if stamp is None else stamp
        if t["type"] == "rosgraph_msgs/msg/Clock":
            self.last_sim_ns = publish_time_ns  # the clock value, for messages without a stamp
        t["count"] += 1
        self._w.message(t["channel"], log_time_ns, publish_time_ns, t["count"] if sequence is None else sequence,
                        data)
        self.count += 1
        if self.first_ns is None:
            self.first_ns = log_time_ns
        self.last_ns = log_time_ns
        self._unflushed += 1
        if self._unflushed >= self.flush_every:
            self.flush()

    def flush(self) -> None:
        self._f.flush()
        self._unflushed = 0

    def close(self, **end: str) -> None:
        """Finish the MCAP file (summary, footer) and write the final metadata.yaml."""
        if self.closed:
            return
        self.closed = True
        self._w.metadata(END_RECORD, {k: str(v) for k, v in end.items()})
        meta = self._metadata(status="closed")
        self._w.metadata("rosbag2", {"serialized_metadata": yaml.safe_dump(meta, sort_keys=False)})
        self._w.finish()
        self._f.close()
        self._write_yaml(status="closed", meta=meta)

    def _metadata(self, status: str) -> dict[str, Any]:
        start = self.first_ns or 0
        duration = (self.last_ns - start + 1) if self.count else 0
        custom = {CUSTOM_PREFIX + k: v for k, v in self.info.items()}
        custom[CUSTOM_PREFIX + "status"] = status
        return {
            "version": ROSBAG2_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": self.count,
            "topics_with_message_count": [
                {"topic_metadata": {"name": topic, "type": t["type"], "serialization_format": "cdr",
                                    "offered_qos_profiles": t["qos"], "type_description_hash": t["hash"]},
                 "message_count": t["count"]}
                for topic, t in self.topics.items()],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [self.file_name],
            "files": [{"path": self.file_name, "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration}, "message_count": self.count}],
            "custom_data": custom,
            "ros_distro": "kilted",
        }

    def _write_yaml(self, status: str, meta: dict | None = None) -> None:
        meta = meta or self._metadata(status)
        tmp = self.dir / "metadata.yaml.tmp"
        tmp.write_text(yaml.safe_dump({"rosbag2_bagfile_information": meta}, sort_keys=False))
        tmp.replace(self.dir / "metadata.yaml")


# ---------------------------------------------------------------------------------------------
# reading


class RawMessage(NamedTuple):
    topic: str
    msgtype: str
    log_time_ns: int
    publish_time_ns: int
    sequence: int
    data: bytes


@dataclass
class _Scan:
    """What a pass through the file found besides messages."""
    schemas: dict[int, Any] = field(default_factory=dict)
    channels: dict[int, Any] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    footer: bool = False       # the file was finalised (summary + footer present)
    truncated: bool = False    # the file ends inside a record or without a footer


def mcap_path(bag_dir: str | os.PathLike) -> Path:
    """The MCAP file of a recording directory (or the file itself when given a .mcap path)."""
    p = Path(bag_dir)
    if p.is_file():
        return p
    if not p.is_dir():
        raise BagError(f"no recording at {p}")
    meta = p / "metadata.yaml"
    if meta.is_file():
        try:
            info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
            names = [n for n in info.get("relative_file_paths", []) if n.endswith(".mcap")]
            if names and (p / names[0]).is_file():
                return p / names[0]
        except (yaml.YAMLError, KeyError, TypeError):
            pass
    found = sorted(p.glob("*.mcap"))
    if not found:
        raise BagError(f"no .mcap file in {p}")
    return found[0]


def _scan_records(path: Path, scan: _Scan) -> Iterator[Any]:
    """MCAP records in file order (chunks expanded), stopping cleanly at a truncated end."""
    from mcap.exceptions import EndOfFile, InvalidMagic
    from mcap.records import Channel, Footer, Metadata, Schema
    from mcap.stream_reader import StreamReader

    with open(path, "rb") as f:
        records = StreamReader(f, record_size_limit=1 << 32).records
        while True:
            try:
                rec = next(records)
            except StopIteration:
                return
            except InvalidMagic as exc:
                if f.tell() <= 8:
                    raise BagError(f"{path} is not an MCAP file") from exc
                scan.truncated = True  # footer present but end magic cut off
                return
            except (EndOfFile, struct.error, UnicodeDecodeError):
                scan.truncated = True
                return
            if isinstance(rec, Schema):
                scan.schemas[rec.id] = rec
            elif isinstance(rec, Channel):
                scan.channels[rec.id] = rec
            elif isinstance(rec, Metadata):
                scan.metadata[rec.name] = dict(rec.metadata)
            elif isinstance(rec, Footer):
                scan.footer = True
            yield rec


def read_raw(bag_dir: str | os.PathLike, topics: Iterable[str] | None = None,
             _scan: _Scan | None = None) -> Iterator[RawMessage]:
    """Serialized messages in recorded order (the recorder writes them in log-time order)."""
    from mcap.records import Message

    path = mcap_path(bag_dir)
    scan = _scan if _scan is not None else _Scan()
    wanted = None if topics is None else set(topics)
    for rec in _scan_records(path, scan):
        if isinstance(rec, Message):
            ch = scan.channels.get(rec.channel_id)
            if ch is None:
                raise BagError(f"{path}: message on unknown channel {rec.channel_id}")
            if wanted is not None and ch.topic not in wanted:
                continue
            schema = scan.schemas.get(ch.schema_id)
            yield RawMessage(ch.topic, schema.name if schema else "", rec.log_time, rec.publish_time,
                             rec.sequence, rec.data)


_STORES: dict[tuple[str, bytes], Any] = {}   # (schema name, schema text) -> rosbags typestore


class _Decoder:
    """rosbags typestores built from the ros2msg schemas found in the file.

    One store per schema (each schema carries its dependencies), cached across files by the
    schema's name and text: building a store generates and compiles code (milliseconds).
    """

    def __init__(self) -> None:
        self.stores: dict[str, Any] = {}

    @property
    def known(self) -> set[str]:
        return set(self.stores)

    def add(self, schema: Any) -> None:
        if schema.name in self.stores:
            return
        key = (schema.name, bytes(schema.data))
        store = _STORES.get(key)
        if store is None:
            from rosbags.typesys import Stores, get_types_from_msg, get_typestore

            if schema.encoding != "ros2msg":
                raise BagError(f"schema {schema.name}: encoding {schema.encoding!r} is not supported")
            store = get_typestore(Stores.EMPTY)
            store.register(get_types_from_msg(schema.data.decode(), schema.name))
            if len(_STORES) > 256:
                _STORES.clear()
            _STORES[key] = store
        self.stores[schema.name] = store

    def decode(self, data: bytes, msgtype: str) -> Any:
        return self.stores[msgtype].deserialize_cdr(data, msgtype)


def read_messages(bag_dir: str | os.PathLike, topics: Iterable[str] | None = None
                  ) -> Iterator[tuple[str, int, Any]]:
    """(topic, log_time_ns, decoded message) in recorded (log) order.

    Messages are rosbags dataclasses (attribute access like the rclpy ones; arrays as numpy).
    A recording whose recorder was killed is read up to its last complete message.
    """
    scan = _Scan()
    dec = _Decoder()
    for m in read_raw(bag_dir, topics, _scan=scan):
        if m.msgtype not in dec.known:
            for s in scan.schemas.values():
                if s.name == m.msgtype:
                    dec.add(s)
        yield m.topic, m.log_time_ns, dec.decode(m.data, m.msgtype)


@dataclass
class CommittedStates:
    """The committed state of every window, sorted by step (arrays of length N)."""
    step: np.ndarray                   # int64
    tau: np.ndarray
    q: np.ndarray                      # (N, 3): xi, alpha, delta
    qd: np.ndarray                     # (N, 3)
    v: np.ndarray
    power: np.ndarray
    f: np.ndarray                      # (N, 3)
    coupling_iterations: np.ndarray    # int64
    interface_residual: np.ndarray
    log_time_ns: np.ndarray            # receive time, int64 (not for analysis)
    truncated: bool = False            # the recording ended without being finalised

    def __len__(self) -> int:
        return int(self.step.size)


def committed_states(bag_dir: str | os.PathLike, msgtype: str = STATE_TYPE,
                     topic: str = "/aeroharvest/state") -> CommittedStates:
    """The CommittedState messages on `topic` (the full model's; the twin's is
    /aeroharvest/twin/state), as arrays sorted by step."""
    scan = _Scan()
    dec = _Decoder()
    rows = []
    for rec in _scan_records(mcap_path(bag_dir), scan):
        if type(rec).__name__ != "Message":
            continue
        ch = scan.channels.get(rec.channel_id)
        schema = scan.schemas.get(ch.schema_id) if ch is not None else None
        if schema is None or schema.name != msgtype or ch.topic != topic:
            continue
        dec.add(schema)
        m = dec.decode(rec.data, msgtype)
        rows.append((m.step, m.tau, m.q, m.qd, m.v, m.power, m.f, m.coupling_iterations,
                     m.interface_residual, rec.log_time))
    n = len(rows)
    step = np.array([r[0] for r in rows], dtype=np.int64)
    order = np.argsort(step, kind="stable")

    def col(i: int, dtype=float, width: int = 0) -> np.ndarray:
        if width:
            a = np.array([r[i] for r in rows], dtype=dtype).reshape(n, width)
        else:
            a = np.array([r[i] for r in rows], dtype=dtype)
        return a[order]

    return CommittedStates(step=step[order], tau=col(1), q=col(2, width=3), qd=col(3, width=3),
                           v=col(4), power=col(5), f=col(6, width=3),
                           coupling_iterations=col(7, np.int64), interface_residual=col(8),
                           log_time_ns=col(9, np.int64), truncated=scan.truncated or not scan.footer)


def _scan_meta(bag_dir: str | os.PathLike, messages: bool = False) -> tuple[_Scan, dict[str, int]]:
    from mcap.records import Message

    scan = _Scan()
    counts: dict[str, int] = {}
    for rec in _scan_records(mcap_path(bag_dir), scan):
        if isinstance(rec, Message):
            if not messages and METADATA_RECORD in scan.metadata:
                # the run information is written before any message: stop early
                break
            topic = scan.channels[rec.channel_id].topic
            counts[topic] = counts.get(topic, 0) + 1
    return scan, counts


def _yaml_custom(bag_dir: str | os.PathLike) -> dict[str, str]:
    p = Path(bag_dir) / "metadata.yaml"
    try:
        info = yaml.safe_load(p.read_text())["rosbag2_bagfile_information"]
        return dict(info.get("custom_data") or {})
    except (OSError, yaml.YAMLError, KeyError, TypeError):
        return {}


def run_metadata(bag_dir: str | os.PathLike) -> dict[str, Any]:
    """The run's information as stored by the recorder.

    Returns ``{"parameters": <dict from the JSON>, "version": ..., "git_commit": ..., ...}``: every
    key of the MCAP ``aeroharvest`` metadata record (falling back to metadata.yaml custom_data),
    with ``parameters`` parsed from JSON.  Works on truncated recordings.
    """
    data: dict[str, str] | None = None
    try:
        scan, _ = _scan_meta(bag_dir)
        if METADATA_RECORD in scan.metadata:
            data = dict(scan.metadata[METADATA_RECORD])
    except BagError:
        pass
    if data is None:
        data = {k[len(CUSTOM_PREFIX):]: v for k, v in _yaml_custom(bag_dir).items()
                if k.startswith(CUSTOM_PREFIX) and k != CUSTOM_PREFIX + "status"}
    if not data:
        raise BagError(f"{bag_dir}: no aeroharvest run information found")
    out: dict[str, Any] = dict(data)
    try:
        out["parameters"] = json.loads(data.get("parameters", "{}"))
    except ValueError:
        out["parameters"] = data.get("parameters")
    return out


def info(bag_dir: str | os.PathLike) -> dict[str, Any]:
    """Counts per topic, whether the file was finalised, and how the recording ended."""
    scan, counts = _scan_meta(bag_dir, messages=True)
    return {"path": str(mcap_path(bag_dir)), "finalised": scan.footer and not scan.truncated,
            "truncated": scan.truncated or not scan.footer, "message_count": sum(counts.values()),
            "topics": {ch.topic: counts.get(ch.topic, 0) for ch in scan.channels.values()},
            "types": {ch.topic: scan.schemas[ch.schema_id].name for ch in scan.channels.values()
                      if ch.schema_id in scan.schemas},
            "end": scan.metadata.get(END_RECORD), "status": _yaml_custom(bag_dir).get(CUSTOM_PREFIX + "status")}


def repair(bag_dir: str | os.PathLike, out_dir: str | os.PathLike) -> dict[str, Any]:
    """Copy a (possibly truncated) recording into a new, finalised one at ``out_dir``.

    Keeps schemas, channels (topic, type, QoS), the run information and every complete message
    with its log time, publish time and sequence.  Returns :func:`info` of the new recording.
    """
    from mcap.records import Message

    scan = _Scan()
    msgs = []
    for rec in _scan_records(mcap_path(bag_dir), scan):
        if isinstance(rec, Message):
            msgs.append(rec)
    topics = {ch.topic: scan.schemas[ch.schema_id].name for ch in scan.channels.values()}
    qos = {}
    for ch in scan.channels.values():
        text = ch.metadata.get("offered_qos_profiles", "")
        qos[ch.topic] = (yaml.safe_load(text) or []) if text else []
    w = BagWriter(out_dir, topics, qos=qos, info=scan.metadata.get(METADATA_RECORD, {}),
                  flush_every=1 << 30)
    by_id = {cid: ch.topic for cid, ch in scan.channels.items()}
    for m in msgs:
        w.write(by_id[m.channel_id], m.data, m.log_time, m.publish_time, m.sequence)
    w.close(reason="repaired", source=str(mcap_path(bag_dir)), source_truncated=str(scan.truncated or not scan.footer))
    return info(out_dir)
