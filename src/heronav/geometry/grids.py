"""Grid helpers: world <-> cell conversion, clearance and line of sight.

Frame (DESIGN.md, "Data model"): cell ``[row, col]`` covers the square
``origin + (col, row) * res`` to ``origin + (col + 1, row + 1) * res``; its centre is at
``origin + (col + 0.5, row + 0.5) * res``, so the row index grows with y.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numba import njit


def world_to_cell(points: np.ndarray, origin_m: np.ndarray, resolution_m: float) -> np.ndarray:
    """Cell ``(row, col)`` containing each world point.

    Args:
        points: ``(..., 2)`` world ``(x, y)`` in metres.
        origin_m: world position of the grid's lower-left corner.
        resolution_m: cell side.

    Returns:
        ``(..., 2)`` int64 ``(row, col)``; may lie outside the grid.
    """
    p = (
        np.asarray(points, dtype=np.float64) - np.asarray(origin_m, dtype=np.float64)
    ) / resolution_m
    return np.floor(p[..., ::-1]).astype(np.int64)


def cell_centres(cells: np.ndarray, origin_m: np.ndarray, resolution_m: float) -> np.ndarray:
    """World ``(x, y)`` of the centres of ``(..., 2)`` ``(row, col)`` cells."""
    c = np.asarray(cells, dtype=np.float64)
    return np.asarray(origin_m, dtype=np.float64) + (c[..., ::-1] + 0.5) * resolution_m


def clearance_cells(free: np.ndarray) -> np.ndarray:
    """Exact Euclidean distance (in cells) from each free cell centre to the nearest blocked one.

    Blocked cells get 0. Outside the grid counts as free, so callers pad the grid with a blocked
    border when the outside is not traversable (every ``Layout`` has one).

    Args:
        free: ``(H, W)`` bool, True where traversable.

    Returns:
        ``(H, W)`` float32 centre-to-centre distances in cells.
    """
    return cv2.distanceTransform(free.astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)


def segment_is_clear(
    blocked: np.ndarray,
    a_rc: np.ndarray,
    b_rc: np.ndarray,
    step_cells: float = 0.5,
) -> bool:
    """Line of sight between two cell-space points on a blocked-cell grid.

    Samples the segment every ``step_cells`` cells (and at both ends) and checks every cell the
    samples fall in, plus the cells at half-step offsets so diagonal corner cuts are caught.

    Args:
        blocked: ``(H, W)`` bool.
        a_rc: ``(2,)`` continuous ``(row, col)`` coordinates in cell units (cell ``[r, c]`` spans
            ``[r, r + 1) x [c, c + 1)``).
        b_rc: ``(2,)`` same, the other end.
        step_cells: sampling step along the segment.

    Returns:
        True when no sample touches a blocked cell or leaves the grid.
    """
    a = np.asarray(a_rc, dtype=np.float64)
    b = np.asarray(b_rc, dtype=np.float64)
    return bool(
        segment_is_clear_rc(
            np.ascontiguousarray(blocked, dtype=np.bool_), a[0], a[1], b[0], b[1], step_cells
        )
    )


@njit(cache=True)
def segment_is_clear_rc(blocked, ar, ac, br, bc, step_cells):
    """:func:`segment_is_clear` on scalars, compiled (routing calls it many times per path).

    The samples are those of ``np.linspace(0, 1, n)`` (``k * (1 / (n - 1))``, the last exactly
    1), so the result equals the array formulation's.
    """
    dr = br - ar
    dc = bc - ac
    n = max(int(math.ceil(math.sqrt(dr * dr + dc * dc) / step_cells)) + 1, 2)
    h, w = blocked.shape
    step = 1.0 / (n - 1)
    pr = -1
    pc = -1
    for k in range(n):
        t = 1.0 if k == n - 1 else k * step + 0.0
        r = int(math.floor(ar + t * dr))
        c = int(math.floor(ac + t * dc))
        if r < 0 or c < 0 or r >= h or c >= w:
            return False
        if blocked[r, c]:
            return False
        # consecutive samples in diagonal cells: the segment may graze either side cell
        if k > 0 and abs(r - pr) == 1 and abs(c - pc) == 1:
            if blocked[pr, c] or blocked[r, pc]:
                return False
        pr = r
        pc = c
    return True
