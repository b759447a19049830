"""The nodes' checkpoints in the run folder, and the window a run resumes from (no ROS here).

structure_node and flow_node each write DIR/checkpoints/NODE/window_NNNNNNNN.npz every
`checkpoint_every` windows and at the last window of the run (aero_struct.checkpoint.write_npz:
atomic), keeping those of the last KEEP_WINDOWS windows (at least two).  A checkpoint of window N
holds what the node needs to take window N + 1 exactly as the run that was not interrupted would:
structure_node its partition after committing N, its accelerator's memory and the shift the next
window's first motion carries; flow_node its partition after window N's trials, before the last is
committed (the next first motion commits it; cosim.FlowPartition.checkpoint).  Each file carries
the node's identity, a hash of the parameters that define its arithmetic (not t_end, timeouts or
checkpoint settings), so that a checkpoint is never taken for another case's.  A run resumes from
the newest window that every node has a checkpoint of and that its recording holds (resume_window).
"""
from __future__ import annotations

import hashlib
import json
import re
from dataclasses import asdict
from pathlib import Path

import numpy as np

from ..checkpoint import read_npz, write_npz
from ..checks import InputError

CHECKPOINT_DIR = "checkpoints"
SCHEMA = "aeroharvest-cosim-checkpoint-v1"
#: How far back (windows) a node keeps its checkpoints: as far as a recording may end behind the
#: structure, so that a checkpoint the recording holds is always left.  The recorder may fall 1000
#: windows behind (structure_node.RECORDER_LAG) and a killed one loses its open chunk (at most 2500
#: messages, 500 windows at 5 a window); at the default of every 100 windows that is 16 checkpoints.
KEEP_WINDOWS = 1500
#: Parameters that leave a node's arithmetic as it is: a resumed run may change them.
RESUMABLE = ("t_end", "resume_window", "checkpoint_every", "peer_timeout", "startup_timeout", "wait_ready",
             "wait_done", "progress_every")
_FILE = re.compile(r"^window_(\d{8})\.npz$")


def identity(cfg) -> str:
    """sha256 (32 hex) of a node configuration's fields outside RESUMABLE."""
    d = {k: v for k, v in asdict(cfg).items() if k not in RESUMABLE}
    return hashlib.sha256(json.dumps(d, sort_keys=True, default=str).encode()).hexdigest()[:32]


def folder(run_dir: str | Path, node: str) -> Path:
    return Path(run_dir) / CHECKPOINT_DIR / node


def windows(run_dir: str | Path, node: str) -> list[int]:
    """The windows node has a checkpoint of, ascending."""
    d = folder(run_dir, node)
    if not d.is_dir():
        return []
    return sorted(int(m.group(1)) for p in d.iterdir() if (m := _FILE.match(p.name)))


def resume_window(run_dir: str | Path, nodes, at_most: int) -> int | None:
    """The newest window <= at_most that every node has a checkpoint of, or None."""
    common = set.intersection(*(set(windows(run_dir, n)) for n in nodes))
    found = [w for w in common if w <= at_most]
    return max(found) if found else None


class Checkpoints:
    """One node's checkpoints: write() every `every` windows (0: only where asked), read() on resume.
    Without a run folder (a node started alone) nothing is written and a resume is refused."""

    def __init__(self, run_dir: str | Path | None, node: str, cfg, every: int):
        self.dir = None if run_dir is None else folder(run_dir, node)
        self.node, self.every, self.identity = node, int(every), identity(cfg)

    def due(self, window: int) -> bool:
        return self.dir is not None and self.every > 0 and window % self.every == 0

    def write(self, window: int, **arrays) -> None:
        """Window's checkpoint, then those older than KEEP_WINDOWS windows removed (two kept at least)."""
        if self.dir is None:
            return
        write_npz(self.dir / f"window_{window:08d}.npz", schema=np.array(SCHEMA), identity=np.array(self.identity),
                  window=np.array(window), **arrays)
        for old in windows(self.dir.parent.parent, self.node)[:-2]:
            if old < window - KEEP_WINDOWS:
                (self.dir / f"window_{old:08d}.npz").unlink(missing_ok=True)

    def read(self, window: int) -> dict:
        """The checkpoint of window; InputError (one line) where there is none or it is another case's."""
        if self.dir is None:
            raise InputError(f"{self.node}: resume_window {window} needs the run folder (--run-dir) of the checkpoints")
        path = self.dir / f"window_{window:08d}.npz"
        try:
            cp = read_npz(path)
        except (OSError, ValueError) as err:
            raise InputError(f"{self.node}: no checkpoint of window {window} ({path}: {err})") from None
        if str(cp.get("schema")) != SCHEMA or int(cp["window"]) != window:
            raise InputError(f"{self.node}: {path} is not a checkpoint of window {window} ({SCHEMA})")
        if str(cp["identity"]) != self.identity:
            raise InputError(f"{self.node}: {path} is a checkpoint of another case (its parameters differ)")
        return cp
