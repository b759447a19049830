"""THE PRE-CHANGE WRITER, kept only as the baseline of benchmarks/recording.py.

This is analysis/bag.py's writer as it was at commit 5c58522, before recordings were written
through mcap's Writer: one unchunked, uncompressed MCAP file, messages packed by hand and the
file flushed after every ``flush_every`` messages (the recorder used 1).  Nothing in the project
writes with it; the benchmark feeds it the same message stream as the current writer
(analysis.recording.BagWriter).  Only the message-definition helpers come from the current
package (they are the same functions, moved to analysis/recording/msgdefs.py); the metadata.yaml
writing is the current writer's (unchanged).
"""
from __future__ import annotations

import os
import struct
from pathlib import Path
from typing import Any, Mapping

import yaml

from analysis.recording.conventions import END_RECORD, METADATA_RECORD
from analysis.recording.msgdefs import full_name as _full_name
from analysis.recording.msgdefs import message_definition, starts_with_stamp
from analysis.recording.msgdefs import type_hash as _type_hash
from analysis.recording.writer import BagWriter as _Current
from analysis.recording.writer import sim_stamp_ns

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


class BaselineBagWriter:
    """The pre-change BagWriter (commit 5c58522): a rosbag2 directory with one unchunked MCAP file."""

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
            self.topics[topic] = {"type": msgtype, "channel": cid, "count": 0, "qos": profiles,
                                  "hash": rihs, "stamped": starts_with_stamp(msgtype, chain)}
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
        t = self.topics[topic]
        log_time_ns = max(int(log_time_ns), self.last_ns)
        if publish_time_ns is None:
            stamp = sim_stamp_ns(data) if t["stamped"] else None
            publish_time_ns = self.last_sim_ns if stamp is None else stamp
        if t["type"] == "rosgraph_msgs/msg/Clock":
            self.last_sim_ns = publish_time_ns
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
        if self.closed:
            return
        self.closed = True
        self._w.metadata(END_RECORD, {k: str(v) for k, v in end.items()})
        meta = self._metadata(status="closed")
        self._w.metadata("rosbag2", {"serialized_metadata": yaml.safe_dump(meta, sort_keys=False)})
        self._w.finish()
        self._f.close()
        self._write_yaml(status="closed", meta=meta)

    # metadata.yaml: the same as the current writer's
    _metadata = _Current._metadata
    _write_yaml = _Current._write_yaml
