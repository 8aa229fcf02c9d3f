"""Scalar 2-D vector helpers for the numba kernels (RVO2's ``Vector2.h`` functions)."""

from __future__ import annotations

from numba import njit


@njit(cache=True, inline="always", error_model="numpy")
def det(ax: float, ay: float, bx: float, by: float) -> float:
    """``det(a, b) = a.x b.y - a.y b.x``."""
    return ax * by - ay * bx


@njit(cache=True, inline="always", error_model="numpy")
def left_of(ax: float, ay: float, bx: float, by: float, cx: float, cy: float) -> float:
    """``det(a - c, b - a)``: > 0 when ``c`` lies left of the directed line a->b."""
    return (ax - cx) * (by - ay) - (ay - cy) * (bx - ax)


@njit(cache=True, inline="always", error_model="numpy")
def dist_sq_point_segment(ax: float, ay: float, bx: float, by: float, cx: float, cy: float):
    """Squared distance from point c to segment a-b (RVO2 ``distSqPointLineSegment``)."""
    abx = bx - ax
    aby = by - ay
    r = ((cx - ax) * abx + (cy - ay) * aby) / (abx * abx + aby * aby)
    if r < 0.0:
        return (cx - ax) ** 2 + (cy - ay) ** 2
    if r > 1.0:
        return (cx - bx) ** 2 + (cy - by) ** 2
    return (cx - (ax + r * abx)) ** 2 + (cy - (ay + r * aby)) ** 2


@njit(cache=True, inline="always", error_model="numpy")
def dist_sq_point_segment_inv(ax, ay, bx, by, inv_len_sq, cx, cy):
    """:func:`dist_sq_point_segment` with the edge's ``1 / |b - a|^2`` precomputed."""
    abx = bx - ax
    aby = by - ay
    r = ((cx - ax) * abx + (cy - ay) * aby) * inv_len_sq
    if r < 0.0:
        return (cx - ax) ** 2 + (cy - ay) ** 2
    if r > 1.0:
        return (cx - bx) ** 2 + (cy - by) ** 2
    return (cx - (ax + r * abx)) ** 2 + (cy - (ay + r * aby)) ** 2
