"""Polygon primitives: orientation, cleaning, simplicity, edges and point tests.

A polygon is a ``(K, 2)`` float64 array of vertices in order, closed implicitly (the last vertex
is not a copy of the first). RVO2's convention (paper section 4.2, ORCA constraints): a solid
obstacle is counter-clockwise, an enclosing boundary (agents inside) is clockwise.
"""

from __future__ import annotations

import numpy as np
import shapely


def signed_area(poly: np.ndarray) -> float:
    """Shoelace signed area; positive for counter-clockwise vertices.

    Args:
        poly: ``(K, 2)`` vertices, closed implicitly.

    Returns:
        The signed area in squared input units.
    """
    p = np.asarray(poly, dtype=np.float64)
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def orient(poly: np.ndarray, ccw: bool) -> np.ndarray:
    """Return ``poly`` with counter-clockwise (``ccw=True``) or clockwise vertex order."""
    p = np.asarray(poly, dtype=np.float64)
    if (signed_area(p) > 0) != ccw:
        p = p[::-1]
    return np.ascontiguousarray(p)


def clean_ring(poly: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """Drop a closing duplicate, repeated consecutive vertices and collinear vertices.

    Args:
        poly: ``(K, 2)`` vertices; a trailing copy of the first vertex is allowed.
        tol: vertices closer than this are merged; collinearity uses ``tol`` on the cross product
            scaled by the edge lengths.

    Returns:
        ``(K', 2)`` float64 vertices with no zero-length edge and no straight-angle vertex.
    """
    p = np.asarray(poly, dtype=np.float64)
    if len(p) > 1 and np.allclose(p[0], p[-1], atol=tol, rtol=0.0):
        p = p[:-1]
    changed = True
    while changed and len(p) >= 3:
        changed = False
        nxt = np.roll(p, -1, axis=0)
        keep = np.linalg.norm(nxt - p, axis=1) > tol
        if not keep.all():
            p = p[keep]
            changed = True
            continue
        prev = np.roll(p, 1, axis=0)
        nxt = np.roll(p, -1, axis=0)
        a, b = p - prev, nxt - p
        cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
        dot = (a * b).sum(axis=1)
        scale = np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1)
        straight = (np.abs(cross) <= tol * np.maximum(scale, 1.0)) & (dot > 0)
        if straight.any():
            p = p[~straight]
            changed = True
    return np.ascontiguousarray(p)


def is_simple(poly: np.ndarray) -> bool:
    """True when the closed ring has at least 3 distinct vertices and no self-intersection."""
    p = np.asarray(poly, dtype=np.float64)
    if len(p) < 3 or abs(signed_area(p)) == 0.0:
        return False
    if (np.linalg.norm(np.roll(p, -1, axis=0) - p, axis=1) == 0).any():
        return False
    return bool(shapely.LinearRing(p).is_simple)


def polygon_edges(poly: np.ndarray) -> np.ndarray:
    """The closed polygon's edges as ``(K, 2, 2)`` segments ``[start, end]``."""
    p = np.asarray(poly, dtype=np.float64)
    return np.stack([p, np.roll(p, -1, axis=0)], axis=1)


def point_segment_distance(points: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Euclidean distance from each point to each segment.

    Args:
        points: ``(N, 2)``.
        segments: ``(M, 2, 2)``.

    Returns:
        ``(N, M)`` distances.
    """
    pts = np.asarray(points, dtype=np.float64)[:, None, :]
    a = np.asarray(segments, dtype=np.float64)[None, :, 0, :]
    d = np.asarray(segments, dtype=np.float64)[None, :, 1, :] - a
    denom = np.maximum((d * d).sum(-1), 1e-300)
    t = np.clip(((pts - a) * d).sum(-1) / denom, 0.0, 1.0)
    closest = a + t[..., None] * d
    return np.linalg.norm(pts - closest, axis=-1)


def points_in_polygon(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Even-odd point-in-polygon test, vectorised over points.

    Args:
        points: ``(N, 2)``.
        poly: ``(K, 2)`` ring, either orientation.

    Returns:
        ``(N,)`` bool, True strictly inside (points on an edge may go either way).
    """
    pts = np.asarray(points, dtype=np.float64)
    return shapely.contains_xy(
        shapely.Polygon(np.asarray(poly, dtype=np.float64)), pts[:, 0], pts[:, 1]
    )
