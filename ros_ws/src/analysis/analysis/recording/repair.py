"""repair: a finalised copy of a recording that was not closed (its recorder killed)."""
from __future__ import annotations

import os
from typing import Any

import yaml

from .conventions import METADATA_RECORD
from .reader import _Scan, _scan_records, info, mcap_path
from .writer import BagWriter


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
