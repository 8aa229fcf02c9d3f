"""The shipped layouts by name, their fixed train / validation / test splits, and loading.

Splits (``data/splits.json``) are fixed and published: per source, layouts sorted by the SHA-256
of their name, the first 70 % train, the next 10 % validation, the rest test (benchmark
protocol: test layouts are unseen in training). ``make_splits`` regenerates the file's content.
Layouts in ``EXCLUDED`` are not shipped; they are dropped after the split rule, so that
excluding one moves no other layout between splits.

``data/catalog.json`` holds each shipped layout's source, free area and object count, so that
``heronav layouts list`` need not build all of them; ``write_catalog`` regenerates it.

The user's own layouts are named ``file:<absolute path>`` (:func:`user_layout_names` lists a
folder of them; ``docs/layouts.md`` "User layouts"): an R2V plan (``.txt``), a ProcTHOR house
(``.json``; a list of houses gives ``file:<path>#<index>`` per house) or a semantic map
(``.npy``), with an optional sidecar ``<stem>.yaml`` of loading options (``SIDECAR_KEYS``;
a semantic map needs one with ``resolution_m``). They are built by the same loaders as the
shipped layouts and cached like them, keyed by the contents of the file and its sidecar.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from functools import lru_cache
from pathlib import Path
from typing import Any

from heronav.layouts.assets import DATA_DIR, PROCTHOR_DIR, R2V_DIR
from heronav.layouts.layout import Layout
from heronav.layouts.procthor import HOUSE_FILES, load_procthor, load_procthor_file
from heronav.layouts.r2v import load_r2v, load_r2v_file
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
USER_PREFIX: str = "file:"
"""Prefix of the names of user layouts: ``file:<absolute path>[#<index>]``."""
USER_KINDS: dict[str, str] = {
    ".txt": "R2V floor plan",
    ".json": "ProcTHOR house JSON",
    ".npy": "semantic map",
}
"""Suffix of a user layout file -> its kind (the loader it goes to)."""
SIDECAR_SUFFIX: str = ".yaml"
"""A user layout's options live in ``<stem>.yaml`` beside it."""
SIDECAR_KEYS: dict[str, tuple[str, ...]] = {
    ".txt": ("px_per_m", "furnish_seed"),
    ".json": (),
    ".npy": ("resolution_m", "categories", "origin_m"),
}
"""Keys a sidecar may hold, per kind: R2V, the image scale (default: estimated from doors and
toilets) and the furnishing seed (default: a stable hash of the file stem, as
``load_r2v_file``); a semantic map, its cell size in metres (required), the names of its ids or
channels (default: ours) and the world position of its cell (0, 0) (default (0, 0))."""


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
    """The files :func:`build_shipped_layout` reads for ``name`` (they key its cache entry):
    for a user layout, its file, its sidecar if there is one, and the ProcTHOR databases the
    loader reads.

    Raises:
        ValueError: for a name that is not a layout of the sources, or a user layout whose
            file is missing.
    """
    db = PROCTHOR_DIR / "databases"
    if name.startswith(USER_PREFIX):
        path, _ = _user_file(name)
        if not path.is_file():
            raise ValueError(f"layout {name!r}: no file {path}")
        side = _sidecar(path)
        extra = {
            ".txt": [db / "asset-database.json", db / "placement-annotations.json"],
            ".json": [db / "asset-database.json"],
        }.get(path.suffix.lower(), [])
        return [path, *([side] if side.is_file() else []), *extra]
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
    """Load a shipped layout (or a user layout, ``file:<path>``) by name, ready for episode
    resets (``heronav.layouts.cache``): from memory, else from the on-disk cache, else built
    from its source files and cached. Layouts are immutable; every call with one name returns
    the same object."""
    from heronav.layouts import cache

    build = build_user_layout if name.startswith(USER_PREFIX) else build_shipped_layout
    return cache.memory(name) or cache.load(name, build, source_files(name))


# ------------------------------------------------------------------------------ user layouts


def user_layout_name(path: str | Path, index: int | None = None) -> str:
    """The name of the user layout in ``path`` (``index``: a house of a list of houses)."""
    name = f"{USER_PREFIX}{Path(path).resolve()}"
    return name if index is None else f"{name}#{int(index)}"


def _user_file(name: str) -> tuple[Path, int | None]:
    """The file and house index of a ``file:`` name."""
    rest = name[len(USER_PREFIX) :]
    head, sep, tail = rest.rpartition("#")
    if sep and tail.isdigit() and head.lower().endswith(".json"):
        return Path(head), int(tail)
    return Path(rest), None


def _sidecar(path: Path) -> Path:
    return path.with_suffix(SIDECAR_SUFFIX)


def _number(value: Any, key: str, where: Path, *, integer: bool = False) -> float:
    kind = int if integer else (int, float)
    if isinstance(value, bool) or not isinstance(value, kind) or not value >= 0:
        what = "a non-negative integer" if integer else "a non-negative number"
        raise ValueError(f"{where}: {key}: expected {what}, got {value!r}")
    return value


def user_options(path: str | Path) -> dict[str, Any]:
    """The loading options of user layout file ``path`` from its sidecar ``<stem>.yaml``
    (``SIDECAR_KEYS``), checked.

    Raises:
        ValueError: naming the sidecar (or, for a semantic map without one, the map) and what
            is expected.
    """
    import yaml

    from heronav.layouts.categories import category_id

    path = Path(path)
    suffix = path.suffix.lower()
    side = _sidecar(path)
    allowed = SIDECAR_KEYS[suffix]
    opts: dict[str, Any] = {}
    if side.is_file():
        try:
            opts = yaml.safe_load(side.read_text(encoding="utf-8")) or {}
        except yaml.YAMLError as err:
            raise ValueError(f"{side}: invalid YAML ({err})") from err
        if not isinstance(opts, dict):
            raise ValueError(f"{side}: expected a mapping of {list(allowed)}")
        unknown = sorted(set(opts) - set(allowed))
        if unknown:
            raise ValueError(
                f"{side}: unknown key(s) {unknown}; a {USER_KINDS[suffix]} takes {list(allowed)}"
            )
    if "px_per_m" in opts and not _number(opts["px_per_m"], "px_per_m", side) > 0:
        raise ValueError(f"{side}: px_per_m: must be positive")
    if "furnish_seed" in opts:
        _number(opts["furnish_seed"], "furnish_seed", side, integer=True)
    if suffix == ".npy":
        if "resolution_m" not in opts:
            raise ValueError(
                f"{path}: a semantic map needs its cell size: write {side.name} beside it with "
                f"'resolution_m: <metres per cell>' (optional: categories, origin_m)"
            )
        if not _number(opts["resolution_m"], "resolution_m", side) > 0:
            raise ValueError(f"{side}: resolution_m: must be positive")
        cats = opts.get("categories")
        if cats is not None and (
            not isinstance(cats, list) or not all(isinstance(c, str) for c in cats)
        ):
            raise ValueError(f"{side}: categories: expected a list of category names")
        for c in cats or ():
            try:
                category_id(c)
            except ValueError as err:
                raise ValueError(f"{side}: categories: {err}") from err
        origin = opts.get("origin_m")
        if origin is not None and (
            not isinstance(origin, list)
            or len(origin) != 2
            or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in origin)
        ):
            raise ValueError(f"{side}: origin_m: expected [x, y] in metres")
    return opts


_HOUSE_COUNTS: dict[tuple[str, int, int], int | None] = {}


def _house_count(path: Path) -> int | None:
    """How many houses a ProcTHOR file holds when it is a list, else None (remembered per path,
    size and modification time)."""
    from heronav.layouts.assets import read_json

    st = path.stat()
    memo = (str(path), st.st_size, st.st_mtime_ns)
    if memo not in _HOUSE_COUNTS:
        data = read_json(path)
        if isinstance(data, list):
            if not data:
                raise ValueError(f"{path}: the list of houses is empty")
            _HOUSE_COUNTS[memo] = len(data)
        elif isinstance(data, dict):
            _HOUSE_COUNTS[memo] = None
        else:
            raise ValueError(f"{path}: expected a ProcTHOR house object or a list of houses")
    return _HOUSE_COUNTS[memo]


def user_layout_names(folder: str | Path) -> tuple[str, ...]:
    """The user layouts of ``folder``: one ``file:`` name per layout file (a list of ProcTHOR
    houses gives one per house), sorted by file name.

    Layout files are ``.txt`` (R2V), ``.json`` (ProcTHOR) and ``.npy`` (semantic map); a
    ``<stem>.yaml`` beside one is its sidecar. Hidden files and subfolders are ignored.

    Raises:
        ValueError: naming the folder when it is missing or holds no layout file; naming the
            file for any other file, a sidecar without its layout file, two layout files of
            one stem, or a bad sidecar (:func:`user_options`).
    """
    root = Path(folder).expanduser().resolve()
    kinds = ", ".join(f"{k} ({s})" for s, k in USER_KINDS.items())
    if not root.is_dir():
        raise ValueError(f"{folder}: not a folder; expected a folder of layout files: {kinds}")
    files = sorted(p for p in root.iterdir() if p.is_file() and not p.name.startswith("."))
    layouts = [p for p in files if p.suffix.lower() in USER_KINDS]
    stems: dict[str, Path] = {}
    for p in layouts:
        if p.stem in stems:
            raise ValueError(
                f"{p}: shares its stem with {stems[p.stem].name}; the sidecar {p.stem}"
                f"{SIDECAR_SUFFIX} would belong to both (rename one)"
            )
        stems[p.stem] = p
    for p in files:
        if p.suffix.lower() == SIDECAR_SUFFIX:
            if p.stem not in stems:
                raise ValueError(f"{p}: a sidecar without a layout file {p.stem}.txt/.json/.npy")
        elif p.suffix.lower() not in USER_KINDS:
            raise ValueError(
                f"{p}: not a layout file; a layout folder holds {kinds}, each with an optional "
                f"sidecar <stem>{SIDECAR_SUFFIX}"
            )
    if not layouts:
        raise ValueError(f"{folder}: no layout file; expected at least one of {kinds}")
    names: list[str] = []
    for p in layouts:
        user_options(p)
        count = _house_count(p) if p.suffix.lower() == ".json" else None
        if count is None:
            names.append(user_layout_name(p))
        else:
            names += [user_layout_name(p, i) for i in range(count)]
    return tuple(names)


def build_user_layout(name: str) -> Layout:
    """Build user layout ``name`` (``file:<path>[#<index>]``) from its file with the shipped
    layouts' loaders (no cache); the layout is named ``name``.

    Raises:
        ValueError: naming the file for an unknown kind, a missing file or a bad file.
    """

    from heronav.layouts.furnish import stable_seed
    from heronav.layouts.semantic_maps import load_semantic_map

    path, index = _user_file(name)
    suffix = path.suffix.lower()
    if suffix not in USER_KINDS:
        kinds = ", ".join(f"{k} ({s})" for s, k in USER_KINDS.items())
        raise ValueError(f"{path}: not a layout file; expected {kinds}")
    if not path.is_file():
        raise ValueError(f"layout {name!r}: no file {path}")
    opts = user_options(path)
    if suffix == ".txt":
        px = opts.get("px_per_m")
        return load_r2v_file(
            path,
            px_per_m=None if px is None else float(px),
            seed=int(opts.get("furnish_seed", stable_seed(path.stem))),
            name=name,
        )
    if suffix == ".json":
        return load_procthor_file(path, index=index, name=name)
    return load_semantic_map(
        path,
        float(opts["resolution_m"]),
        categories=opts.get("categories"),
        origin_m=tuple(opts.get("origin_m", (0.0, 0.0))),
        name=name,
    )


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
