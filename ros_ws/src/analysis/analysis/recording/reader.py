"""Reading a recording without ROS: the crash-tolerant record scan, the serialized messages,
decoding through rosbags typestores, info() and the run's information."""
from __future__ import annotations

import json
import os
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Iterator, NamedTuple

import yaml

from .conventions import CUSTOM_PREFIX, END_RECORD, METADATA_RECORD, BagError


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

