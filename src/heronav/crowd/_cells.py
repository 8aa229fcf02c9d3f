"""Uniform-grid bucketing of obstacle edges (numba)."""

from __future__ import annotations

import numpy as np
from numba import njit

from heronav.crowd._vec import dist_sq_point_segment


@njit(cache=True, error_model="numpy")
def build_cell_lists(point, nxt, origin, cell, ncols, nrows, reach):
    """CSR lists: for every cell, the edges within ``reach`` of the cell centre.

    With ``reach = range + cell * sqrt(2) / 2`` a cell's list holds every edge that comes within
    ``range`` of any point of the cell. Cell ``(row, col)`` has index ``row * ncols + col``.
    """
    nv = point.shape[0]
    ncell = ncols * nrows
    reach_sq = reach * reach
    counts = np.zeros(ncell + 1, dtype=np.int64)
    for pass_ in range(2):
        if pass_ == 1:
            for k in range(ncell):
                counts[k + 1] += counts[k]
            items = np.empty(counts[ncell], dtype=np.int64)
            fill = counts[:ncell].copy()
        for row in range(nrows):
            cy = origin[1] + (row + 0.5) * cell
            for col in range(ncols):
                cx = origin[0] + (col + 0.5) * cell
                k = row * ncols + col
                for e in range(nv):
                    b = nxt[e]
                    d = dist_sq_point_segment(
                        point[e, 0], point[e, 1], point[b, 0], point[b, 1], cx, cy
                    )
                    if d < reach_sq:
                        if pass_ == 0:
                            counts[k + 1] += 1
                        else:
                            items[fill[k]] = e
                            fill[k] += 1
    return counts, items
