"""Checkpoint files: numpy arrays written atomically, read without pickle (no ROS here).

The monolithic march (euler_flow.march) and the co-simulation's partitions (cosim, the nodes)
write their exact restart state through these two functions: a temporary file beside the target,
flushed and fsync'ed, then os.replace, so that a reader sees the old checkpoint or the new one,
never a part of one, whether the writer is killed or the machine stops.
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np


def write_npz(path: str | os.PathLike, **arrays) -> Path:
    """Atomic npz write: a temporary file beside `path`, then os.replace."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, **arrays)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return path


def read_npz(path: str | os.PathLike) -> dict:
    """Every array of an npz file (no pickled objects)."""
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}
