"""Rewriting a recording's files: repair (a finalised copy of a recording whose recorder was killed),
finalise (the same in place) and truncate (a recording cut after a committed window, where a
resumed run continues it)."""
from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from typing import Any, Callable

import yaml

from .conventions import CUSTOM_PREFIX, METADATA_RECORD, STATE_TYPE, RecordingError
from .reader import Decoder, Scan, info, mcap_paths, recording_status, scan_messages
from .writer import BagWriter, bag_metadata, read_bag_metadata

#: keep(topic, log time, publish time) -> whether a message stays in a rewritten file
Keep = Callable[[str, int, int], bool]


def _rewrite(src: Path, out_dir: Path, index: int, keep: Keep | None = None, **end: str) -> tuple[Path, dict, dict]:
    """A finalised copy of the MCAP file src as out_dir/<out_dir name>_<index>.mcap (out_dir must not
    exist), with the messages keep() accepts (default all) and their log times, publish times and
    sequences; the open chunk of a killed recorder is lost, a corrupt file is refused with
    RecordingError and nothing is written.  Returns (the file, its metadata entry, its
    topics_with_message_count entries)."""
    scan = Scan(src)
    msgs = list(scan_messages(src, scan))   # read it all first: a corrupt file writes nothing
    missing = [ch.topic for ch in scan.channels.values() if ch.schema_id not in scan.schemas]
    if missing:
        raise RecordingError(f"{src}: channel {missing[0]} has no schema; repair needs the message type")
    topics = {ch.topic: scan.schemas[ch.schema_id].name for ch in scan.channels.values()}
    qos = {}
    for ch in scan.channels.values():
        text = ch.metadata.get("offered_qos_profiles", "")
        qos[ch.topic] = (yaml.safe_load(text) or []) if text else []
    w = BagWriter(out_dir, topics, qos=qos, info=scan.metadata.get(METADATA_RECORD, {}), file_index=index)
    by_id = {cid: ch.topic for cid, ch in scan.channels.items()}
    for cid, seq, log, pub, data in msgs:
        if keep is None or keep(by_id[cid], log, pub):
            w.write(by_id[cid], data, log, pub, seq)
    w.close(**{"reason": "repaired", "source": str(src), "source_truncated": str(not scan.finalised), **end})
    return w.path, w.entry(), w._metadata("closed")["topics_with_message_count"]


def _merge_topics(per_file: list[list[dict]]) -> list[dict]:
    totals: dict[str, dict] = {}
    for entries in per_file:
        for e in entries:
            name = e["topic_metadata"]["name"]
            if name in totals:
                totals[name]["message_count"] += e["message_count"]
            else:
                totals[name] = {**e, "message_count": e["message_count"]}
    return list(totals.values())


def _file_topics(path: Path) -> tuple[dict, list[dict]]:
    """A file's metadata entry and topics_with_message_count entries, from a scan of the file."""
    scan = Scan(path)
    counts: dict[int, int] = {}
    first = last = None
    for cid, _, log, _, _ in scan_messages(path, scan):
        counts[cid] = counts.get(cid, 0) + 1
        first = log if first is None else first
        last = log
    entry = {"path": path.name, "starting_time": {"nanoseconds_since_epoch": first or 0},
             "duration": {"nanoseconds": 0 if first is None else last - first + 1},
             "message_count": sum(counts.values())}
    topics = []
    for cid, ch in scan.channels.items():
        text = ch.metadata.get("offered_qos_profiles", "")
        schema = scan.schemas.get(ch.schema_id)
        topics.append({"topic_metadata": {"name": ch.topic, "type": schema.name if schema else "",
                                          "serialization_format": "cdr",
                                          "offered_qos_profiles": (yaml.safe_load(text) or []) if text else [],
                                          "type_description_hash": ch.metadata.get("topic_type_hash", "")},
                       "message_count": counts.get(cid, 0)})
    return entry, topics


def _write_metadata(bag: Path, entries: list[dict], topics: list[list[dict]], status: str = "closed") -> None:
    custom = {k: v for k, v in (read_bag_metadata(bag).get("custom_data") or {}).items()}
    custom[CUSTOM_PREFIX + "status"] = status
    meta = bag_metadata(entries, _merge_topics(topics), custom)
    tmp = bag / "metadata.yaml.tmp"
    tmp.write_text(yaml.safe_dump({"rosbag2_bagfile_information": meta}, sort_keys=False))
    tmp.replace(bag / "metadata.yaml")


def repair(bag_dir: str | os.PathLike, out_dir: str | os.PathLike) -> dict[str, Any]:
    """Copy a (possibly truncated) recording into a new, finalised one at ``out_dir``: every file,
    keeping schemas, channels (topic, type, QoS), the run information and every message of every
    complete chunk with its log time, publish time and sequence (the open chunk of a killed
    recorder is lost; a corrupt file is refused with :class:`RecordingError`, and nothing is
    written).  The copy is chunked and compressed like the recorder's.  Returns :func:`info` of
    the new recording."""
    out = Path(out_dir)
    if out.exists():
        raise FileExistsError(f"{out} already exists")
    paths = mcap_paths(bag_dir)
    with tempfile.TemporaryDirectory(dir=out.parent if out.parent.exists() else None) as tmp:
        entries, topics = [], []
        for k, src in enumerate(paths):
            path, entry, t = _rewrite(src, Path(tmp) / f"{k}" / out.name, k)
            entries.append(entry)
            topics.append(t)
        out.mkdir(parents=True)
        for k, e in enumerate(entries):
            os.replace(Path(tmp) / f"{k}" / out.name / e["path"], out / e["path"])
        os.replace(Path(tmp) / f"{len(paths) - 1}" / out.name / "metadata.yaml", out / "metadata.yaml")
    _write_metadata(out, entries, topics)
    return info(out)


def finalise(bag_dir: str | os.PathLike) -> dict[str, Any] | None:
    """Replace the last file of a recording its recorder did not close (metadata.yaml still says
    'recording') by its repaired copy; None where it was closed.  The original goes only once the
    copy is complete; a corrupt file raises :class:`RecordingError` and stays as it is."""
    bag = Path(bag_dir)
    if recording_status(bag) != "recording":
        return None
    paths = mcap_paths(bag)
    _replace_last(bag, paths, None)
    return info(bag)


def _replace_last(bag: Path, paths: list[Path], keep: Keep | None, **end: str) -> None:
    """Rewrite paths[-1] of the recording bag through keep, and metadata.yaml for all of paths."""
    work = bag.with_name(f".{bag.name}.rewriting")
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir()
    try:
        new, entry, topics = _rewrite(paths[-1], work / bag.name, len(paths) - 1, keep, **end)
        earlier = [_file_topics(p) for p in paths[:-1]]
        os.replace(new, paths[-1])
        _write_metadata(bag, [e for e, _ in earlier] + [entry], [t for _, t in earlier] + [topics])
    finally:
        shutil.rmtree(work, ignore_errors=True)


def truncate(bag_dir: str | os.PathLike, window: int, window_topics) -> dict[str, Any]:
    """Cut a recording after its committed window `window`, where a resumed run continues it: of the
    file that holds that window's CommittedState, the messages of the topics window_topics (those
    stamped with their window's sim time) are kept up to that state's sim time, the others (run
    information, events) up to its receive time; later files go.  The recording is finalised, so
    that a recorder can append to it (BagWriter(append=True)).  RecordingError where no file holds
    the window.  Returns :func:`info` of the cut recording with ``cut``: the window and its
    state's log and publish (sim) times in ns."""
    bag = Path(bag_dir)
    paths = mcap_paths(bag)
    window_topics = set(window_topics)
    times = (_state_times(path, window) for path in paths)
    k, found = next(((k, t) for k, t in enumerate(times) if t is not None), (None, None))
    if found is None:
        raise RecordingError(f"{bag}: no committed state of window {window} is recorded")
    log_n, pub_n = found
    for later in paths[k + 1:]:
        later.unlink()

    def keep(topic: str, log: int, pub: int) -> bool:
        return pub <= pub_n if topic in window_topics else log <= log_n

    _replace_last(bag, paths[:k + 1], keep, reason=f"cut after window {window} (a resumed run continues it)")
    return {**info(bag), "cut": {"window": window, "log_time_ns": log_n, "publish_time_ns": pub_n}}


def _state_times(path: Path, window: int) -> tuple[int, int] | None:
    """(log time, publish time) of the CommittedState of window on /aeroharvest/state in one file."""
    scan = Scan(path)
    dec = Decoder(path)
    for cid, _, log, pub, data in scan_messages(path, scan):
        ch = scan.channels[cid]
        schema = scan.schemas.get(ch.schema_id)
        if ch.topic == "/aeroharvest/state" and schema is not None and schema.name == STATE_TYPE:
            dec.add(schema)
            if dec.decode(data, STATE_TYPE).step == window:
                return log, pub
    return None
