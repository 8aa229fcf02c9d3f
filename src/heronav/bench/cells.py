"""The benchmark's results cache: the per-episode rows of one method in one cell, one entry
per chunk of episodes (:mod:`heronav.bench.runners`).

An entry is keyed by what its rows depend on: the method (kind, options, the checkpoint's
SHA-256), the protocol (:func:`heronav.bench.protocol.protocol_hash`), the cell, the episode
range and chunking, and the code that produces episodes (the source of the simulator, crowd,
env, layout, policy, predictor and evaluation packages and of the runners; any edit recomputes).
Entries live under ``$HERONAV_CACHE/bench`` (:func:`heronav.layouts.cache.cache_root`), one JSON
file each, written atomically, so that a killed run keeps every chunk it finished and a rerun
computes only what is missing.
"""

from __future__ import annotations

import hashlib
import json
import logging
from pathlib import Path
from typing import Any

from heronav.bench.protocol import Cell, protocol_hash
from heronav.bench.runners import MethodSpec
from heronav.common.files import write_atomic
from heronav.layouts.cache import cache_root, code_digest, file_digest

log = logging.getLogger(__name__)

FORMAT: int = 1
"""Version of the entry format; part of every key."""
CODE_MODULES: tuple[str, ...] = (
    "heronav.sim",
    "heronav.crowd",
    "heronav.envs",
    "heronav.geometry",
    "heronav.layouts",
    "heronav.policies",
    "heronav.predict",
    "heronav.evaluation",
    "heronav.bench.clairvoyant",
    "heronav.bench.runners",
)
"""Code whose source enters every key."""


def checkpoint_digest(method: MethodSpec) -> str | None:
    """SHA-256 of the method's checkpoint file (None without one)."""
    return None if method.checkpoint is None else file_digest(Path(method.checkpoint))


def cell_key(method: MethodSpec, cell: Cell, start: int, n: int, *, chunk: int, n_env: int) -> str:
    """The key of a cell's rows (hex SHA-256)."""
    doc = {
        "format": FORMAT,
        "kind": method.kind,
        "options": [list(kv) for kv in method.options],
        "checkpoint_sha256": checkpoint_digest(method),
        "protocol": protocol_hash(),
        "cell": cell.label,
        "episodes": [start, n],
        "chunk": chunk,
        "n_env": n_env,
        "code": code_digest(CODE_MODULES),
    }
    return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()


def cells_dir() -> Path:
    """``cache_root() / "bench"``."""
    return cache_root() / "bench"


def load(key: str) -> list[dict[str, Any]] | None:
    """The rows stored under ``key``, or None (absent, unreadable or for another key)."""
    path = cells_dir() / f"{key}.json"
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(doc, dict) or doc.get("key") != key or not isinstance(doc.get("rows"), list):
        log.warning("ignoring the malformed results entry %s", path)
        return None
    return doc["rows"]


def store(key: str, rows: list[dict[str, Any]], meta: dict[str, Any]) -> Path | None:
    """Write ``rows`` under ``key`` atomically; None where the folder cannot be written."""
    path = cells_dir() / f"{key}.json"
    try:
        doc = json.dumps({"key": key, "meta": meta, "rows": rows}, default=_plain)
        return write_atomic(path, doc)
    except OSError as e:
        log.warning("results cache not written (%s): %s", path, e)
        return None


def _plain(v: Any) -> Any:
    """numpy scalars as Python numbers (JSON)."""
    if hasattr(v, "item"):
        return v.item()
    raise TypeError(f"not JSON serialisable: {type(v).__name__}")
