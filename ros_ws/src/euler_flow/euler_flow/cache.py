"""On-disk cache of the steady state and Jacobian blocks per (mesh, Mach, ...).

Files live in <repo>/.cache/euler_flow/ (git-ignored), or under $AEROHARVEST_CACHE if set, one
.npz per key.  The key is the sha256 of a schema tag, the repr of every parameter dataclass that
defines the result, and the source bytes of the modules that compute it, so any change of
mesh, gas constants, JST constants, mesh motion, steady tolerance or code gives a new entry.
"""
from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

import numpy as np

SCHEMA = "euler_flow-steady-jacobian-v1"
#: modules whose source defines the cached arrays
SOURCES = ("params.py", "mesh.py", "motion.py", "geometry.py", "residual.py", "jacobian.py", "steady.py",
           "farfield.py", "model.py")


def cache_dir() -> Path:
    env = os.environ.get("AEROHARVEST_CACHE")
    if env:
        return Path(env) / "euler_flow"
    here = Path(__file__).resolve()
    root = here.parents[4] if len(here.parents) > 4 else Path.cwd()
    if not ((root / "pyproject.toml").is_file() and (root / "ros_ws").is_dir()):
        root = Path.cwd()
    return root / ".cache" / "euler_flow"


def cache_key(*parts) -> str:
    h = hashlib.sha256(SCHEMA.encode())
    for p in parts:
        h.update(repr(p).encode())
    pkg = Path(__file__).resolve().parent
    for name in SOURCES:
        h.update((pkg / name).read_bytes())
    return h.hexdigest()[:32]


def load(key: str) -> dict | None:
    path = cache_dir() / f"{key}.npz"
    if not path.is_file():
        return None
    try:
        with np.load(path) as z:
            return {k: z[k] for k in z.files}
    except (OSError, ValueError, KeyError, EOFError):
        return None


def save(key: str, arrays: dict) -> Path:
    d = cache_dir()
    d.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=d, suffix=".npz.tmp")
    os.close(fd)
    try:
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)
        os.replace(tmp, d / f"{key}.npz")
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return d / f"{key}.npz"
