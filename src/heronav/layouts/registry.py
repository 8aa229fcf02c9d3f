"""The shipped layouts by name, their fixed train / validation / test splits, and loading.

Splits (``data/splits.json``) are fixed and published: per source, layouts sorted by the SHA-256
of their name, the first 70 % train, the next 10 % validation, the rest test (benchmark
protocol: test layouts are unseen in training). ``make_splits`` regenerates the file's content.
Layouts in ``EXCLUDED`` are not shipped; they are dropped after the split rule, so that
excluding one moves no other layout between splits.

``data/catalog.json`` holds each shipped layout's source, free area and object count, so that
``heronav layouts list`` need not build all of them; ``write_catalog`` regenerates it.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from functools import lru_cache
from pathlib import Path

from heronav.layouts.assets import DATA_DIR, PROCTHOR_DIR, R2V_DIR
from heronav.layouts.layout import Layout
from heronav.layouts.procthor import HOUSE_FILES, load_procthor
from heronav.layouts.r2v import load_r2v
from heronav.layouts.r2v_parse import r2v_index

SPLITS_FILE: Path = DATA_DIR / "splits.json"
CATALOG_FILE: Path = DATA_DIR / "catalog.json"
EXCLUDED: dict[str, str] = {
    "r2v/8d536c12be507b5e0f2ee771f561": "the outer wall has a gap too wide to seal: most rooms "
    "are classed as exterior and only 6 m2 of floor remain",
}
"""Layouts of the sources that are not shipped, with the reason."""
SPLIT_NAMES: tuple[str, ...] = ("train", "val", "test")
SPLIT_FRACTIONS: tuple[float, float] = (0.7, 0.1)


def _source_names(source: str | None = None) -> list[str]:
    names = [*HOUSE_FILES, *r2v_index()]
    if source is not None:
        names = [n for n in names if n.split("/")[0] == source]
    return names


def layout_names(source: str | None = None) -> list[str]:
    """Every shipped layout name (``procthor/...`` then ``r2v/...``), optionally of one source."""
    return [n for n in _source_names(source) if n not in EXCLUDED]


def make_splits() -> dict[str, list[str]]:
    """The split rule (module docstring) applied to ``layout_names()``."""
    out: dict[str, list[str]] = {s: [] for s in SPLIT_NAMES}
    for source in ("procthor", "r2v"):
        names = sorted(_source_names(source), key=lambda n: hashlib.sha256(n.encode()).hexdigest())
        n_train = round(SPLIT_FRACTIONS[0] * len(names))
        n_val = round(SPLIT_FRACTIONS[1] * len(names))
        for split, part in zip(
            SPLIT_NAMES,
            (names[:n_train], names[n_train : n_train + n_val], names[n_train + n_val :]),
            strict=True,
        ):
            out[split] += sorted(n for n in part if n not in EXCLUDED)
    return out


def write_splits(path: Path = SPLITS_FILE) -> None:
    """Write ``make_splits()`` to ``path`` atomically."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    with os.fdopen(fd, "w", encoding="utf-8") as fh:
        json.dump(make_splits(), fh, indent=1)
        fh.write("\n")
    os.replace(tmp, path)


@lru_cache(maxsize=1)
def splits() -> dict[str, tuple[str, ...]]:
    """The published splits: ``{"train": (...), "val": (...), "test": (...)}``."""
    from heronav.layouts.assets import read_json

    data = read_json(SPLITS_FILE)
    return {s: tuple(data[s]) for s in SPLIT_NAMES}


def split_of(name: str) -> str:
    """The split a shipped layout belongs to."""
    for s, names in splits().items():
        if name in names:
            return s
    raise ValueError(f"unknown layout {name!r}")


def build_shipped_layout(name: str) -> Layout:
    """Build a shipped layout from its source files (no cache)."""
    source = name.split("/")[0]
    if source == "procthor":
        return load_procthor(name)
    if source == "r2v":
        return load_r2v(name)
    raise ValueError(f"unknown layout {name!r}; names start with 'procthor/' or 'r2v/'")


def source_files(name: str) -> list[Path]:
    """The files :func:`build_shipped_layout` reads for ``name`` (they key its cache entry).

    Raises:
        ValueError: for a name that is not a layout of the sources.
    """
    db = PROCTHOR_DIR / "databases"
    source = name.split("/")[0]
    if source == "procthor":
        if name not in HOUSE_FILES:
            raise ValueError(f"unknown ProcTHOR house {name!r}; see `heronav layouts list`")
        return [PROCTHOR_DIR / "houses" / HOUSE_FILES[name][0], db / "asset-database.json"]
    if source == "r2v":
        index = r2v_index()
        if name not in index:
            raise ValueError(f"unknown R2V plan {name!r}; see `heronav layouts list`")
        return [
            R2V_DIR / index[name]["file"],
            R2V_DIR / "index.csv",
            db / "asset-database.json",
            db / "placement-annotations.json",
        ]
    raise ValueError(f"unknown layout {name!r}; names start with 'procthor/' or 'r2v/'")


def load_layout(name: str) -> Layout:
    """Load a shipped layout by name, ready for episode resets (``heronav.layouts.cache``):
    from memory, else from the on-disk cache, else built from its source files and cached.
    Layouts are immutable; every call with one name returns the same object."""
    from heronav.layouts import cache

    return cache.memory(name) or cache.load(name, build_shipped_layout, source_files(name))


def catalog_entry(name: str) -> dict[str, object]:
    """What ``heronav layouts list`` shows of a layout, computed by loading it."""
    lay = load_layout(name)
    return {"source": lay.source, "area_m2": round(float(lay.free_area_m2), 1),
            "objects": int(lay.n_objects)}  # fmt: skip


def write_catalog(path: Path = CATALOG_FILE) -> None:
    """Load every shipped layout and write ``catalog_entry`` of each to ``path`` atomically."""
    data = {name: catalog_entry(name) for name in layout_names()}
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    with os.fdopen(fd, "w", encoding="utf-8") as fh:
        json.dump(data, fh, indent=1)
    os.replace(tmp, path)


@lru_cache(maxsize=1)
def catalog() -> dict[str, dict[str, object]]:
    """The shipped catalog (``data/catalog.json``)."""
    from heronav.layouts.assets import read_json

    return read_json(CATALOG_FILE)
