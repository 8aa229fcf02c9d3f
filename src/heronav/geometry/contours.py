"""Mask -> closed simple polygons (paper section 4.2: object instance contours become polygons).

Each 8-connected component of a mask becomes one outer ring and its holes. Contours are the
0.5 iso-lines of the mask (marching squares), which run on cell boundaries between an inside and
an outside cell centre, so rasterising the polygon again (cell-centre sampling) returns the
component's cells; a topology-preserving Douglas-Peucker pass then simplifies within a fraction
of a cell. Orientation follows RVO2: outer rings counter-clockwise (solid), holes clockwise
(enclosing boundaries, agents inside).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import shapely
from skimage.measure import find_contours

from heronav.geometry.polygons import clean_ring, is_simple, orient, signed_area


@dataclass(frozen=True)
class RegionPolygons:
    """The polygons of one connected mask component.

    Attributes:
        outer: ``(K, 2)`` counter-clockwise outer ring in world metres.
        holes: clockwise hole rings, each ``(K_i, 2)``.
        n_cells: number of cells of the component.
    """

    outer: np.ndarray
    holes: tuple[np.ndarray, ...]
    n_cells: int


def _square_corners(rc: np.ndarray) -> np.ndarray:
    """Replace marching-squares 45 degree corner cuts by the cell corner they cut.

    Iso-contour vertices sit on cell edges (one coordinate on a cell centre line, the other on a
    cell boundary). Between two consecutive vertices that change both coordinates, the true
    pixel boundary turns at the corner that takes the boundary coordinate of each. Corners that
    two cuts share (a diagonal pinch between 8-connected cells) are left cut, so the ring stays
    simple.
    """
    nxt = np.roll(rc, -1, axis=0)
    diag = (np.abs(nxt - rc) > 0.25).all(axis=1)
    if not diag.any():
        return rc
    on_boundary_r = np.abs(rc[:, 0] - np.round(rc[:, 0])) > 0.25
    corner = (
        np.where(on_boundary_r, rc[:, 0], nxt[:, 0]),
        np.where(on_boundary_r, nxt[:, 1], rc[:, 1]),
    )
    corner = np.stack(corner, axis=1)
    keys = np.round(corner[diag] * 2).astype(np.int64)
    _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    unique_corner = np.zeros(len(rc), dtype=bool)
    unique_corner[np.flatnonzero(diag)] = counts[inverse.ravel()] == 1
    out = []
    for i in range(len(rc)):
        out.append(rc[i])
        if unique_corner[i]:
            out.append(corner[i])
    return np.asarray(out)


def _ring_to_world(
    rc: np.ndarray, row0: int, col0: int, origin_m: np.ndarray, res: float
) -> np.ndarray:
    xy = np.empty_like(rc)
    xy[:, 0] = origin_m[0] + (rc[:, 1] + col0 + 0.5) * res
    xy[:, 1] = origin_m[1] + (rc[:, 0] + row0 + 0.5) * res
    return xy


def _simplify(outer: np.ndarray, holes: list[np.ndarray], tol: float) -> tuple[np.ndarray, list]:
    if tol <= 0:
        return outer, holes
    simplified = shapely.Polygon(outer, holes).simplify(tol, preserve_topology=True)
    if not isinstance(simplified, shapely.Polygon) or simplified.is_empty:
        return outer, holes
    new_outer = np.asarray(simplified.exterior.coords)
    new_holes = [np.asarray(r.coords) for r in simplified.interiors]
    if len(new_holes) != len(holes):
        return outer, holes
    return new_outer, new_holes


def mask_to_polygons(
    mask: np.ndarray,
    origin_m: np.ndarray,
    resolution_m: float,
    *,
    tolerance_cells: float = 0.5,
    keep_holes: bool = True,
    min_hole_cells: int = 4,
) -> list[RegionPolygons]:
    """Closed simple polygons of every 8-connected component of ``mask``.

    Args:
        mask: ``(H, W)`` bool.
        origin_m: world position of the grid's lower-left corner.
        resolution_m: cell side in metres.
        tolerance_cells: Douglas-Peucker tolerance in cells (topology preserving).
        keep_holes: when False, holes are filled (solid furniture has no reachable inside).
        min_hole_cells: holes with fewer cells than this are filled (no agent fits in them).

    Returns:
        One ``RegionPolygons`` per component, in component-label order (top-left scan).
    """
    m = np.ascontiguousarray(mask, dtype=np.uint8)
    origin = np.asarray(origin_m, dtype=np.float64)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
    out: list[RegionPolygons] = []
    min_hole_area = float(min_hole_cells) * resolution_m**2
    for i in range(1, n):
        x0, y0, w, h, area = (int(v) for v in stats[i])
        sub = np.zeros((h + 2, w + 2), dtype=np.float64)
        sub[1:-1, 1:-1] = labels[y0 : y0 + h, x0 : x0 + w] == i
        rings = find_contours(sub, 0.5, fully_connected="high")
        rings = [_square_corners(r[:-1] if np.array_equal(r[0], r[-1]) else r) for r in rings]
        world = [_ring_to_world(r, y0 - 1, x0 - 1, origin, resolution_m) for r in rings]
        world = [clean_ring(r) for r in world]
        world = [r for r in world if len(r) >= 3]
        if not world:
            continue
        areas = np.array([abs(signed_area(r)) for r in world])
        k = int(np.argmax(areas))
        outer = world[k]
        holes = []
        if keep_holes:
            holes = [r for j, r in enumerate(world) if j != k and areas[j] >= min_hole_area]
        s_outer, s_holes = _simplify(outer, holes, tolerance_cells * resolution_m)
        s_outer = clean_ring(s_outer)
        s_holes = [clean_ring(r) for r in s_holes]
        if not is_simple(s_outer) or not all(is_simple(r) for r in s_holes):
            s_outer, s_holes = outer, holes
        out.append(
            RegionPolygons(
                outer=orient(s_outer, ccw=True),
                holes=tuple(orient(r, ccw=False) for r in s_holes),
                n_cells=area,
            )
        )
    return out
