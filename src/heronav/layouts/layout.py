"""The ``Layout`` type: semantic grid, obstacle polygons, metadata (DESIGN.md, "Data model").

Every source (ProcTHOR houses, R2V plans, user semantic maps) ends in ``build_layout``, which
derives the obstacle polygons from the grid the way the paper describes (section 4.2: contours of
object instances become closed polygons whose edges are ORCA constraints).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np

from heronav.geometry import mask_to_polygons, polygon_edges
from heronav.layouts.categories import CATEGORIES, NUM_CATEGORIES, TRAVERSABLE, WALL, Category

RESOLUTION_M: float = 0.05
"""Grid cell side (the paper's "25 cm^2" cells read as 5 cm x 5 cm, as PONI and SemExp)."""

POLYGON_TOLERANCE_CELLS: float = 0.75
"""Douglas-Peucker tolerance for object contours ("simplified within one cell")."""


_ALIGN = 64
"""Byte alignment of :func:`distance_transform`'s output."""


def distance_transform(mask: np.ndarray) -> np.ndarray:
    """``cv2.distanceTransform(mask, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)`` (what
    ``geometry.clearance_cells`` computes) into a float32 array aligned to 64 bytes.

    OpenCV's precise transform rounds some distances differently in the last bit depending on
    where its output lies in memory: one house's mask gives eight variants, one per output
    address modulo 32 bytes, whatever the input's address or the number of threads (observed
    with opencv-python-headless 4.x), so the address an allocation happens to get changed a
    layout's clearance from one build to the next. A fixed alignment gives the same distances
    on every call, so a layout's derived data, which the layout cache stores, do not depend
    on the run.

    Args:
        mask: ``(H, W)`` nonzero where the distance is measured (to the nearest zero cell).

    Returns:
        ``(H, W)`` float32 distances in cells.
    """
    src = np.ascontiguousarray(mask, dtype=np.uint8)
    h, w = src.shape
    buf = np.empty(4 * h * w + _ALIGN, dtype=np.uint8)
    start = -buf.ctypes.data % _ALIGN
    out = buf[start : start + 4 * h * w].view(np.float32).reshape(h, w)
    got = cv2.distanceTransform(src, cv2.DIST_L2, cv2.DIST_MASK_PRECISE, dst=out)
    if got.ctypes.data != out.ctypes.data:  # OpenCV allocated another array after all
        raise RuntimeError("cv2.distanceTransform did not write into the aligned output")
    return out


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Layout:
    """A static domestic layout (paper sections 3 and 4.2).

    Attributes:
        name: registry name (``procthor/...``, ``r2v/...``) or a file stem for user maps.
        source: ``"procthor"``, ``"r2v"`` or ``"semantic"``.
        semantic: ``(H, W)`` uint8 category id per cell (``CATEGORIES``), 0 = free floor. The
            border is always non-traversable.
        resolution_m: cell side (0.05).
        origin_m: ``(2,)`` world position of the lower-left corner of cell ``[0, 0]``.
        obstacle_polygons: ``(K_i, 2)`` float64 rings in world metres, RVO2 orientation: solids
            counter-clockwise, holes of the wall region (the rooms, agents inside) clockwise.
        obstacle_categories: ``(P,)`` category id of each polygon.
        obstacle_instances: ``(P,)`` instance id of each polygon; the outer ring and the holes of
            one wall component share an id.
        rooms: ``(H, W)`` int16 room index per cell (-1 = none); structural metadata only.
        room_types: type names per room index (e.g. ``"Bedroom"``, ``"Kitchen+LivingRoom"``).
        metadata: source details (file, scale, seed, ...), primitives only.
    """

    name: str
    source: str
    semantic: np.ndarray
    resolution_m: float
    origin_m: np.ndarray
    obstacle_polygons: tuple[np.ndarray, ...]
    obstacle_categories: np.ndarray
    obstacle_instances: np.ndarray
    rooms: np.ndarray
    room_types: tuple[str, ...]
    metadata: dict[str, Any] = field(default_factory=dict)
    _cache: dict[Any, Any] = field(default_factory=dict, init=False, repr=False, compare=False)

    @property
    def categories(self) -> tuple[Category, ...]:
        """The category table (``CATEGORIES``)."""
        return CATEGORIES

    @property
    def shape(self) -> tuple[int, int]:
        """Grid ``(H, W)``."""
        return self.semantic.shape  # type: ignore[return-value]

    @property
    def extent_m(self) -> tuple[float, float, float, float]:
        """``(x_min, x_max, y_min, y_max)`` of the grid in world metres."""
        h, w = self.shape
        x0, y0 = (float(v) for v in self.origin_m)
        return x0, x0 + w * self.resolution_m, y0, y0 + h * self.resolution_m

    @property
    def free_mask(self) -> np.ndarray:
        """``(H, W)`` bool, True on traversable cells (floor, door)."""
        if "free" not in self._cache:
            self._cache["free"] = _frozen(TRAVERSABLE[self.semantic])
        return self._cache["free"]

    @property
    def occupancy(self) -> np.ndarray:
        """``(H, W)`` bool, True on obstacle cells (walls, furniture, fixtures)."""
        return ~self.free_mask

    @property
    def free_area_m2(self) -> float:
        """Traversable floor area. Cached."""
        if "free_area_m2" not in self._cache:
            self._cache["free_area_m2"] = float(self.free_mask.sum()) * self.resolution_m**2
        return self._cache["free_area_m2"]

    @property
    def n_objects(self) -> int:
        """Number of non-wall object instances."""
        mask = self.obstacle_categories != WALL
        return int(len(np.unique(self.obstacle_instances[mask])))

    def clearance_m(self) -> np.ndarray:
        """Lower bound on the distance from each free cell centre to any obstacle cell.

        The exact centre-to-centre Euclidean distance minus half a cell diagonal, so a disc of
        this radius at the cell centre touches no obstacle cell. Obstacle cells get a negative
        value. Computed as ``geometry.clearance_cells`` at a fixed output alignment
        (:func:`distance_transform`). Cached.

        Returns:
            ``(H, W)`` float32 metres.
        """
        if "clearance" not in self._cache:
            d = distance_transform(self.free_mask) - np.float32(np.sqrt(0.5))
            self._cache["clearance"] = _frozen(d * np.float32(self.resolution_m))
        return self._cache["clearance"]

    def one_hot(self) -> np.ndarray:
        """``(C, H, W)`` uint8 one-hot of ``semantic`` (paper section 3, ``M_t``)."""
        return (
            self.semantic[None] == np.arange(NUM_CATEGORIES, dtype=np.uint8)[:, None, None]
        ).astype(np.uint8)

    def obstacle_segments(self) -> np.ndarray:
        """All polygon edges as ``(S, 2, 2)`` world segments (collision geometry)."""
        if "segments" not in self._cache:
            segs = [polygon_edges(p) for p in self.obstacle_polygons]
            arr = np.concatenate(segs) if segs else np.zeros((0, 2, 2))
            self._cache["segments"] = _frozen(arr)
        return self._cache["segments"]


def build_layout(
    *,
    name: str,
    source: str,
    semantic: np.ndarray,
    origin_m: np.ndarray,
    resolution_m: float = RESOLUTION_M,
    rooms: np.ndarray | None = None,
    room_types: tuple[str, ...] = (),
    metadata: dict[str, Any] | None = None,
    tolerance_cells: float = POLYGON_TOLERANCE_CELLS,
) -> Layout:
    """Make a ``Layout`` from a semantic grid: pad the border with wall, extract polygons.

    Instances are the 8-connected components of each category (the only instance notion a
    semantic map carries, so every source is treated alike). Walls keep their holes (the rooms);
    furniture holes are filled, since nothing can reach them.

    Args:
        name: layout name.
        source: source tag.
        semantic: ``(H, W)`` uint8 category ids.
        origin_m: world position of cell ``[0, 0]``'s lower-left corner.
        resolution_m: cell side.
        rooms: optional ``(H, W)`` room index (-1 none).
        room_types: names per room index.
        metadata: source details.
        tolerance_cells: contour simplification tolerance.

    Returns:
        The layout.
    """
    sem = np.asarray(semantic, dtype=np.uint8)
    origin = np.asarray(origin_m, dtype=np.float64).copy()
    if rooms is None:
        rooms = np.full(sem.shape, -1, dtype=np.int16)
    border = np.concatenate([sem[0], sem[-1], sem[:, 0], sem[:, -1]])
    if TRAVERSABLE[border].any():
        sem = np.pad(sem, 1, constant_values=WALL)
        rooms = np.pad(rooms, 1, constant_values=-1)
        origin -= resolution_m
    polys: list[np.ndarray] = []
    cats: list[int] = []
    insts: list[int] = []
    instance = 0
    for cat in range(NUM_CATEGORIES):
        if TRAVERSABLE[cat]:
            continue
        mask = sem == cat
        if not mask.any():
            continue
        regions = mask_to_polygons(
            mask, origin, resolution_m, tolerance_cells=tolerance_cells, keep_holes=cat == WALL
        )
        for reg in regions:
            for ring in (reg.outer, *reg.holes):
                polys.append(_frozen(ring))
                cats.append(cat)
                insts.append(instance)
            instance += 1
    return Layout(
        name=name,
        source=source,
        semantic=_frozen(sem),
        resolution_m=float(resolution_m),
        origin_m=_frozen(origin),
        obstacle_polygons=tuple(polys),
        obstacle_categories=_frozen(np.asarray(cats, dtype=np.int64)),
        obstacle_instances=_frozen(np.asarray(insts, dtype=np.int64)),
        rooms=_frozen(np.asarray(rooms, dtype=np.int16)),
        room_types=tuple(room_types),
        metadata=dict(metadata or {}),
    )
