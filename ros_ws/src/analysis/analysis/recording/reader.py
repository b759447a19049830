"""Reading a recording without ROS: a record scan of each MCAP file that tolerates a cut end,
the serialized messages of every file in order (bag_messages), decoding through rosbags
typestores, info() and the run's information.

The scan reads the data section record by record and expands each chunk (decompressed, its size
and CRC checked).  Where it stops:

* the file ends inside a record (a killed recorder, a copy cut short): it stops cleanly after the
  last complete record, so after the last complete chunk; info() says ``truncated`` (not
  finalised).  This is not an error.
* the file is not MCAP, ends inside its header, or holds a record that is complete but wrong (a
  chunk that fails its CRC or does not decompress, a record that does not parse, an unknown
  opcode, a chunk whose length disagrees with its contents, a record running past the data
  section of a finalised file, a summary that fails its CRC): :class:`RecordingError`, one line
  naming the file.  A corrupt chunk is refused wherever it is, also in the middle of the file:
  a crash only cuts a file, so a bad chunk means bytes changed on disk, and stopping before it
  would present a shorter run as the whole recording.

Files of the earlier writer (unchunked: messages at the top level) read the same way.
"""
from __future__ import annotations

import io
import json
import os
import re
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Iterator, NamedTuple

import yaml

from .conventions import CUSTOM_PREFIX, END_RECORD, METADATA_RECORD, RecordingError

MAGIC = b"\x89MCAP0\r\n"
_OP_HEADER, _OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 1, 2, 3, 4, 5, 6
_OP_METADATA, _OP_DATA_END = 0x0C, 0x0F
_SKIPPED = {0x07, 0x08, 0x09, 0x0A, 0x0B, 0x0D, 0x0E}   # indexes, attachments, statistics, offsets
_HEAD = struct.Struct("<BQ")
_MSG = struct.Struct("<HIQQ")
_CHUNK_HEAD = struct.Struct("<QQQII")                    # start, end, uncompressed size, crc, len(compression)
_FOOTER_SIZE = 9 + 20                                    # opcode, length, summary start, offsets start, crc


class RawMessage(NamedTuple):
    topic: str
    msgtype: str
    log_time_ns: int
    publish_time_ns: int
    sequence: int
    data: bytes


@dataclass
class Scan:
    """What a pass through the file found besides messages."""
    path: Path
    schemas: dict[int, Any] = field(default_factory=dict)
    channels: dict[int, Any] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    finalised: bool = False    # summary and footer present (and the summary passes its CRC)
    chunks: int = 0            # complete chunks read
    compression: set[str] = field(default_factory=set)

    def corrupt(self, offset: int, what: str) -> RecordingError:
        return RecordingError(f"{self.path}: corrupt MCAP file at byte {offset}: {what}")


def mcap_paths(bag_dir: str | os.PathLike) -> list[Path]:
    """The MCAP files of a recording directory in recorded order (metadata.yaml's, else by their
    index: a resumed run's recording continues in DIR_1.mcap, DIR_2.mcap, ...), or [the file]."""
    p = Path(bag_dir)
    if p.is_file():
        return [p]
    if not p.is_dir():
        raise RecordingError(f"no recording at {p}")
    meta = p / "metadata.yaml"
    if meta.is_file():
        try:
            info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
            names = [n for n in info.get("relative_file_paths", []) if n.endswith(".mcap")]
            if names and all((p / n).is_file() for n in names):
                return [p / n for n in names]
        except (yaml.YAMLError, KeyError, TypeError, AttributeError):
            pass
    found = sorted(p.glob("*.mcap"), key=lambda f: (int(m.group(1)) if (m := _INDEX.search(f.name)) else -1, f.name))
    if not found:
        raise RecordingError(f"no .mcap file in {p}")
    return found


_INDEX = re.compile(r"_(\d+)\.mcap$")


def mcap_path(bag_dir: str | os.PathLike) -> Path:
    """The first MCAP file of a recording directory (or the file itself when given a .mcap path)."""
    return mcap_paths(bag_dir)[0]


def _parse(scan: Scan, offset: int, kind: type, body: bytes):
    """An mcap record class's read() on a complete record body; a failure is corruption."""
    from mcap.data_stream import ReadDataStream
    from mcap.exceptions import McapError

    try:
        return kind.read(ReadDataStream(io.BytesIO(body)))
    except (McapError, struct.error, UnicodeDecodeError, ValueError) as exc:
        raise scan.corrupt(offset, f"{kind.__name__} record does not parse ({type(exc).__name__})") from None


def _footer(scan: Scan, f, size: int) -> int:
    """The end of the data section: the summary start of a valid footer, else the file size."""
    if size < 8 + _FOOTER_SIZE + 8:
        return size
    f.seek(size - 8 - _FOOTER_SIZE)
    tail = f.read(_FOOTER_SIZE + 8)
    if tail[-8:] != MAGIC:
        return size
    op, length, summary_start, offsets_start, crc = struct.unpack_from("<BQQQI", tail)
    footer_at = size - 8 - _FOOTER_SIZE
    if op != _OP_FOOTER or length != 20 or not 8 <= (summary_start or 8) <= footer_at:
        return size
    start = summary_start or footer_at
    if crc:
        f.seek(start)
        summary = f.read(footer_at - start)
        got = zlib.crc32(struct.pack("<BQQQ", _OP_FOOTER, 20, summary_start, offsets_start),
                         zlib.crc32(summary))
        if got != crc:
            raise scan.corrupt(start, "the summary fails its CRC")
    scan.finalised = True
    return start


def _chunk_records(scan: Scan, offset: int, body: bytes) -> bytes:
    """The decompressed, checked records of a complete Chunk record."""
    try:
        _, _, usize, crc, clen = _CHUNK_HEAD.unpack_from(body)
        compression = body[32:32 + clen].decode()
        (rlen,) = struct.unpack_from("<Q", body, 32 + clen)
    except (struct.error, UnicodeDecodeError):
        raise scan.corrupt(offset, "chunk header does not parse") from None
    if 40 + clen + rlen != len(body):
        raise scan.corrupt(offset, "chunk length disagrees with its contents")
    payload = body[40 + clen:]
    try:
        if compression == "zstd":
            import zstandard

            data = zstandard.ZstdDecompressor().decompress(payload, max_output_size=usize)
        elif compression == "lz4":
            import lz4.frame

            data = lz4.frame.decompress(payload)
        elif compression == "":
            data = payload
        else:
            raise scan.corrupt(offset, f"unknown chunk compression {compression[:20]!r}")
    except RecordingError:
        raise
    except Exception as exc:  # noqa: BLE001 - zstandard.ZstdError, lz4's RuntimeError, MemoryError ...
        raise scan.corrupt(offset, f"chunk does not decompress ({compression}: {type(exc).__name__})") from None
    if len(data) != usize:
        raise scan.corrupt(offset, f"chunk decompresses to {len(data)} bytes, not {usize}")
    if crc and zlib.crc32(data) != crc:
        raise scan.corrupt(offset, "chunk fails its CRC")
    scan.compression.add(compression or "none")
    return data


def _record(scan: Scan, offset: int, op: int, body: bytes) -> tuple | None:
    """A message, schema, channel or metadata record (at the top level or inside a chunk): the
    message as (channel id, sequence, log time, publish time, payload); the others fill scan."""
    from mcap.records import Channel, Metadata, Schema

    if op == _OP_MESSAGE:
        if len(body) < 22:
            raise scan.corrupt(offset, "message record too short")
        cid, seq, log, pub = _MSG.unpack_from(body)
        if cid not in scan.channels:
            raise scan.corrupt(offset, f"message on unknown channel {cid}")
        return cid, seq, log, pub, body[22:]
    if op == _OP_SCHEMA:
        s = _parse(scan, offset, Schema, body)
        scan.schemas[s.id] = s
    elif op == _OP_CHANNEL:
        c = _parse(scan, offset, Channel, body)
        scan.channels[c.id] = c
    elif op == _OP_METADATA:
        m = _parse(scan, offset, Metadata, body)
        scan.metadata[m.name] = dict(m.metadata)
    return None


def _inner(scan: Scan, offset: int, data: bytes) -> list[tuple]:
    """The messages of a chunk's records, every record checked before any message is handed out."""
    p, n = 0, len(data)
    found = []
    while p < n:
        if p + 9 > n:
            raise scan.corrupt(offset, "chunk records end inside a record")
        op, length = _HEAD.unpack_from(data, p)
        end = p + 9 + length
        if end > n:
            raise scan.corrupt(offset, "chunk records end inside a record")
        msg = _record(scan, offset, op, data[p + 9:end])
        if msg is not None:
            found.append(msg)
        p = end
    return found


def scan_messages(path: Path, scan: Scan) -> Iterator[tuple]:
    """(channel id, sequence, log time, publish time, payload) of every complete message in file
    order; fills ``scan`` as it goes (schemas, channels, metadata, chunks; whether finalised)."""
    from mcap.records import Header

    try:
        f = open(path, "rb")
    except OSError as exc:
        raise RecordingError(f"cannot open {path}: {exc.strerror or exc}") from None
    with f:
        size = os.fstat(f.fileno()).st_size
        head = f.read(8)
        if head != MAGIC:
            if len(head) < 8 and MAGIC.startswith(head):
                raise RecordingError(f"{path}: truncated inside its MCAP header ({size} bytes)")
            raise RecordingError(f"{path} is not an MCAP file")
        limit = _footer(scan, f, size)
        if scan.finalised:
            _summary(scan, f, limit, size - 8 - _FOOTER_SIZE)
        f.seek(8)
        hdr = f.read(9)
        if len(hdr) == 9:
            op, length = _HEAD.unpack(hdr)
            if op != _OP_HEADER:
                raise scan.corrupt(8, "the first record is not a header")
            body = f.read(length) if 17 + length <= limit else b""
        if len(hdr) < 9 or 17 + length > limit:
            raise RecordingError(f"{path}: truncated inside its MCAP header ({size} bytes)")
        _parse(scan, 8, Header, body)
        pos = 17 + length
        while True:
            hdr = f.read(9) if pos + 9 <= limit else b""
            if len(hdr) < 9:
                if scan.finalised:
                    raise scan.corrupt(pos, "the data section ends without a data end record")
                return  # cut between records
            op, length = _HEAD.unpack(hdr)
            end = pos + 9 + length
            if end > limit:
                if scan.finalised:
                    raise scan.corrupt(pos, "a record runs past the data section")
                if op == _OP_CHUNK:  # a cut chunk: its header must agree with its length
                    head = f.read(64)
                    if len(head) >= 32:
                        clen = struct.unpack_from("<I", head, 28)[0]
                        records = struct.unpack_from("<Q", head, 32 + clen)[0] if len(head) >= 40 + clen else None
                        if records is not None and 40 + clen + records != length:
                            raise scan.corrupt(pos, "chunk length disagrees with its contents")
                return  # cut inside a record: everything before it is read
            if op == _OP_DATA_END or op == _OP_FOOTER:
                return  # (a file cut inside its summary has every message)
            if op in _SKIPPED or op >= 0x80:   # indexes, statistics ...; 0x80-0xff: private records
                f.seek(end)
                pos = end
                continue
            body = f.read(length)
            if op == _OP_CHUNK:
                yield from _inner(scan, pos, _chunk_records(scan, pos, body))
                scan.chunks += 1
            elif op in (_OP_MESSAGE, _OP_SCHEMA, _OP_CHANNEL, _OP_METADATA):
                msg = _record(scan, pos, op, body)
                if msg is not None:
                    yield msg
            else:
                raise scan.corrupt(pos, f"unknown record opcode 0x{op:02x}")
            pos = end


def _summary(scan: Scan, f, start: int, end: int) -> None:
    """Schemas and channels repeated in the summary of a finalised file (those of a recording
    without messages are only there)."""
    from mcap.records import Channel, Schema

    f.seek(start)
    data = f.read(end - start)
    p = 0
    while p + 9 <= len(data):
        op, length = _HEAD.unpack_from(data, p)
        if p + 9 + length > len(data):
            raise scan.corrupt(start + p, "a summary record runs past the footer")
        if op == _OP_SCHEMA:
            s = _parse(scan, start + p, Schema, data[p + 9:p + 9 + length])
            scan.schemas.setdefault(s.id, s)
        elif op == _OP_CHANNEL:
            c = _parse(scan, start + p, Channel, data[p + 9:p + 9 + length])
            scan.channels.setdefault(c.id, c)
        p += 9 + length


def bag_messages(bag_dir: str | os.PathLike, scans: list[Scan] | None = None) -> Iterator[tuple]:
    """(scan, channel id, sequence, log time, publish time, payload) of every complete message of
    every file of the recording, in recorded order; scans (if given) receives each file's Scan."""
    for path in mcap_paths(bag_dir):
        scan = Scan(path)
        if scans is not None:
            scans.append(scan)
        for msg in scan_messages(path, scan):
            yield (scan, *msg)


def read_raw(bag_dir: str | os.PathLike, topics: Iterable[str] | None = None) -> Iterator[RawMessage]:
    """Serialized messages in recorded order (the recorder writes them in log-time order), up to
    the last complete chunk of a recording that was not closed."""
    wanted = None if topics is None else set(topics)
    for scan, cid, seq, log, pub, data in bag_messages(bag_dir):
        ch = scan.channels[cid]
        if wanted is not None and ch.topic not in wanted:
            continue
        schema = scan.schemas.get(ch.schema_id)
        yield RawMessage(ch.topic, schema.name if schema else "", log, pub, seq, data)


_STORES: dict[tuple[str, bytes], Any] = {}   # (schema name, schema text) -> rosbags typestore


class Decoder:
    """rosbags typestores built from the ros2msg schemas found in the file.

    One store per schema (each schema carries its dependencies), cached across files by the
    schema's name and text: building a store generates and compiles code (milliseconds).
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self.stores: dict[str, Any] = {}

    def add(self, schema: Any) -> None:
        if schema.name in self.stores:
            return
        key = (schema.name, bytes(schema.data))
        store = _STORES.get(key)
        if store is None:
            from rosbags.typesys import Stores, get_types_from_msg, get_typestore

            if schema.encoding != "ros2msg":
                raise RecordingError(f"{self.path}: schema {schema.name}: encoding {schema.encoding!r} "
                                     "is not supported")
            try:
                store = get_typestore(Stores.EMPTY)
                store.register(get_types_from_msg(schema.data.decode(), schema.name))
            except Exception as exc:  # noqa: BLE001 - rosbags' parse errors have no common base
                raise RecordingError(f"{self.path}: schema {schema.name} does not parse "
                                     f"({type(exc).__name__})") from None
            if len(_STORES) > 256:
                _STORES.clear()
            _STORES[key] = store
        self.stores[schema.name] = store

    def decode(self, data: bytes, msgtype: str) -> Any:
        try:
            return self.stores[msgtype].deserialize_cdr(data, msgtype)
        except Exception as exc:  # noqa: BLE001 - a payload that does not match its schema
            raise RecordingError(f"{self.path}: a {msgtype} message does not decode "
                                 f"({type(exc).__name__})") from None


def read_messages(bag_dir: str | os.PathLike, topics: Iterable[str] | None = None
                  ) -> Iterator[tuple[str, int, Any]]:
    """(topic, log_time_ns, decoded message) in recorded (log) order.

    Messages are rosbags dataclasses (attribute access like the rclpy ones; arrays as numpy).
    A recording whose recorder was killed is read up to its last complete chunk.
    """
    wanted = None if topics is None else set(topics)
    decoders: dict[Path, Decoder] = {}
    for scan, cid, _, log, _, data in bag_messages(bag_dir):
        ch = scan.channels[cid]
        if wanted is not None and ch.topic not in wanted:
            continue
        schema = scan.schemas[ch.schema_id]
        dec = decoders.setdefault(scan.path, Decoder(scan.path))
        dec.add(schema)
        yield ch.topic, log, dec.decode(data, schema.name)


def scan_counts(bag_dir: str | os.PathLike) -> tuple[list[Scan], dict[str, int]]:
    """Every file scanned (so a corrupt chunk anywhere is found): (each file's scan, messages per topic)."""
    scans: list[Scan] = []
    counts: dict[str, int] = {}
    for scan, cid, *_ in bag_messages(bag_dir, scans):
        topic = scan.channels[cid].topic
        counts[topic] = counts.get(topic, 0) + 1
    return scans, counts


def _yaml_custom(bag_dir: str | os.PathLike) -> dict[str, str]:
    p = Path(bag_dir) / "metadata.yaml"
    try:
        info = yaml.safe_load(p.read_text())["rosbag2_bagfile_information"]
        return dict(info.get("custom_data") or {})
    except (OSError, yaml.YAMLError, KeyError, TypeError, AttributeError, ValueError):
        return {}


def recording_status(bag_dir: str | os.PathLike) -> str | None:
    """What metadata.yaml says of the recording: 'recording' (its recorder has not closed it),
    'closed', or None (no metadata.yaml)."""
    return _yaml_custom(bag_dir).get(CUSTOM_PREFIX + "status")


def run_metadata(bag_dir: str | os.PathLike) -> dict[str, Any]:
    """The run's information as stored by the recorder.

    Returns ``{"parameters": <dict from the JSON>, "version": ..., "git_commit": ..., ...}``: every
    key of the MCAP ``aeroharvest`` metadata record (falling back to metadata.yaml custom_data when
    the file lacks it), with ``parameters`` parsed from JSON.  Works on truncated recordings.
    """
    scans, _ = scan_counts(bag_dir)
    data = next((s.metadata[METADATA_RECORD] for s in reversed(scans) if METADATA_RECORD in s.metadata), None)
    scan = scans[-1]
    if data is None:
        data = {k[len(CUSTOM_PREFIX):]: v for k, v in _yaml_custom(bag_dir).items()
                if k.startswith(CUSTOM_PREFIX) and k != CUSTOM_PREFIX + "status"}
    if not data:
        raise RecordingError(f"{scan.path}: no aeroharvest run information found")
    out: dict[str, Any] = dict(data)
    try:
        out["parameters"] = json.loads(data.get("parameters", "{}"))
    except ValueError:
        out["parameters"] = data.get("parameters")
    return out


def info(bag_dir: str | os.PathLike) -> dict[str, Any]:
    """Counts per topic, whether every file was finalised, the complete chunks and compression, and
    how the recording ended (its last file's end; None: the recorder did not close it)."""
    scans, counts = scan_counts(bag_dir)
    channels = {ch.topic: (ch, s) for s in scans for ch in s.channels.values()}
    finalised = all(s.finalised for s in scans)
    return {"path": str(scans[0].path), "files": [str(s.path) for s in scans],
            "finalised": finalised, "truncated": not finalised,
            "message_count": sum(counts.values()), "chunks": sum(s.chunks for s in scans),
            "compression": sorted(set().union(*(s.compression for s in scans))),
            "topics": {t: counts.get(t, 0) for t in channels},
            "types": {t: s.schemas[ch.schema_id].name for t, (ch, s) in channels.items() if ch.schema_id in s.schemas},
            "end": scans[-1].metadata.get(END_RECORD), "status": recording_status(bag_dir)}
