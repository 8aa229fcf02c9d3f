"""User semantic maps (``.npy``) -> ``Layout``, so MP3D/Gibson users can bring PONI- or
SemExp-style maps they generate themselves (DESIGN.md, "Layouts").

Accepted arrays: ``H x W`` integer category ids, or ``C x H x W`` one-hot (or multi-hot) with a
channel per category. ``categories`` names the input ids/channels (our names or PONI/SemExp
aliases, ``categories.ALIASES``); by default they are ours. Row 0 is the lowest y (our grid
convention). Multi-hot cells take the obstacle channel with the highest id; cells with no
channel are outside the map (wall). Other resolutions are resampled to 5 cm (nearest when
coarser, any-coverage per channel when finer). A map of more than ``MAX_EXTENT_M`` a side is
refused.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from numbers import Real
from pathlib import Path

import cv2
import numpy as np

from heronav.layouts.categories import FLOOR, NUM_CATEGORIES, TRAVERSABLE, WALL, category_id
from heronav.layouts.layout import RESOLUTION_M, Layout, build_layout

MAX_EXTENT_M: float = 200.0
"""Largest side of a map in metres (cells times ``resolution_m``); a map past it is refused
rather than resampled into a grid of gigabytes (as ``procthor.MAX_EXTENT_M``)."""


def semantic_to_layout(
    array: np.ndarray,
    resolution_m: float,
    *,
    categories: Sequence[str] | None = None,
    origin_m: tuple[float, float] = (0.0, 0.0),
    name: str = "semantic",
    where: str = "array",
) -> Layout:
    """Convert an id map or a one-hot map to a layout (module docstring).

    Raises:
        ValueError: naming ``where`` and the problem (shape, dtype, ids, resolution, extent).
    """
    a = np.asarray(array)
    if (
        isinstance(resolution_m, bool)
        or not isinstance(resolution_m, Real)
        or not 0.0 < resolution_m < math.inf
    ):
        raise ValueError(
            f"{where}: resolution_m must be positive, got {resolution_m!r}, expected a finite "
            "number of metres per cell > 0"
        )
    n_in = len(categories) if categories is not None else NUM_CATEGORIES
    lut = np.array(
        [category_id(c) for c in categories] if categories is not None else range(NUM_CATEGORIES),
        dtype=np.int64,
    )
    if a.ndim == 2:
        if not np.issubdtype(a.dtype, np.integer):
            raise ValueError(f"{where}: an H x W map must hold integer category ids, got {a.dtype}")
        if a.size and (a.min() < 0 or a.max() >= n_in):
            raise ValueError(
                f"{where}: category ids must lie in [0, {n_in}), got [{a.min()}, {a.max()}]"
            )
        onehot = a[None] == np.arange(n_in)[:, None, None]
    elif a.ndim == 3:
        if a.shape[0] != n_in:
            raise ValueError(
                f"{where}: a C x H x W map needs C = {n_in} channels (one per category), "
                f"got {a.shape[0]}"
            )
        if a.dtype.kind not in "biuf":  # strings, complex, objects, dates: no "> 0"
            raise ValueError(
                f"{where}: a C x H x W map must hold real numbers (> 0 marks a category), "
                f"got {a.dtype}"
            )
        onehot = a > 0
    else:
        raise ValueError(
            f"{where}: expected an H x W id map or a C x H x W one-hot map, got shape {a.shape}"
        )
    h, w = a.shape[-2:]
    res = float(resolution_m)
    if max(h, w) * res > MAX_EXTENT_M:
        raise ValueError(
            f"{where}: the map spans {w * res:.6g} x {h * res:.6g} m ({w} x {h} cells of "
            f"{res:g} m), expected at most {MAX_EXTENT_M} m a side"
        )
    # Our channels.
    ours = np.zeros((NUM_CATEGORIES, *onehot.shape[1:]), dtype=bool)
    for i in range(n_in):
        ours[lut[i]] |= onehot[i]
    scale = resolution_m / RESOLUTION_M
    if abs(scale - 1.0) > 1e-6:
        h, w = ours.shape[1:]
        size = (max(1, round(w * scale)), max(1, round(h * scale)))
        interp = cv2.INTER_NEAREST if scale > 1 else cv2.INTER_AREA
        ours = np.stack(
            [cv2.resize(c.astype(np.float32), size, interpolation=interp) > 0 for c in ours]
        )
    sem = np.full(ours.shape[1:], WALL, dtype=np.uint8)
    for cid in (FLOOR, *(c for c in range(NUM_CATEGORIES) if TRAVERSABLE[c] and c != FLOOR)):
        sem[ours[cid]] = cid
    for cid in range(NUM_CATEGORIES):
        if not TRAVERSABLE[cid]:
            sem[ours[cid]] = cid
    if not TRAVERSABLE[sem].any():
        raise ValueError(f"{where}: the map has no traversable (floor or door) cell")
    return build_layout(
        name=name,
        source="semantic",
        semantic=sem,
        origin_m=np.asarray(origin_m, dtype=np.float64),
        metadata={"file": where, "input_resolution_m": float(resolution_m)},
    )


def load_semantic_map(
    path: str | Path,
    resolution_m: float,
    *,
    categories: Sequence[str] | None = None,
    origin_m: tuple[float, float] = (0.0, 0.0),
    name: str | None = None,
) -> Layout:
    """Load a ``.npy`` semantic map (module docstring) as a layout named ``name`` (default:
    after the file)."""
    path = Path(path)
    try:
        array = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError) as err:  # EOFError: an empty file
        why = "empty file" if isinstance(err, EOFError) else err
        raise ValueError(f"{path}: cannot read a numpy .npy array ({why})") from err
    return semantic_to_layout(
        array,
        resolution_m,
        categories=categories,
        origin_m=origin_m,
        name=path.stem if name is None else name,
        where=str(path),
    )
