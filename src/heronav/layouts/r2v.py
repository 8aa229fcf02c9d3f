"""R2V floor plans -> ``Layout`` (real apartments, paper section 4.2).

Steps (``docs/layouts.md``): scale pixels to metres with ``index.csv``; draw walls as 10 cm bands
with the doors closed; label rooms by the 4-connected free component that holds each room-label
rectangle, everything connected to the grid border being the exterior; cut the door gaps
(widened to ``MIN_DOOR_M``, never towards the exterior); draw the fixtures; furnish by rule
(``furnish.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from heronav.geometry import rasterise_polygon, segment_band
from heronav.layouts.assets import R2V_DIR
from heronav.layouts.categories import CATEGORY_IDS, DOOR, FLOOR, R2V_ICONS, WALL
from heronav.layouts.layout import RESOLUTION_M, Layout, build_layout
from heronav.layouts.r2v_parse import (
    ROOM_LABELS,
    Primitive,
    estimate_px_per_m,
    parse_r2v,
    r2v_index,
)

WALL_THICKNESS_M: float = 0.10
"""Drawn wall thickness (R2V gives centre lines only)."""
MIN_DOOR_M: float = 0.85
"""Door openings narrower than this are widened about their centre, so every room admits a
0.6 m body plus margin (DESIGN.md, "Layouts")."""
MARGIN_M: float = 0.3
MAX_GAP_CLOSE_CELLS: int = 9
"""Largest closing kernel (cells) tried to seal gaps in an outer wall that floods rooms."""
MIN_ROOM_M2: float = 0.5
"""Unlabelled enclosed spaces smaller than this are wall cavities (filled with wall)."""
MAX_EXTENT_M: float = 200.0
"""Largest side of a plan's walls in metres (pixels over ``px_per_m``); the shipped plans span
at most 16 m, so a plan past this (a wrong scale, a corrupt coordinate) is refused rather than
rasterised into a grid of gigabytes (as ``procthor.MAX_EXTENT_M``)."""

ROOM_TYPES: dict[str, str] = {
    "bedroom": "Bedroom",
    "office": "Bedroom",
    "living_room": "LivingRoom",
    "dining_room": "LivingRoom",
    "kitchen": "Kitchen",
    "bathroom": "Bathroom",
    "restroom": "Bathroom",
    "washing_room": "Bathroom",
    "laundry_room": "Bathroom",
    "closet": "Closet",
    "PS": "Closet",
    "corridor": "Corridor",
    "balcony": "Balcony",
}
"""R2V room label -> ProcTHOR room type (``Closet``, ``Corridor``, ``Balcony``: no furniture)."""


@dataclass(frozen=True)
class Doorway:
    """A cut door: centre, unit normal and opening width in world metres."""

    centre: np.ndarray
    normal: np.ndarray
    tangent: np.ndarray
    width_m: float


@dataclass(frozen=True)
class PlanStructure:
    """An unfurnished plan: semantic grid, rooms, doorways."""

    semantic: np.ndarray
    origin_m: np.ndarray
    rooms: np.ndarray
    room_types: tuple[str, ...]
    doorways: tuple[Doorway, ...]
    px_per_m: float


def _band_cells(a, b, thickness, extend, shape, origin):
    return rasterise_polygon(segment_band(a, b, thickness, extend), shape, origin, RESOLUTION_M)


def _room_components(closed: np.ndarray) -> tuple[int, np.ndarray, set[int]]:
    n, comp = cv2.connectedComponents((~closed).astype(np.uint8), connectivity=4)
    border = set(np.unique(np.concatenate([comp[0], comp[-1], comp[:, 0], comp[:, -1]])).tolist())
    border.discard(0)
    return n, comp, border


def plan_structure(prims: list[Primitive], px_per_m: float, where: str) -> PlanStructure:
    """Rasterise the structure of an R2V plan (walls, rooms, doors, fixtures).

    Args:
        prims: parsed primitives.
        px_per_m: image pixels per metre.
        where: file name for error messages.

    Returns:
        The unfurnished structure.

    Raises:
        ValueError: naming ``where``: ``px_per_m`` is not positive, the walls span more than
            :data:`MAX_EXTENT_M` a side, or no room label lies inside the walls.
    """
    res = RESOLUTION_M
    if not px_per_m > 0:
        raise ValueError(f"{where}: px_per_m must be positive, got {px_per_m}")
    ys = [v for p in prims if p.category != "point" for v in (p.y0, p.y1)]
    y_top = max(ys)

    def world(x: float, y: float) -> np.ndarray:
        return np.array([x / px_per_m, (y_top - y) / px_per_m])

    walls = [p for p in prims if p.category == "wall"]
    doors = [p for p in prims if p.category == "door"]
    pts = np.array([world(x, y) for p in walls for x, y in ((p.x0, p.y0), (p.x1, p.y1))])
    span = pts.max(axis=0) - pts.min(axis=0)
    if not np.all(span <= MAX_EXTENT_M):
        raise ValueError(
            f"{where}: the walls span {span[0]:.6g} x {span[1]:.6g} m at {px_per_m:g} px/m, "
            f"expected at most {MAX_EXTENT_M} m a side"
        )
    origin = np.floor((pts.min(axis=0) - MARGIN_M) / res) * res
    w, h = (int(v) for v in np.ceil((pts.max(axis=0) + MARGIN_M - origin) / res))
    shape = (h, w)
    closed = np.zeros(shape, dtype=bool)
    for p in (*walls, *doors):
        rr, cc = _band_cells(
            world(p.x0, p.y0),
            world(p.x1, p.y1),
            WALL_THICKNESS_M,
            WALL_THICKNESS_M / 2,
            shape,
            origin,
        )
        closed[rr, cc] = True

    labels = [p for p in prims if p.category in ROOM_LABELS]

    def label_components(comp: np.ndarray) -> list[int]:
        out = []
        for p in labels:
            a, b = world(p.x0, p.y0), world(p.x1, p.y1)
            lo = np.floor((np.minimum(a, b) - origin) / res).astype(int)
            hi = np.ceil((np.maximum(a, b) - origin) / res).astype(int)
            patch = comp[
                max(lo[1], 0) : max(hi[1], lo[1] + 1), max(lo[0], 0) : max(hi[0], lo[0] + 1)
            ]
            vals = patch[patch > 0]
            out.append(int(np.bincount(vals).argmax()) if vals.size else 0)
        return out

    n, comp, border = _room_components(closed)
    owners = label_components(comp)
    # An outer wall with a gap floods rooms from outside: close small gaps until none leaks.
    kernel = 1
    while any(o in border for o in owners) and kernel <= MAX_GAP_CLOSE_CELLS:
        kernel += 2
        k = cv2.getStructuringElement(cv2.MORPH_RECT, (kernel, kernel))
        closed_k = cv2.morphologyEx(closed.astype(np.uint8), cv2.MORPH_CLOSE, k).astype(bool)
        n, comp, border = _room_components(closed_k)
        owners = label_components(comp)
        if not any(o in border for o in owners):
            closed = closed_k
    owners = [0 if o in border else o for o in owners]
    if not any(owners):
        raise ValueError(f"{where}: no room label lies inside the walls")

    areas = np.bincount(comp.ravel(), minlength=n) * res * res
    comp_types: dict[int, set[str]] = {}
    for p, o in zip(labels, owners, strict=True):
        if o:
            comp_types.setdefault(o, set()).add(ROOM_TYPES[p.category])
    for c in range(1, n):
        if c not in border and c not in comp_types and areas[c] >= MIN_ROOM_M2:
            comp_types[c] = {"Room"}
    sem = np.full(shape, WALL, dtype=np.uint8)
    rooms = np.full(shape, -1, dtype=np.int16)
    room_types: list[str] = []
    for idx, c in enumerate(sorted(comp_types)):
        types = comp_types[c]
        if types == {"Kitchen"} and areas[c] > 15.0:
            types = {"Kitchen", "LivingRoom"}  # the LDK: one open living/dining/kitchen space
        cells = comp == c
        sem[cells] = FLOOR
        rooms[cells] = idx
        room_types.append("+".join(sorted(types)))

    def side_component(centre: np.ndarray, normal: np.ndarray) -> list[int]:
        found = []
        for sign in (1.0, -1.0):
            c = 0
            for dist in (0.15, 0.25, 0.35):
                r, q = np.floor((centre + sign * dist * normal - origin) / res).astype(int)[::-1]
                if 0 <= r < h and 0 <= q < w and comp[r, q] > 0 and not closed[r, q]:
                    c = int(comp[r, q])
                    break
            found.append(c)
        return found

    doorways = []
    for p in doors:
        a, b = world(p.x0, p.y0), world(p.x1, p.y1)
        length = float(np.hypot(*(b - a)))
        if length == 0.0:
            continue
        t = (b - a) / length
        normal = np.array([-t[1], t[0]])
        centre = (a + b) / 2
        sides = side_component(centre, normal)
        if any(s == 0 or s in border or s not in comp_types for s in sides):
            continue  # entrance doors and doors into cavities stay closed
        half = max(length, MIN_DOOR_M) / 2
        rr, cc = _band_cells(
            centre - half * t, centre + half * t, WALL_THICKNESS_M + 4 * res, 0.0, shape, origin
        )
        on_wall = sem[rr, cc] == WALL
        sem[rr[on_wall], cc[on_wall]] = DOOR
        doorways.append(Doorway(centre, normal, t, 2 * half))

    for p in prims:
        if p.category not in R2V_ICONS:
            continue
        a, b = world(p.x0, p.y0), world(p.x1, p.y1)
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        rect = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
        rr, cc = rasterise_polygon(rect, shape, origin, res)
        on_floor = sem[rr, cc] == FLOOR
        sem[rr[on_floor], cc[on_floor]] = CATEGORY_IDS[R2V_ICONS[p.category]]

    return PlanStructure(sem, origin, rooms, tuple(room_types), tuple(doorways), float(px_per_m))


def load_r2v_file(
    path: str | Path,
    *,
    px_per_m: float | None = None,
    furnish: bool = True,
    seed: int | None = None,
    name: str | None = None,
) -> Layout:
    """Load any R2V annotation file, furnished by rule (``furnish.furnish_plan``).

    Args:
        path: the ``.txt`` annotation file.
        px_per_m: image scale; estimated from doors and toilets when omitted.
        furnish: add furniture (False gives the bare plan with fixtures).
        seed: furnishing seed; defaults to a stable hash of the layout name.
        name: layout name; defaults to the file stem.

    Returns:
        The layout (source ``"r2v"``).
    """
    from heronav.layouts.furnish import furnish_plan, stable_seed

    path = Path(path)
    prims = parse_r2v(path)
    scale = estimate_px_per_m(prims) if px_per_m is None else float(px_per_m)
    name = name or path.stem
    st = plan_structure(prims, scale, str(path))
    sem = st.semantic
    seed = stable_seed(name) if seed is None else int(seed)
    placed: list[str] = []
    if furnish:
        sem, placed = furnish_plan(st, np.random.default_rng(seed))
    return build_layout(
        name=name,
        source="r2v",
        semantic=sem,
        origin_m=st.origin_m,
        rooms=st.rooms,
        room_types=st.room_types,
        metadata={
            "file": str(path),
            "px_per_m": scale,
            "furnish_seed": seed if furnish else -1,
            "furniture": ",".join(placed),
        },
    )


def load_r2v(name: str, *, furnish: bool = True, seed: int | None = None) -> Layout:
    """Load a shipped R2V plan by registry name ``r2v/<image id>`` with the ``index.csv`` scale."""
    index = r2v_index()
    if name not in index:
        raise ValueError(f"unknown R2V plan {name!r}; see `heronav layouts list`")
    row = index[name]
    return load_r2v_file(
        R2V_DIR / row["file"],
        px_per_m=float(row["est_px_per_m"]),
        furnish=furnish,
        seed=seed,
        name=name,
    )
