"""repair: a finalised copy of a recording that was not closed (its recorder killed)."""
from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Any

import yaml

from .conventions import METADATA_RECORD, RecordingError
from .reader import Scan, info, mcap_path, recording_status, scan_messages
from .writer import BagWriter


def repair(bag_dir: str | os.PathLike, out_dir: str | os.PathLike) -> dict[str, Any]:
    """Copy a (possibly truncated) recording into a new, finalised one at ``out_dir``.

    Keeps schemas, channels (topic, type, QoS), the run information and every message of every
    complete chunk with its log time, publish time and sequence (the open chunk of a killed
    recorder is lost; a corrupt file is refused with :class:`RecordingError`, and nothing is
    written).  The copy is chunked and compressed like the recorder's.  Returns :func:`info` of
    the new recording.
    """
    path = mcap_path(bag_dir)
    scan = Scan(path)
    msgs = list(scan_messages(path, scan))   # read it all first: a corrupt file writes nothing
    missing = [ch.topic for ch in scan.channels.values() if ch.schema_id not in scan.schemas]
    if missing:
        raise RecordingError(f"{path}: channel {missing[0]} has no schema; repair needs the message type")
    topics = {ch.topic: scan.schemas[ch.schema_id].name for ch in scan.channels.values()}
    qos = {}
    for ch in scan.channels.values():
        text = ch.metadata.get("offered_qos_profiles", "")
        qos[ch.topic] = (yaml.safe_load(text) or []) if text else []
    w = BagWriter(out_dir, topics, qos=qos, info=scan.metadata.get(METADATA_RECORD, {}))
    by_id = {cid: ch.topic for cid, ch in scan.channels.items()}
    for cid, seq, log, pub, data in msgs:
        w.write(by_id[cid], data, log, pub, seq)
    w.close(reason="repaired", source=str(path), source_truncated=str(not scan.finalised))
    return info(out_dir)


def finalise(bag_dir: str | os.PathLike) -> dict[str, Any] | None:
    """Replace a recording its recorder did not close (metadata.yaml still says 'recording') by its
    repaired copy (:func:`repair`); None where it was closed.  The original goes only once the
    copy is complete; a corrupt file raises :class:`RecordingError` and stays as it is."""
    bag = Path(bag_dir)
    if recording_status(bag) != "recording":
        return None
    work = bag.with_name(f".{bag.name}.repairing")  # the copy is made under the recording's own name
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir()
    repair(bag, work / bag.name)
    os.replace(bag, work / "unclosed")
    os.replace(work / bag.name, bag)
    shutil.rmtree(work)
    return info(bag)
