"""Parsing R2V floor-plan annotation files (Liu et al., ICCV 2017; ``FloorplanTransformation``).

One primitive per line, tab separated: ``x_min y_min x_max y_max category aux1 [aux2]`` in pixels
of the (unshipped) source image, y down. Upstream writes a trailing tab; four shipped lines omit
``aux2``, which then defaults to 1.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from heronav.layouts.assets import R2V_DIR

WALL_LIKE = ("wall", "door")
ICONS = ("bathtub", "cooking_counter", "toilet", "washing_basin", "entrance", "special", "stairs")
ROOM_LABELS = (
    "living_room",
    "kitchen",
    "bedroom",
    "bathroom",
    "restroom",
    "washing_room",
    "closet",
    "balcony",
    "corridor",
    "PS",
    "office",
    "dining_room",
    "laundry_room",
)
KNOWN = (*WALL_LIKE, *ICONS, *ROOM_LABELS, "point")

DOOR_WIDTH_M: float = 0.78
"""Reference door opening for the scale estimate (as ``index.csv``)."""
TOILET_SHORT_SIDE_M: float = 0.42
"""Reference toilet short side for the scale estimate (as ``index.csv``)."""


@dataclass(frozen=True)
class Primitive:
    """One annotation line: a segment (wall, door) or a rectangle (icon, room label)."""

    x0: float
    y0: float
    x1: float
    y1: float
    category: str
    aux1: int
    aux2: int
    line: int


def parse_r2v(path: str | Path) -> list[Primitive]:
    """Read an R2V annotation file.

    Raises:
        ValueError: naming the file, the line and what was expected, for a wrong field count,
            a non-numeric coordinate or an unknown category; or if the file has no wall.
    """
    path = Path(path)
    prims: list[Primitive] = []
    try:
        lines = path.read_text(encoding="utf-8").split("\n")
    except UnicodeDecodeError as err:
        raise ValueError(
            f"{path}: not UTF-8 text (byte {err.start}); expected an R2V annotation file"
        ) from err
    for lineno, raw in enumerate(lines, start=1):
        text = raw.rstrip("\r\n").rstrip("\t ")
        if not text.strip():
            continue
        fields = text.split("\t")
        if len(fields) not in (6, 7):
            raise ValueError(
                f"{path}: line {lineno}: expected 7 tab-separated fields "
                f"'x_min y_min x_max y_max category aux1 aux2', got {len(fields)}: {text!r}"
            )
        try:
            x0, y0, x1, y1 = (float(v) for v in fields[:4])
        except ValueError as err:
            raise ValueError(
                f"{path}: line {lineno}: expected numeric pixel coordinates in fields 1-4, "
                f"got {fields[:4]!r}"
            ) from err
        if not np.isfinite([x0, y0, x1, y1]).all():
            raise ValueError(f"{path}: line {lineno}: coordinates must be finite")
        cat = fields[4]
        if cat not in KNOWN:
            raise ValueError(
                f"{path}: line {lineno}: unknown category {cat!r}; expected one of {list(KNOWN)}"
            )
        try:
            aux = [int(float(v)) for v in fields[5:]]
        except (ValueError, OverflowError) as err:  # OverflowError: an infinite aux
            raise ValueError(
                f"{path}: line {lineno}: expected integer aux fields, got {fields[5:]!r}"
            ) from err
        aux += [1] * (2 - len(aux))
        prims.append(Primitive(x0, y0, x1, y1, cat, aux[0], aux[1], lineno))
    if not any(p.category == "wall" for p in prims):
        raise ValueError(f"{path}: no 'wall' line; an R2V plan needs walls")
    return prims


def estimate_px_per_m(prims: list[Primitive]) -> float:
    """Scale estimate of ``index.csv``: ``sqrt(s_door * s_toilet)`` (door only without toilet).

    ``s_door`` = median door length / 0.78 m, ``s_toilet`` = median toilet short side / 0.42 m.

    Raises:
        ValueError: when the plan has no door.
    """
    doors = [np.hypot(p.x1 - p.x0, p.y1 - p.y0) for p in prims if p.category == "door"]
    if not doors:
        raise ValueError("cannot estimate the scale of a plan without doors; pass px_per_m")
    s_door = float(np.median(doors)) / DOOR_WIDTH_M
    toilets = [min(abs(p.x1 - p.x0), abs(p.y1 - p.y0)) for p in prims if p.category == "toilet"]
    if not toilets:
        return s_door
    return float(np.sqrt(s_door * float(np.median(toilets)) / TOILET_SHORT_SIDE_M))


@lru_cache(maxsize=1)
def r2v_index() -> dict[str, dict[str, str]]:
    """``index.csv`` rows keyed by layout name ``r2v/<image id>``."""
    out = {}
    with (R2V_DIR / "index.csv").open(encoding="utf-8", newline="") as fh:
        for row in csv.DictReader(fh):
            out["r2v/" + row["file"].split("/")[3]] = row
    return out
