"""Grid helpers: world <-> cell conversion, clearance and line of sight.

Frame (DESIGN.md, "Data model"): cell ``[row, col]`` covers the square
``origin + (col, row) * res`` to ``origin + (col + 1, row + 1) * res``; its centre is at
``origin + (col + 0.5, row + 0.5) * res``, so the row index grows with y.
"""

from __future__ import annotations

import cv2
import numpy as np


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
    n = int(np.ceil(np.linalg.norm(b - a) / step_cells)) + 1
    t = np.linspace(0.0, 1.0, max(n, 2))[:, None]
    idx = np.floor(a + t * (b - a)).astype(np.int64)
    h, w = blocked.shape
    if (idx < 0).any() or (idx[:, 0] >= h).any() or (idx[:, 1] >= w).any():
        return False
    if blocked[idx[:, 0], idx[:, 1]].any():
        return False
    # Consecutive samples in diagonal cells: the segment also crosses one of the two side cells.
    diag = (np.abs(np.diff(idx, axis=0)) == 1).all(axis=1)
    if diag.any():
        # Conservative: either side cell blocked means the segment may graze its corner.
        p, q = idx[:-1][diag], idx[1:][diag]
        if blocked[p[:, 0], q[:, 1]].any() or blocked[q[:, 0], p[:, 1]].any():
            return False
    return True
