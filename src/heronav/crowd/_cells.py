"""Uniform-grid bucketing of obstacle edges (numba)."""

from __future__ import annotations

import numpy as np
from numba import njit

from heronav.crowd._vec import dist_sq_point_segment, left_of


@njit(cache=True, error_model="numpy")
def build_cell_lists(point, nxt, origin, cell, ncols, nrows, reach):
    """CSR lists: for every cell, the edges within ``reach`` of the cell centre.

    With ``reach = range + cell * sqrt(2) / 2`` a cell's list holds every edge that comes within
    ``range`` of any point of the cell. Cell ``(row, col)`` has index ``row * ncols + col``.
    Each list is sorted by distance to the cell centre, so that for an agent in the cell it is
    nearly sorted by distance to the agent and the kernel's insertion sort has little to move.
    An edge whose supporting line has the whole cell on its left (inner) side is left out: RVO2
    only considers edges that have the agent strictly on their right.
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
            dists = np.empty(counts[ncell])
            fill = counts[:ncell].copy()
        for row in range(nrows):
            cy = origin[1] + (row + 0.5) * cell
            for col in range(ncols):
                cx = origin[0] + (col + 0.5) * cell
                k = row * ncols + col
                x0 = origin[0] + col * cell
                y0 = origin[1] + row * cell
                for e in range(nv):
                    b = nxt[e]
                    ax, ay, bx, by = point[e, 0], point[e, 1], point[b, 0], point[b, 1]
                    lo = min(
                        min(
                            left_of(ax, ay, bx, by, x0, y0), left_of(ax, ay, bx, by, x0 + cell, y0)
                        ),
                        min(
                            left_of(ax, ay, bx, by, x0, y0 + cell),
                            left_of(ax, ay, bx, by, x0 + cell, y0 + cell),
                        ),
                    )
                    if lo >= 1e-9:
                        continue  # every point of the cell is left of the edge: never a neighbour
                    d = dist_sq_point_segment(ax, ay, bx, by, cx, cy)
                    if d < reach_sq:
                        if pass_ == 0:
                            counts[k + 1] += 1
                        else:
                            # insertion by distance to the centre (lists are short)
                            m = fill[k]
                            while m > counts[k] and dists[m - 1] > d:
                                dists[m] = dists[m - 1]
                                items[m] = items[m - 1]
                                m -= 1
                            dists[m] = d
                            items[m] = e
                            fill[k] += 1
    return counts, items
