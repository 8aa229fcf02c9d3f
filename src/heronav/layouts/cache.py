"""Built layouts ready in memory: an on-disk cache of each layout and the derived data that
episode resets read, and an in-process cache across resets.

Building a shipped layout from its source files (parsing, furnishing, contours) takes tens to
hundreds of milliseconds, and its derived data (clearance, reachability, the search grid,
attractors, the goal sampler's tables) as long again. :func:`load` builds both once and keeps
them:

- in memory, for the life of the process (every shipped layout at most once, whatever the size
  of the pool that draws them);
- on disk, one file per layout under :func:`cache_dir` (``$HERONAV_CACHE/layouts``, else
  ``$XDG_CACHE_HOME/heronav/layouts``, else ``~/.cache/heronav/layouts``), memory-mapped when
  read, so that processes share the pages.

An entry is valid only for the key it was written with: a SHA-256 over the cache format, the
code that builds layouts (the source of ``heronav.geometry`` and ``heronav.layouts``), the
layout's name and the contents of its source files. A stale, truncated or corrupt entry (bad
magic, header or payload checksum, key, sizes) is rebuilt and rewritten, never trusted. Writes
go to a temporary file in the same folder, renamed over the entry (``os.replace``), so readers
see a whole old entry or a whole new one. A folder that cannot be written leaves the cache in
memory only.

A layout read from the cache equals the freshly built one: the same fields, every array bit for
bit with the same dtype and shape, and the same derived data (``tests/layouts/test_layout_cache
.py``). Other layers store their own per-layout arrays beside it with :func:`cached_arrays`
(the simulator's ORCA obstacles).
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import mmap
import os
import re
import struct
import tempfile
import zlib
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np

from heronav.layouts.layout import Layout

log = logging.getLogger(__name__)

CACHE_FORMAT: int = 1
"""Version of the file layout below; part of every key."""
ENV_VAR: str = "HERONAV_CACHE"
"""Environment variable naming the cache root (as ``heronav.predict``'s generated splits)."""
RESET_RADII_M: tuple[float, ...] = (0.3,)
"""Body radii whose derived data an entry holds: the pedestrians' and the robot's radius of the
default env config (``routing.BODY_RADIUS_M``). Other radii are derived in memory on first use."""
RESET_CLEARANCES_M: tuple[float, ...] = (0.35,)
"""Start/goal clearances whose free cells an entry holds (the default ``scenario.clearance_m``)."""
CODE_MODULES: tuple[str, ...] = ("heronav.geometry", "heronav.layouts")
"""Packages whose source files (``*.py`` of the package folder) enter the layout entries' key
(with the package version)."""

_MAGIC = b"HNCACHE\x01"
_PREFIX = struct.Struct("<8sQII")  # magic, header bytes, header CRC-32, payload CRC-32
_ALIGN = 64

_MEMORY: dict[str, Layout] = {}
_FILE_DIGESTS: dict[tuple[str, int, int], str] = {}
_CODE_DIGESTS: dict[tuple[str, ...], str] = {}


# ---------------------------------------------------------------------------------- where, keys


def cache_root() -> Path:
    """The user's heronav cache folder: ``$HERONAV_CACHE``, else ``$XDG_CACHE_HOME/heronav``,
    else ``~/.cache/heronav``."""
    root = os.environ.get(ENV_VAR)
    if root:
        return Path(root)
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(xdg) / "heronav"


def cache_dir() -> Path:
    """The folder of the layout entries (``cache_root() / "layouts"``)."""
    return cache_root() / "layouts"


def entry_path(name: str, kind: str = "layout") -> Path:
    """The file of the ``kind`` entry of layout ``name`` (one file per name and kind)."""
    safe = re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("_") or "layout"
    tag = hashlib.sha256(name.encode()).hexdigest()[:8]
    return cache_dir() / f"{safe}-{tag}.{kind}.bin"


def file_digest(path: Path) -> str:
    """SHA-256 of a file's contents (remembered per path, size and modification time)."""
    st = os.stat(path)
    memo = (str(path), st.st_size, st.st_mtime_ns)
    if memo not in _FILE_DIGESTS:
        _FILE_DIGESTS[memo] = hashlib.sha256(Path(path).read_bytes()).hexdigest()
    return _FILE_DIGESTS[memo]


def code_digest(modules: Iterable[str]) -> str:
    """SHA-256 over the package version and the ``*.py`` files of ``modules`` (a package
    counts its folder's files, a module its own file), computed once per process."""
    import importlib

    import heronav

    key = tuple(modules)
    if key not in _CODE_DIGESTS:
        h = hashlib.sha256(f"heronav {heronav.__version__} format {CACHE_FORMAT}".encode())
        for name in key:
            mod = importlib.import_module(name)
            path = Path(mod.__file__ or "")
            files = sorted(path.parent.glob("*.py")) if path.name == "__init__.py" else [path]
            for f in files:
                h.update(f"{name}/{f.name}".encode())
                h.update(file_digest(f).encode())
        _CODE_DIGESTS[key] = h.hexdigest()
    return _CODE_DIGESTS[key]


def layout_key(name: str, sources: Iterable[Path]) -> str:
    """The key of layout ``name``'s entry: cache format, code, name and source files."""
    h = hashlib.sha256(code_digest(CODE_MODULES).encode())
    h.update(name.encode())
    for p in sources:
        h.update(str(p).encode())  # metadata name the files: a moved install rebuilds
        h.update(file_digest(p).encode())
    return h.hexdigest()


def array_digest(arrays: Iterable[np.ndarray]) -> str:
    """SHA-256 over arrays' dtypes, shapes and bytes (a content key)."""
    h = hashlib.sha256()
    for a in arrays:
        a = np.asarray(a)
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


# ---------------------------------------------------------------------------------- file format


def _write(path: Path, key: str, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> bool:
    """Write an entry atomically; False (and nothing written) when the folder is not writable.

    File: ``_PREFIX``, the JSON header (format, key, meta, the array table: name, dtype, shape,
    memory order, offset, bytes), padding to a multiple of ``_ALIGN``, then the arrays' bytes,
    each at a multiple of ``_ALIGN``.
    """
    table, chunks, offset = [], [], 0
    for name, a in arrays.items():
        a = np.asarray(a)
        order = "F" if a.flags.f_contiguous and not a.flags.c_contiguous else "C"
        pad = -offset % _ALIGN
        if pad:
            chunks.append(b"\0" * pad)
            offset += pad
        table.append([name, a.dtype.str, list(a.shape), order, offset, a.nbytes])
        chunks.append(a.tobytes(order=order))  # a column-major array stays column-major
        offset += a.nbytes
    payload = b"".join(chunks)
    header = json.dumps(
        {"format": CACHE_FORMAT, "key": key, "meta": meta, "arrays": table, "size": len(payload)}
    ).encode()
    header += b" " * (-(_PREFIX.size + len(header)) % _ALIGN)
    prefix = _PREFIX.pack(_MAGIC, len(header), zlib.crc32(header), zlib.crc32(payload))
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            fh.write(prefix)
            fh.write(header)
            fh.write(payload)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
        return True
    except OSError as err:
        log.warning("heronav: layout cache %s not written (%s)", path, err)
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
        return False


def _read(path: Path, key: str) -> tuple[dict[str, Any], dict[str, np.ndarray]] | None:
    """``(meta, arrays)`` of a valid entry for ``key`` (read-only views of a memory map), else
    None: no file, or one that is stale or corrupt."""
    try:
        with open(path, "rb") as fh:
            mm = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
    except (OSError, ValueError):  # missing, unreadable or empty
        return None
    try:
        magic, n_header, header_crc, payload_crc = _PREFIX.unpack_from(mm, 0)
        if magic != _MAGIC:
            raise ValueError("bad magic")
        start = _PREFIX.size + n_header
        header = mm[_PREFIX.size : start]
        if zlib.crc32(header) != header_crc:
            raise ValueError("header checksum")
        head = json.loads(header)
        if head["format"] != CACHE_FORMAT or head["key"] != key:
            raise ValueError("stale")
        if len(mm) - start != head["size"]:
            raise ValueError("payload size")
        view = memoryview(mm)[start:]
        if zlib.crc32(view) != payload_crc:
            raise ValueError("payload checksum")
        arrays = {}
        for name, dtype, shape, order, offset, nbytes in head["arrays"]:
            dt = np.dtype(dtype)
            count = math.prod(shape)
            if count * dt.itemsize != nbytes or offset + nbytes > head["size"]:
                raise ValueError("array table")
            a = np.frombuffer(mm, dtype=dt, count=count, offset=start + offset)
            arrays[name] = a.reshape(shape, order=order)
        return head["meta"], arrays
    except (ValueError, KeyError, TypeError, struct.error) as err:
        log.info("heronav: layout cache %s rebuilt (%s)", path, err)
        return None


def cached_arrays(
    name: str,
    kind: str,
    key: str,
    build: Callable[[], tuple[dict[str, Any], dict[str, np.ndarray]]],
) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The ``kind`` entry of layout ``name`` for ``key``: read from disk when valid, else
    ``build()`` (JSON-able meta and arrays), written and returned.

    Arrays read back are read-only; JSON turns tuples into lists.
    """
    path = entry_path(name, kind)
    hit = _read(path, key)
    if hit is not None:
        return hit
    meta, arrays = build()
    _write(path, key, meta, arrays)
    return meta, arrays


# --------------------------------------------------------------------------- layout (de)coding


def prepare(
    layout: Layout,
    radii_m: Iterable[float] = RESET_RADII_M,
    clearances_m: Iterable[float] = RESET_CLEARANCES_M,
) -> Layout:
    """Compute (in ``layout``'s cache) what an episode reset reads: the free mask, clearance,
    obstacle segments and, per radius, the inflated grid, its components, the search grid,
    the attractors, the goal sampler's tables and the free cells; per clearance, the free cells.

    Returns:
        ``layout`` itself.
    """
    from heronav.layouts.attractors import _goal_sampler, attractors
    from heronav.layouts.routing import _grid, components, traversable
    from heronav.layouts.sampling import free_cells

    _ = layout.free_mask, layout.clearance_m(), layout.obstacle_segments(), layout.free_area_m2
    for r in radii_m:
        traversable(layout, r)
        components(layout, r)
        _grid(layout, r)
        attractors(layout, r)
        _goal_sampler(layout, r)
        free_cells(layout, r)
    for c in clearances_m:
        free_cells(layout, c)
    return layout


def _encode_key(key: Any) -> Any:
    return list(key) if isinstance(key, tuple) else key


def _decode_key(key: Any) -> Any:
    return tuple(key) if isinstance(key, list) else key


def encode_layout(layout: Layout) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """``(meta, arrays)`` of a layout and the derived data in its cache (the kinds
    :func:`decode_layout` restores; other entries are left out)."""
    from heronav.layouts.attractors import Attractors, _GoalSampler
    from heronav.layouts.routing import _Grid

    polys = layout.obstacle_polygons
    arrays: dict[str, np.ndarray] = {
        "semantic": layout.semantic,
        "origin_m": layout.origin_m,
        "obstacle_categories": layout.obstacle_categories,
        "obstacle_instances": layout.obstacle_instances,
        "rooms": layout.rooms,
        "polygon_points": np.concatenate(polys) if polys else np.zeros((0, 2)),
        "polygon_sizes": np.array([len(p) for p in polys], dtype=np.int64),
    }
    derived: list[list[Any]] = []
    for key, value in layout._cache.items():
        i = len(derived)
        if isinstance(value, np.ndarray):
            kind, parts = "array", {"value": value}
        elif isinstance(value, float):
            kind, parts = "float", {"value": np.float64(value)}
        elif isinstance(value, Attractors):
            kind = "attractors"
            parts = {
                "positions": value.positions,
                "categories": value.categories,
                "dwell_range_s": value.dwell_range_s,
            }
        elif isinstance(value, _Grid):
            kind, parts = "grid", {"blocked_sum": value.blocked_sum}
        elif isinstance(value, _GoalSampler):
            kind, parts = "goal_sampler", {"att_labels": value.att_labels}
        else:
            continue
        derived.append([_encode_key(key), kind, sorted(parts)])
        arrays.update({f"derived{i}.{k}": np.asarray(v) for k, v in parts.items()})
    meta = {
        "name": layout.name,
        "source": layout.source,
        "resolution_m": layout.resolution_m,
        "room_types": list(layout.room_types),
        "metadata": layout.metadata,
        "derived": derived,
    }
    return meta, arrays


_RESTORE_ORDER = {"array": 0, "float": 0, "attractors": 1, "grid": 2, "goal_sampler": 3}


def decode_layout(meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> Layout:
    """The layout of :func:`encode_layout`'s ``(meta, arrays)``, its derived data restored in
    its cache (the search grid and goal sampler from their stored tables)."""
    from heronav.layouts.attractors import Attractors, _GoalSampler
    from heronav.layouts.routing import _Grid

    ends = np.cumsum(arrays["polygon_sizes"]).tolist()
    pts = arrays["polygon_points"]
    polys = tuple(pts[a:b] for a, b in zip([0, *ends[:-1]], ends, strict=True))
    lay = Layout(
        name=meta["name"],
        source=meta["source"],
        semantic=arrays["semantic"],
        resolution_m=float(meta["resolution_m"]),
        origin_m=arrays["origin_m"],
        obstacle_polygons=polys,
        obstacle_categories=arrays["obstacle_categories"],
        obstacle_instances=arrays["obstacle_instances"],
        rooms=arrays["rooms"],
        room_types=tuple(meta["room_types"]),
        metadata=dict(meta["metadata"]),
    )
    items = sorted(enumerate(meta["derived"]), key=lambda t: _RESTORE_ORDER[t[1][1]])
    for i, (key, kind, names) in items:
        key = _decode_key(key)
        part = {n: arrays[f"derived{i}.{n}"] for n in names}
        if kind == "array":
            lay._cache[key] = part["value"]
        elif kind == "float":
            lay._cache[key] = float(part["value"])
        elif kind == "attractors":
            lay._cache[key] = Attractors(**part)
        elif kind == "grid":
            lay._cache[key] = _Grid(lay, key[1], blocked_sum=part["blocked_sum"])
        else:
            lay._cache[key] = _GoalSampler(lay, key[1], att_labels=part["att_labels"])
    return lay


# ------------------------------------------------------------------------------------ loading


def load(name: str, build: Callable[[str], Layout], sources: Iterable[Path]) -> Layout:
    """Layout ``name``: from memory, else from its disk entry, else ``build(name)`` with
    :func:`prepare`, written to disk; then kept in memory.

    Args:
        name: the layout's name.
        build: builds the layout from its source files.
        sources: the files ``build`` reads (their contents enter the key).
    """
    lay = _MEMORY.get(name)
    if lay is not None:
        return lay
    key = layout_key(name, sources)
    path = entry_path(name)
    hit = _read(path, key)
    if hit is not None:
        lay = decode_layout(*hit)
    else:
        lay = prepare(build(name))
        _write(path, key, *encode_layout(lay))
    _MEMORY[name] = lay
    return lay


def memory(name: str) -> Layout | None:
    """Layout ``name`` if it is in the in-process cache, else None."""
    return _MEMORY.get(name)


def on_disk(name: str, sources: Iterable[Path]) -> bool:
    """Whether layout ``name`` has a valid disk entry (its checksums read)."""
    return _read(entry_path(name), layout_key(name, sources)) is not None


def is_current(path: Path, key: str) -> bool:
    """Whether the entry at ``path`` was written for ``key``: its prefix and header only, a
    cheap test (the payload's checksum is read when the entry is loaded)."""
    try:
        with open(path, "rb") as fh:
            prefix = fh.read(_PREFIX.size)
            magic, n_header, header_crc, _ = _PREFIX.unpack(prefix)
            header = fh.read(n_header)
        if magic != _MAGIC or zlib.crc32(header) != header_crc:
            return False
        head = json.loads(header)
        return head["format"] == CACHE_FORMAT and head["key"] == key
    except (OSError, ValueError, KeyError, TypeError, struct.error):
        return False


def clear_memory() -> None:
    """Empty the in-process cache (the disk entries stay)."""
    _MEMORY.clear()
