"""The committed state of every window of a recording, as numpy arrays."""
from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from .conventions import STATE_TYPE
from .reader import Decoder, bag_messages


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
    truncated: bool = False            # the recording was not finalised (read up to its last complete chunk)

    def __len__(self) -> int:
        return int(self.step.size)


def committed_states(bag_dir: str | os.PathLike, msgtype: str = STATE_TYPE,
                     topic: str = "/aeroharvest/state") -> CommittedStates:
    """The CommittedState messages on `topic` (the full model's; the twin's is
    /aeroharvest/twin/state), as arrays sorted by step."""
    scans: list = []
    decoders: dict = {}
    rows = []
    for scan, cid, _, log, _, data in bag_messages(bag_dir, scans):
        ch = scan.channels[cid]
        if ch.topic != topic:
            continue
        schema = scan.schemas.get(ch.schema_id)
        if schema is None or schema.name != msgtype:
            continue
        dec = decoders.setdefault(scan.path, Decoder(scan.path))
        dec.add(schema)
        m = dec.decode(data, msgtype)
        rows.append((m.step, m.tau, m.q, m.qd, m.v, m.power, m.f, m.coupling_iterations,
                     m.interface_residual, log))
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
                           log_time_ns=col(9, np.int64), truncated=not all(s.finalised for s in scans))
