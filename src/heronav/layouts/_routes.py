"""The compiled route kernels of ``heronav.layouts.routing``: snapping a point onto the inflated
free space (:func:`snap`), line-of-sight string pulling of a cell path (:func:`smooth`), and the
routes of many start/goal pairs in one call (:func:`paths`: snap, search with
``_search.dijkstra``, trace, string-pull, waypoints), with the free-box shortcut that skips the
search where the route is a straight segment.

Kernels on arrays only; ``routing`` reads the grid and the workspace from the layout.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from heronav.geometry.grids import segment_is_clear_rc
from heronav.layouts._search import clear, dijkstra, trace


@njit(cache=True)
def _slice_stop(stop, n):
    """Where a slice ``[start:stop]`` of a length-``n`` axis ends (Python semantics)."""
    if stop < 0:
        stop += n
        return stop if stop > 0 else 0
    return stop if stop < n else n


@njit(cache=True)
def snap(free, x, y, frame):
    """``routing.snap_to_free`` on scalars: ``(row, col)``, ``(-1, -1)`` when nothing is in reach.

    The cell is ``floor((p - origin) / resolution)`` as ``heronav.geometry.world_to_cell``; off
    the free space, the window ``free[r - k : r + k + 1, c - k : c + k + 1]`` (starts clipped
    at 0, Python slice ends) is scanned in row-major order (``np.nonzero``'s) for the first
    smallest squared integer distance (``np.argmin``'s).
    """
    h, w = free.shape
    res = frame[2]
    k = int(frame[3])
    r = int(math.floor((y - frame[1]) / res))
    c = int(math.floor((x - frame[0]) / res))
    if 0 <= r < h and 0 <= c < w and free[r, c]:
        return r, c
    r0, c0 = max(r - k, 0), max(c - k, 0)
    r1, c1 = _slice_stop(r + k + 1, h), _slice_stop(c + k + 1, w)
    best_r, best_c, best_d = -1, -1, 0
    for rr in range(r0, r1):
        for cc in range(c0, c1):
            if free[rr, cc]:
                d = (rr - r) * (rr - r) + (cc - c) * (cc - c)
                if best_r < 0 or d < best_d:
                    best_r, best_c, best_d = rr, cc, d
    return best_r, best_c


@njit(cache=True)
def smooth(blocked, cells, step_cells):
    """Greedy line-of-sight string pulling over a cell path; returns kept indices."""
    n = cells.shape[0]
    keep = np.empty(n, dtype=np.int64)
    keep[0] = 0
    n_keep = 1
    i = 0
    while i < n - 1:
        lo, hi = i + 1, n - 1
        # Furthest visible cell by binary search, then verified (visibility is not monotone).
        best = lo
        ar = cells[i, 0] + 0.5
        ac = cells[i, 1] + 0.5
        while lo <= hi:
            mid = (lo + hi) // 2
            if segment_is_clear_rc(
                blocked, ar, ac, cells[mid, 0] + 0.5, cells[mid, 1] + 0.5, step_cells
            ):
                best, lo = mid, mid + 1
            else:
                hi = mid - 1
        j = best
        while j > i + 1 and not segment_is_clear_rc(
            blocked, ar, ac, cells[j, 0] + 0.5, cells[j, 1] + 0.5, step_cells
        ):
            j -= 1
        keep[n_keep] = j
        n_keep += 1
        i = j
    return keep[:n_keep]


@njit(cache=True, inline="always")
def _box_is_free(blocked_sum, r0, c0, r1, c1):
    """Whether no cell of the box spanned by cells ``(r0, c0)`` and ``(r1, c1)`` is blocked."""
    ra, rb = min(r0, r1), max(r0, r1) + 1
    ca, cb = min(c0, c1), max(c0, c1) + 1
    n = blocked_sum[rb, cb] - blocked_sum[ra, cb] - blocked_sum[rb, ca] + blocked_sum[ra, ca]
    return n == 0


OK, START_FAR, GOAL_FAR, APART, UNREACHED = 0, 1, 2, 3, 4
"""Status codes of :func:`paths` (errors in the order ``routing.geodesic_path`` raises them)."""


@njit(cache=True)
def paths(
    free,
    labels,
    closed,
    off,
    length,
    blocked,
    blocked_sum,
    frame,
    starts,
    goals,
    step_cells,
    cum,
    back,
    xref,
    leaf,
    refs,
    heads,
    nxt,
    prv,
    touched,
):
    """``routing.geodesic_path`` for each row of ``starts`` / ``goals`` ``(M, 2)`` in one call.

    Per pair: snap both ends (:func:`snap`), compare their components, search from the start
    cell to the goal cell (:func:`dijkstra`), trace the cells (:func:`trace`), reset the
    workspace (:func:`clear`), string-pull (:func:`smooth`) and write the kept cells' centres
    (``origin + ((col, row) + 0.5) * resolution`` as ``cell_centres``) with the start and goal
    themselves at the ends (a single kept cell gives ``[start, goal]``). The workspace arrays
    are those of ``routing._Grid.search``.

    Where the box spanned by the two cells is free (``blocked_sum``, :func:`_box_is_free`) the
    route is ``[start, goal]`` without a search, and is exactly what the search gives: every
    least-cost path on the 8-connected grid is monotone in rows and columns (a step against
    the direction adds at least ``2 (sqrt 2 - 1)`` to the cost), so it stays in the box, and
    every sight line between two cells of the free box samples only cells of the box
    (``segment_is_clear_rc``), so the string pulling keeps only the first and last cell.

    Returns
    -------
    points : (T, 2) float64
        The waypoints of every pair that has a path, concatenated.
    counts : (M,) int64
        Waypoints per pair (0 without a path).
    status : (M,) int64
        ``OK`` or the reason there is no path.
    """
    m = starts.shape[0]
    counts = np.zeros(m, dtype=np.int64)
    status = np.zeros(m, dtype=np.int64)
    buf = np.empty((8 * m + 8, 2))
    n_buf = 0
    wp = free.shape[1] + 2
    ox, oy, res = frame[0], frame[1], frame[2]
    for q in range(m):
        sr, sc = snap(free, starts[q, 0], starts[q, 1], frame)
        if sr < 0:
            status[q] = START_FAR
            continue
        gr, gc = snap(free, goals[q, 0], goals[q, 1], frame)
        if gr < 0:
            status[q] = GOAL_FAR
            continue
        if labels[sr, sc] != labels[gr, gc]:
            status[q] = APART
            continue
        if _box_is_free(blocked_sum, sr, sc, gr, gc):  # the route is [start, goal]
            cells = np.empty((0, 2))
            keep = np.empty(0, dtype=np.int64)
        else:
            end = (gr + 1) * wp + gc + 1
            n = dijkstra(
                closed,
                off,
                length,
                (sr + 1) * wp + sc + 1,
                end,
                1.0,
                np.inf,
                cum,
                back,
                xref,
                leaf,
                refs,
                heads,
                nxt,
                prv,
                touched,
            )
            cells = trace(back, off, wp, end)
            clear(cum, back, xref, touched, n)
            if cells.shape[0] == 0:
                status[q] = UNREACHED
                continue
            keep = smooth(blocked, cells, step_cells)
        k = keep.shape[0]
        n_pts = max(k, 2)
        if n_buf + n_pts > buf.shape[0]:
            grown = np.empty((2 * (n_buf + n_pts), 2))
            grown[:n_buf] = buf[:n_buf]
            buf = grown
        for j in range(k):
            buf[n_buf + j, 0] = ox + (cells[keep[j], 1] + 0.5) * res
            buf[n_buf + j, 1] = oy + (cells[keep[j], 0] + 0.5) * res
        buf[n_buf, 0] = starts[q, 0]
        buf[n_buf, 1] = starts[q, 1]
        buf[n_buf + n_pts - 1, 0] = goals[q, 0]
        buf[n_buf + n_pts - 1, 1] = goals[q, 1]
        counts[q] = n_pts
        n_buf += n_pts
    return buf[:n_buf], counts, status
