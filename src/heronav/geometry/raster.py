"""Rasterisation of world polygons and thick segments onto a grid (cell-centre sampling)."""

from __future__ import annotations

import numpy as np
from skimage.draw import polygon as _draw_polygon


def rasterise_polygon(
    poly: np.ndarray,
    shape: tuple[int, int],
    origin_m: np.ndarray,
    resolution_m: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Cells whose centres lie inside a world polygon.

    Args:
        poly: ``(K, 2)`` world vertices.
        shape: grid ``(H, W)``.
        origin_m: world position of the grid's lower-left corner.
        resolution_m: cell side.

    Returns:
        ``(rows, cols)`` index arrays, clipped to the grid.
    """
    p = (np.asarray(poly, dtype=np.float64) - np.asarray(origin_m, dtype=np.float64)) / resolution_m
    # Cell [r, c] has its centre at (c + 0.5, r + 0.5) in cell units; skimage samples centres at
    # integer coordinates, so shift by half a cell.
    return _draw_polygon(p[:, 1] - 0.5, p[:, 0] - 0.5, shape=shape)


def rasterise_polygons(
    polys: list[np.ndarray],
    shape: tuple[int, int],
    origin_m: np.ndarray,
    resolution_m: float,
) -> np.ndarray:
    """Union mask of the cells whose centres lie inside any of ``polys`` (even-odd per polygon)."""
    mask = np.zeros(shape, dtype=bool)
    for poly in polys:
        rr, cc = rasterise_polygon(poly, shape, origin_m, resolution_m)
        mask[rr, cc] = True
    return mask


def segment_band(
    a: np.ndarray,
    b: np.ndarray,
    thickness_m: float,
    extend_m: float = 0.0,
) -> np.ndarray:
    """Rectangle around a segment: ``thickness_m`` wide, extended by ``extend_m`` at both ends.

    Args:
        a: ``(2,)`` segment start.
        b: ``(2,)`` segment end (must differ from ``a``).
        thickness_m: full width of the band.
        extend_m: extension beyond each end (half the thickness closes wall corners).

    Returns:
        ``(4, 2)`` counter-clockwise rectangle.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    d = b - a
    length = float(np.hypot(*d))
    u = d / length if length > 0.0 else np.array([1.0, 0.0])
    n = np.array([-u[1], u[0]]) * (thickness_m / 2.0)
    a2, b2 = a - u * extend_m, b + u * extend_m
    return np.array([a2 - n, b2 - n, b2 + n, a2 + n])
