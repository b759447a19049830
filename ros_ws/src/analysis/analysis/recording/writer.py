"""BagWriter: a rosbag2 directory (metadata.yaml version 9) with one chunked, compressed MCAP file (or a
further file of a closed one)
written through ``mcap.writer.Writer``, with the message indexes and summary (schemas, channels,
statistics, chunk and metadata indexes, summary offsets) that ``ros2 bag record -s mcap`` writes.

A chunk is closed, compressed, written with its message index and flushed to the file when it
reaches ``chunk_messages`` messages, ``chunk_sim_time`` of sim time or ``chunk_bytes`` of records,
whichever comes first (defaults in :mod:`.conventions`).  mcap's Writer closes a chunk on its own
only by size; this writer gives it a size it never reaches and closes every chunk itself through
the Writer's public ``flush()`` (which finishes the chunk in progress and flushes the stream), so
the only chunk not on disk is the one being filled: that is all a SIGKILL loses.
"""
from __future__ import annotations

import os
import struct
from pathlib import Path
from typing import Any, Mapping

import yaml

from .conventions import (
    CHUNK_BYTES,
    CHUNK_MESSAGES,
    CHUNK_SIM_TIME,
    COMPRESSION,
    CUSTOM_PREFIX,
    END_RECORD,
    METADATA_RECORD,
    ROSBAG2_RECORD,
    ROSBAG2_VERSION,
)
from .msgdefs import full_name, message_definition, starts_with_stamp, type_hash

COMPRESSIONS = ("zstd", "lz4", "none")
_CLOCK = "rosgraph_msgs/msg/Clock"
_MESSAGE_OVERHEAD = 31      # opcode, length, channel id, sequence, log time, publish time
_NEVER = 1 << 62            # mcap's own size trigger, out of reach: this writer closes the chunks


def sim_stamp_ns(data: bytes) -> int | None:
    """The Time at the start of a CDR payload (after the 4-byte encapsulation) in ns, or None."""
    if len(data) < 12:
        return None
    fmt = "<iI" if data[1] & 1 else ">iI"
    sec, nsec = struct.unpack_from(fmt, data, 4)
    return max(0, sec * 1_000_000_000 + nsec)


def read_bag_metadata(bag_dir: str | os.PathLike) -> dict[str, Any]:
    """metadata.yaml's rosbag2_bagfile_information (ValueError where there is none that parses)."""
    try:
        meta = yaml.safe_load((Path(bag_dir) / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    except (OSError, yaml.YAMLError, KeyError, TypeError) as exc:
        raise ValueError(f"{bag_dir}: no readable metadata.yaml ({type(exc).__name__})") from None
    if not isinstance(meta, dict):
        raise ValueError(f"{bag_dir}: metadata.yaml holds no bag information")
    return meta


def bag_metadata(files: list[dict], topics: list[dict], custom: Mapping[str, str]) -> dict[str, Any]:
    """rosbag2's metadata of a recording: files, its per-file entries (path, starting_time, duration,
    message_count) in recorded order; topics, its topics_with_message_count entries (totals)."""
    start = min((f["starting_time"]["nanoseconds_since_epoch"] for f in files if f["message_count"]), default=0)
    end = max((f["starting_time"]["nanoseconds_since_epoch"] + f["duration"]["nanoseconds"] for f in files
               if f["message_count"]), default=start)
    return {
        "version": ROSBAG2_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": end - start},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": sum(f["message_count"] for f in files),
        "topics_with_message_count": topics,
        "compression_format": "",   # rosbag2's file/message compression; MCAP compresses its chunks
        "compression_mode": "",
        "relative_file_paths": [f["path"] for f in files],
        "files": files,
        "custom_data": dict(custom),
        "ros_distro": "kilted",
    }


class BagWriter:
    """Writes a rosbag2 directory (version 9) with one chunked MCAP file, or with append=True a
    further file of a closed one (a resumed run's: DIR_1.mcap, DIR_2.mcap, ...; metadata.yaml then
    lists every file, with the totals of all).

    ``topics`` maps topic -> message type; ``qos`` maps topic -> list of QoS dicts (see
    :func:`~.msgdefs.qos_dict`); ``info`` is the run's information (str values) stored in the MCAP
    metadata record ``aeroharvest`` (written first, before any chunk, so it survives a crash) and in
    metadata.yaml custom_data.  ``compression``: 'zstd', 'lz4' or 'none'.  Chunk bounds: see the
    module.  Messages are written in call order; log times are made non-decreasing; the publish
    time defaults to the message's own sim-time stamp (``header.stamp``, a Clock's value, else the
    last Clock value).
    """

    def __init__(self, bag_dir: str | os.PathLike, topics: Mapping[str, str], *,
                 qos: Mapping[str, list[dict]] | None = None, info: Mapping[str, str] | None = None,
                 compression: str = COMPRESSION, chunk_messages: int = CHUNK_MESSAGES,
                 chunk_sim_time: float = CHUNK_SIM_TIME, chunk_bytes: int = CHUNK_BYTES,
                 library: str = "aeroharvest", append: bool = False, file_index: int = 0) -> None:
        from mcap.writer import CompressionType, IndexType, Writer

        if compression not in COMPRESSIONS:
            raise ValueError(f"compression must be one of {', '.join(COMPRESSIONS)}, got {compression!r}")
        if int(chunk_messages) < 1 or int(chunk_bytes) < 1 or not float(chunk_sim_time) > 0.0:
            raise ValueError(f"chunk bounds must be positive, got {chunk_messages} messages, "
                             f"{chunk_sim_time} sim time, {chunk_bytes} bytes")
        self.dir = Path(bag_dir)
        self.prior_files: list[dict] = []  # the entries of the files before this one (append)
        self.prior_topics: dict[str, int] = {}
        if append:
            meta = read_bag_metadata(self.dir)
            if meta.get("custom_data", {}).get(CUSTOM_PREFIX + "status") != "closed":
                raise ValueError(f"{self.dir}: a recording continues only once it is closed (or finalised)")
            self.prior_files = list(meta.get("files") or [])
            self.prior_topics = {t["topic_metadata"]["name"]: int(t["message_count"])
                                 for t in meta.get("topics_with_message_count") or []}
            file_index = len(self.prior_files)
        elif self.dir.exists():
            raise FileExistsError(f"{self.dir} already exists")
        else:
            self.dir.mkdir(parents=True)
        self.file_name = f"{self.dir.name}_{file_index}.mcap"
        self.path = self.dir / self.file_name
        self.info = {str(k): str(v) for k, v in (info or {}).items()}
        self.compression = compression
        self.chunk_messages = int(chunk_messages)
        self.chunk_sim_ns = int(round(float(chunk_sim_time) * 1e9))
        self.chunk_bytes = int(chunk_bytes)
        self._f = open(self.path, "wb")
        kind = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}[compression]
        self._w = Writer(self._f, chunk_size=_NEVER, compression=kind, index_types=IndexType.ALL,
                         repeat_channels=True, repeat_schemas=True, use_chunking=True, use_statistics=True,
                         use_summary_offsets=True, enable_crcs=True)
        self._w.start(profile="ros2", library=library)
        self._w.add_metadata(METADATA_RECORD, dict(self.info))
        self.topics: dict[str, dict[str, Any]] = {}
        schema_ids: dict[str, int] = {}
        for topic, msgtype in topics.items():
            msgtype = full_name(msgtype)
            text, chain = message_definition(msgtype)
            rihs = type_hash(msgtype)
            if msgtype not in schema_ids:   # schemas and channels go into the first chunk
                schema_ids[msgtype] = self._w.register_schema(msgtype, "ros2msg", text.encode())
            profiles = list((qos or {}).get(topic, []))
            meta = {"offered_qos_profiles": yaml.safe_dump(profiles, sort_keys=False).strip() if profiles else ""}
            if rihs:
                meta["topic_type_hash"] = rihs
            cid = self._w.register_channel(topic, "cdr", schema_ids[msgtype], meta)
            self.topics[topic] = {"type": msgtype, "channel": cid, "count": 0, "qos": profiles,
                                  "hash": rihs, "stamped": starts_with_stamp(msgtype, chain)}
        self.count = 0
        self.chunks = 0              # complete chunks written and flushed
        self._open = 0               # messages in the chunk being filled
        self._open_bytes = 0
        self._open_sim = (0, 0)      # (lowest, highest) publish time in it
        self.first_ns: int | None = None
        self.last_ns = 0
        self.last_sim_ns = 0
        self.closed = False
        self._write_yaml(status="recording")
        self._w.flush()  # magic, header and the run information are on disk before any message

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None,
              sequence: int | None = None) -> None:
        """Write one serialized message (into the open chunk; see the module for when it closes)."""
        t = self.topics[topic]
        log_time_ns = max(int(log_time_ns), self.last_ns)
        if publish_time_ns is None:
            stamp = sim_stamp_ns(data) if t["stamped"] else None
            publish_time_ns = self.last_sim_ns if stamp is None else stamp
        if t["type"] == _CLOCK:
            self.last_sim_ns = publish_time_ns  # the clock value, for messages without a stamp
        t["count"] += 1
        self._w.add_message(t["channel"], log_time_ns, data, publish_time_ns,
                            t["count"] if sequence is None else sequence)
        self.count += 1
        if self.first_ns is None:
            self.first_ns = log_time_ns
        self.last_ns = log_time_ns
        if self._open:
            lo, hi = self._open_sim
            self._open_sim = (min(lo, publish_time_ns), max(hi, publish_time_ns))
        else:
            self._open_sim = (publish_time_ns, publish_time_ns)
        self._open += 1
        self._open_bytes += _MESSAGE_OVERHEAD + len(data)
        if (self._open >= self.chunk_messages or self._open_bytes >= self.chunk_bytes
                or self._open_sim[1] - self._open_sim[0] >= self.chunk_sim_ns):
            self.flush()

    def flush(self) -> None:
        """Close the open chunk (if it holds messages) and flush the file."""
        self._w.flush()
        if self._open:
            self.chunks += 1
            self._open = self._open_bytes = 0

    def close(self, **end: str) -> None:
        """Close the last chunk, write the end and rosbag2 metadata records, the summary and footer,
        and the final metadata.yaml."""
        if self.closed:
            return
        self.closed = True
        self.flush()
        self._w.add_metadata(END_RECORD, {k: str(v) for k, v in end.items()})
        meta = self._metadata(status="closed")
        self._w.add_metadata(ROSBAG2_RECORD, {"serialized_metadata": yaml.safe_dump(meta, sort_keys=False)})
        self._w.finish()
        self._f.close()
        self._write_yaml(status="closed", meta=meta)

    def entry(self) -> dict[str, Any]:
        """This file's entry in metadata.yaml's files."""
        start = self.first_ns or 0
        return {"path": self.file_name, "starting_time": {"nanoseconds_since_epoch": start},
                "duration": {"nanoseconds": (self.last_ns - start + 1) if self.count else 0},
                "message_count": self.count}

    def _metadata(self, status: str) -> dict[str, Any]:
        custom = {CUSTOM_PREFIX + k: v for k, v in self.info.items()}
        custom[CUSTOM_PREFIX + "status"] = status
        topics = [{"topic_metadata": {"name": topic, "type": t["type"], "serialization_format": "cdr",
                                      "offered_qos_profiles": t["qos"], "type_description_hash": t["hash"]},
                   "message_count": t["count"] + self.prior_topics.get(topic, 0)}
                  for topic, t in self.topics.items()]
        return bag_metadata([*self.prior_files, self.entry()], topics, custom)

    def _write_yaml(self, status: str, meta: dict | None = None) -> None:
        meta = meta or self._metadata(status)
        tmp = self.dir / "metadata.yaml.tmp"
        tmp.write_text(yaml.safe_dump({"rosbag2_bagfile_information": meta}, sort_keys=False))
        tmp.replace(self.dir / "metadata.yaml")
