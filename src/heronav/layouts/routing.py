"""Geodesic distances and paths on the occupancy grid inflated by the body radius (DESIGN.md,
"HERO-Sim": ORCA alone cannot route around furniture, so pedestrians follow geodesic waypoints).

The search is Dijkstra's algorithm on the 8-connected grid with the step costs, neighbour order
and tie-breaking of scikit-image's ``MCP_Geometric`` (``skimage/graph/_mcp.pyx`` and the binary
heap of ``skimage/graph/heap.pyx``), compiled with numba and run on a workspace reused between
queries, so it returns the same distances and the same cell paths as ``MCP_Geometric`` while
skipping its per-query set-up (issue #4: constructing the MCP and clearing its grid-sized
arrays took most of a query). :func:`use_skimage_search` switches back to ``MCP_Geometric``
itself (tests and benchmarks compare the two).
"""

from __future__ import annotations

import math
import threading
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
from numba import njit
from skimage.graph import MCP_Geometric

from heronav.geometry import cell_centres
from heronav.geometry.grids import segment_is_clear_rc
from heronav.layouts.layout import Layout

BODY_RADIUS_M: float = 0.3
"""Pedestrian and robot radius (paper section 6.1)."""
SNAP_RADIUS_M: float = 0.5
"""A start or goal off the inflated free space is moved to the nearest free cell within this."""


LOS_STEP_CELLS: float = 0.1
"""Line-of-sight sampling step: a smoothed segment may graze a blocked cell by less than this."""


class UnreachableError(ValueError):
    """No path exists between the two points on the inflated grid."""


def traversable(layout: Layout, radius_m: float = BODY_RADIUS_M) -> np.ndarray:
    """``(H, W)`` bool: cells where a disc of ``radius_m`` touches no obstacle cell. Cached."""
    key = ("traversable", round(float(radius_m), 6))
    if key not in layout._cache:
        t = layout.clearance_m() >= radius_m
        t.setflags(write=False)
        layout._cache[key] = t
    return layout._cache[key]


def components(layout: Layout, radius_m: float = BODY_RADIUS_M) -> np.ndarray:
    """``(H, W)`` int32 8-connected component id of the inflated free space (0 blocked). Cached."""
    import cv2

    key = ("components", round(float(radius_m), 6))
    if key not in layout._cache:
        _, lab = cv2.connectedComponents(
            traversable(layout, radius_m).astype(np.uint8), connectivity=8
        )
        lab.setflags(write=False)
        layout._cache[key] = lab
    return layout._cache[key]


def _mcp(layout: Layout, radius_m: float) -> MCP_Geometric:
    """A fresh scikit-image ``MCP_Geometric`` over the inflated grid (the reference search)."""
    key = ("costs", round(float(radius_m), 6))
    if key not in layout._cache:
        layout._cache[key] = np.where(traversable(layout, radius_m), 1.0, np.inf)
    return MCP_Geometric(layout._cache[key], fully_connected=True)


# ---------------------------------------------------------------- compiled grid search

_OFFSETS = np.array(
    [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)], dtype=np.int64
)
"""Neighbour order of ``skimage.graph._mcp.make_offsets(2, fully_connected=True)`` (C order over
the 3 x 3 block): the order in which a popped cell relaxes its neighbours."""
_LENGTHS = np.sqrt(np.sum(_OFFSETS.astype(np.float64) ** 2, axis=1))
"""Step lengths in cells, computed as ``MCP.offset_lengths`` (unit sampling)."""

_USE_SKIMAGE = False
_BIN_SCALE = 128
"""Queue bins per unit of cost: a queued cost ``c`` lies in bin ``int(c * _BIN_SCALE)``."""
_N_BINS = 256
"""Bins kept (circularly): more than the ``sqrt(2) * _BIN_SCALE + 2`` a queue's costs span."""
assert _LENGTHS.max() * _BIN_SCALE + 2 < _N_BINS


@contextmanager
def use_skimage_search() -> Iterator[None]:
    """Within the block, search with scikit-image's ``MCP_Geometric`` (a fresh one per query,
    the implementation before the compiled search) instead of the compiled replica.

    For comparisons only: both give the same paths and distances
    (``tests/layouts/test_routing_search.py``).
    """
    global _USE_SKIMAGE
    old, _USE_SKIMAGE = _USE_SKIMAGE, True
    try:
        yield
    finally:
        _USE_SKIMAGE = old


@njit(cache=True, inline="always")
def _bin_unlink(heads, nxt, prv, v, b):
    """Take cell ``v`` out of bin ``b`` of the bucket queue (doubly linked lists per bin)."""
    p = prv[v]
    q = nxt[v]
    if p == -1:
        heads[b] = q
    else:
        nxt[p] = q
    if q != -1:
        prv[q] = p


@njit(cache=True, inline="always")
def _next_bin(heads, cur, mask):
    """The first non-empty bin from ``cur`` on (costs are popped in non-decreasing order):
    ``(cur, cur & mask)``."""
    b = cur & mask
    while heads[b] == -1:
        cur += 1
        b = cur & mask
    return cur, b


@njit(cache=True, inline="always")
def _bin_push(heads, nxt, prv, v, b):
    """Put cell ``v`` at the head of bin ``b`` of the bucket queue."""
    h = heads[b]
    nxt[v] = h
    prv[v] = -1
    if h != -1:
        prv[h] = v
    heads[b] = v


@njit(cache=True)
def _dijkstra(
    blocked,
    off,
    length,
    start,
    end,
    scale,
    max_cost,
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
    """Dijkstra from ``start`` on a padded flat grid; stops once ``end`` is settled (``-1``: never)
    or once the cheapest queued cost times ``scale`` exceeds ``max_cost``.

    The order of operations is that of ``MCP.find_costs`` for ``MCP_Geometric`` (skimage
    ``_mcp.pyx``): pop the cheapest cell and record its cost, stop if it is the end, else relax
    the neighbours in ``off`` order, skipping settled and blocked cells, pushed or lowered only
    when strictly cheaper. Every traversable cell costs 1 (``_mcp``'s cost array), so the step
    cost ``length * 0.5 * (1.0 + 1.0)`` of ``MCP_Geometric._travel_cost`` is ``length`` exactly
    (scaling by 0.5 and by 2 is exact in floating point).

    The queue has the slot semantics of skimage's ``FastUpdateBinaryHeap`` (``heap.pyx``), which
    decide the ties: an entry takes the next free slot when pushed, a lowered entry keeps its
    slot, the popped entry's slot is filled by the last one, and a pop returns the cheapest entry
    with the lowest slot (its tree is descended to the left on equal values). The slots are kept
    as such (``leaf``, ``refs``, ``xref``); the cheapest entry is found through bins of cost
    (a bucket queue, as Dial's algorithm): every queued cell is in the doubly linked list
    (``heads``, ``nxt``, ``prv``) of bin ``int(cost * _BIN_SCALE) % _N_BINS``. Costs are popped
    in non-decreasing order and a queued cost is at most the last popped one plus the longest
    step, so the queue spans fewer than ``_N_BINS`` bins and the first non-empty bin from the
    last popped one holds the cheapest cost; a pop takes, within that bin, the entry of least
    ``(cost, slot)``: the cheapest entry with the lowest slot, as the heap.

    Parameters
    ----------
    blocked : (P,) uint8
        Nonzero on the cells that cannot be entered: the blocked cells of the grid and a padding
        of one cell around it (``MCP`` skips out-of-grid and infinite-cost neighbours alike, so
        no bounds checks are needed). The start itself must be traversable.
    off, length : (8,) int64, (8,) float64
        Flat neighbour offsets and their lengths, in ``_OFFSETS`` order.
    start, end : int
        Flat padded indices.
    scale, max_cost : float
        Cutoff: cells whose cost times ``scale`` exceeds ``max_cost`` are left unsettled. Costs
        are popped in non-decreasing order, so every cell within the cutoff is settled with the
        same value as without it (``inf``: no cutoff).
    cum, back, xref : (>= P,) float64, int8, int32
        Workspace, all ``inf``, ``-2`` and ``-1`` on entry: settled cost, index of the offset
        that reached the cell (``-1`` at the start), slot of a queued cell (``-2`` once the cell
        is settled, so that one read tells a settled neighbour from a queued one).
    leaf, refs : (>= P,) float64, (>= P,) int32
        The slots, ``inf`` and anything on entry: the cost in each slot, the cell in each slot.
    heads, nxt, prv : (_N_BINS,) int32, (>= P,) int32, (>= P,) int32
        The bins, ``heads`` all ``-1`` on entry: first cell of each bin's list, and the next
        and previous cell of a queued cell in its bin (``-1``: none).
    touched : (>= P,) int64
        Receives every cell reached.

    Returns
    -------
    int
        Number of cells written to ``touched``. ``cum``, ``back`` and ``xref`` hold the search
        (reset them on those cells with :func:`_clear`); ``leaf`` and ``heads`` are clean
        again.
    """
    inf = np.inf
    mask = _N_BINS - 1
    back[start] = -1
    leaf[0] = 0.0
    refs[0] = start
    xref[start] = 0
    heads[0] = start
    nxt[start] = -1
    prv[start] = -1
    count = 1
    touched[0] = start
    n_touched = 1
    cur = 0  # bin of the last popped cost (costs are popped in non-decreasing order)
    while count > 0:
        cur, b = _next_bin(heads, cur, mask)
        index = heads[b]
        slot = xref[index]
        cumcost = leaf[slot]
        c = nxt[index]
        while c != -1:  # least (cost, slot) in the bin
            sl = xref[c]
            v = leaf[sl]
            if v < cumcost or (v == cumcost and sl < slot):
                index = c
                slot = sl
                cumcost = v
            c = nxt[c]
        _bin_unlink(heads, nxt, prv, index, b)
        last = count - 1
        xref[refs[last]] = slot
        xref[index] = -1
        leaf[slot] = leaf[last]
        refs[slot] = refs[last]
        leaf[last] = inf
        count -= 1
        if cumcost * scale > max_cost:
            break
        cum[index] = cumcost
        xref[index] = -2  # settled
        if index == end:
            break
        for k in range(8):
            nb = index + off[k]
            if blocked[nb]:
                continue
            s = xref[nb]
            if s == -2:  # settled
                continue
            new_cum = cumcost + length[k]
            if s != -1:
                old = leaf[s]
                if old > new_cum:
                    leaf[s] = new_cum
                    b_old = int(old * _BIN_SCALE) & mask
                    b_new = int(new_cum * _BIN_SCALE) & mask
                    if b_old != b_new:  # move to the new cost's bin
                        _bin_unlink(heads, nxt, prv, nb, b_old)
                        _bin_push(heads, nxt, prv, nb, b_new)
                    back[nb] = k
            else:
                leaf[count] = new_cum
                refs[count] = nb
                xref[nb] = count
                count += 1
                _bin_push(heads, nxt, prv, nb, int(new_cum * _BIN_SCALE) & mask)
                back[nb] = k
                touched[n_touched] = nb
                n_touched += 1
    for s in range(count):
        xref[refs[s]] = -1
        leaf[s] = inf
    for b in range(_N_BINS):
        heads[b] = -1
    return n_touched


@njit(cache=True)
def _clear(cum, back, xref, touched, n_touched):
    """Reset the workspace cells a search reached."""
    for j in range(n_touched):
        t = touched[j]
        cum[t] = np.inf
        back[t] = -2
        xref[t] = -1


@njit(cache=True)
def _trace(back, off, width, end):
    """``(K, 2)`` float64 ``(row, col)`` cells from the start to ``end`` (unpadded), as
    ``MCP.traceback``; ``(0, 2)`` when the search did not reach ``end``."""
    if back[end] == -2:
        return np.empty((0, 2))
    n = 1
    i = end
    while back[i] != -1:
        i -= off[back[i]]
        n += 1
    out = np.empty((n, 2))
    i = end
    for j in range(n - 1, -1, -1):
        out[j, 0] = i // width - 1
        out[j, 1] = i % width - 1
        if j:
            i -= off[back[i]]
    return out


@njit(cache=True)
def _field(cum, h, w, scale):
    """``(h, w)`` settled costs of the padded flat workspace times ``scale``."""
    out = np.empty((h, w))
    wp = w + 2
    for r in range(h):
        for c in range(w):
            out[r, c] = cum[(r + 1) * wp + c + 1] * scale
    return out


class _Workspace(threading.local):
    """Per-thread search arrays, grown to the largest grid searched so far."""

    def __init__(self) -> None:
        self.size = 0
        self._grow(1)

    def _grow(self, size: int) -> None:
        self.size = size
        self.cum = np.full(size, np.inf)
        self.back = np.full(size, -2, dtype=np.int8)
        self.xref = np.full(size, -1, dtype=np.int32)
        self.touched = np.empty(size, dtype=np.int64)
        self.leaf = np.full(size, np.inf)
        self.refs = np.empty(size, dtype=np.int32)
        self.heads = np.full(_N_BINS, -1, dtype=np.int32)
        self.nxt = np.empty(size, dtype=np.int32)
        self.prv = np.full(size, -1, dtype=np.int32)  # never -2 outside a search (_within)

    def fit(self, size: int) -> _Workspace:
        if size > self.size:
            self._grow(size)
        return self


_WORK = _Workspace()


class _Grid:
    """The inflated grid of one ``(layout, radius)`` as the search reads it (read-only; the
    search state lives in the per-thread workspace).

    Attributes
    ----------
    closed : (P,) uint8
        1 on blocked cells and on a one-cell padding around the grid, flat, C order.
    off : (8,) int64
        Flat neighbour offsets in ``_OFFSETS`` order.
    blocked : (H, W) bool
        Blocked cells (line of sight).
    blocked_sum : (H + 1, W + 1) int64
        Its summed-area table: ``blocked_sum[r, c]`` counts the blocked cells above and left of
        ``(r, c)`` (:func:`_box_is_free`).
    free, labels : (H, W) bool, (H, W) int32
        :func:`traversable` and :func:`components` of the layout at the radius.
    frame : (4,) float64
        Origin x, origin y, resolution and the snapping reach in cells
        (``ceil(SNAP_RADIUS_M / resolution)``), as :func:`_snap` reads them.

    Args:
        layout: the layout.
        radius_m: body radius the grid is inflated by.
        blocked_sum: the summed-area table when known (the layout cache stores it).
    """

    def __init__(
        self, layout: Layout, radius_m: float, blocked_sum: np.ndarray | None = None
    ) -> None:
        free = traversable(layout, radius_m)
        self.h, self.w = free.shape
        self.wp = self.w + 2
        pad = np.ones((self.h + 2, self.wp), dtype=np.uint8)
        pad[1:-1, 1:-1] = ~free
        self.closed = pad.ravel()
        self.off = _OFFSETS[:, 0] * self.wp + _OFFSETS[:, 1]
        self.blocked = np.ascontiguousarray(~free)
        if blocked_sum is None:
            blocked_sum = np.zeros((self.h + 1, self.w + 1), dtype=np.int64)
            blocked_sum[1:, 1:] = self.blocked.cumsum(axis=0).cumsum(axis=1)
        self.blocked_sum = blocked_sum
        self.free = free
        self.labels = components(layout, radius_m)
        res = float(layout.resolution_m)
        reach = int(np.ceil(SNAP_RADIUS_M / layout.resolution_m))
        self.frame = np.array([layout.origin_m[0], layout.origin_m[1], res, reach], np.float64)
        for a in (self.closed, self.off, self.blocked, self.blocked_sum, self.frame):
            a.setflags(write=False)

    def flat(self, rc: np.ndarray) -> int:
        return int((rc[0] + 1) * self.wp + rc[1] + 1)

    def search(
        self,
        start_rc: np.ndarray,
        end_rc: np.ndarray | None,
        scale: float = 1.0,
        max_cost: float = np.inf,
    ) -> tuple[_Workspace, int]:
        ws = _WORK.fit(self.closed.shape[0])
        end = -1 if end_rc is None else self.flat(end_rc)
        n = _dijkstra(
            self.closed,
            self.off,
            _LENGTHS,
            self.flat(start_rc),
            end,
            float(scale),
            float(max_cost),
            ws.cum,
            ws.back,
            ws.xref,
            ws.leaf,
            ws.refs,
            ws.heads,
            ws.nxt,
            ws.prv,
            ws.touched,
        )
        return ws, n


def _grid(layout: Layout, radius_m: float) -> _Grid:
    key = ("search_grid", round(float(radius_m), 6))
    if key not in layout._cache:
        layout._cache[key] = _Grid(layout, radius_m)
    return layout._cache[key]


def _path_cells(layout: Layout, s: np.ndarray, g: np.ndarray, radius_m: float) -> np.ndarray:
    """``(K, 2)`` float64 cells of the least-cost path from cell ``s`` to cell ``g``
    (connected), as ``MCP_Geometric.find_costs([s], [g])`` then ``traceback(g)``."""
    if _USE_SKIMAGE:
        mcp = _mcp(layout, radius_m)
        mcp.find_costs([tuple(s)], [tuple(g)])
        return np.asarray(mcp.traceback(tuple(g)), dtype=np.float64)
    grid = _grid(layout, radius_m)
    ws, n = grid.search(s, g)
    try:
        cells = _trace(ws.back, grid.off, grid.wp, grid.flat(g))
    finally:
        _clear(ws.cum, ws.back, ws.xref, ws.touched, n)
    if not len(cells):
        raise UnreachableError(f"{layout.name}: cell {tuple(g)} is not reachable from {tuple(s)}")
    return cells


@njit(cache=True)
def _slice_stop(stop, n):
    """Where a slice ``[start:stop]`` of a length-``n`` axis ends (Python semantics)."""
    if stop < 0:
        stop += n
        return stop if stop > 0 else 0
    return stop if stop < n else n


@njit(cache=True)
def _snap(free, x, y, frame):
    """:func:`snap_to_free` on scalars: ``(row, col)``, ``(-1, -1)`` when nothing is in reach.

    The cell is ``floor((p - origin) / resolution)`` as :func:`world_to_cell`; off the free space,
    the window ``free[r - k : r + k + 1, c - k : c + k + 1]`` (starts clipped at 0, Python slice
    ends) is scanned in row-major order (``np.nonzero``'s) for the first smallest squared
    integer distance (``np.argmin``'s).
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


def snap_to_free(layout: Layout, xy: np.ndarray, radius_m: float = BODY_RADIUS_M) -> np.ndarray:
    """The ``(row, col)`` of the inflated-free cell nearest to ``xy`` (within ``SNAP_RADIUS_M``).

    Raises:
        UnreachableError: when no free cell is that close.
    """
    p = np.asarray(xy, dtype=np.float64)
    if p.shape != (2,):
        raise ValueError(f"xy: expected one point (x, y) of shape (2,), got shape {p.shape}")
    grid = _grid(layout, radius_m)
    r, c = _snap(grid.free, p[0], p[1], grid.frame)
    if r < 0:
        raise UnreachableError(_far_message(xy))
    return np.array([r, c], dtype=np.int64)


def _far_message(xy: np.ndarray) -> str:
    return f"point {tuple(np.round(xy, 3))} is not within {SNAP_RADIUS_M} m of free space"


def geodesic_distance_field(
    layout: Layout,
    start_xy: np.ndarray,
    radius_m: float = BODY_RADIUS_M,
    *,
    max_m: float = np.inf,
) -> np.ndarray:
    """Geodesic distance (metres, 8-connected grid) from ``start_xy`` to every cell.

    Args:
        layout: the layout.
        start_xy: ``(2,)`` world start (snapped onto the inflated free space).
        radius_m: body radius the grid is inflated by.
        max_m: the search stops beyond this distance: farther cells are ``inf``, nearer ones
            get exactly the values of the full field.

    Returns:
        ``(H, W)`` float64, ``inf`` where unreachable (or farther than ``max_m``).
    """
    if not max_m >= 0:
        raise ValueError(f"max_m: {max_m} is not a non-negative distance")
    s = snap_to_free(layout, start_xy, radius_m)
    if _USE_SKIMAGE:
        mcp = _mcp(layout, radius_m)
        costs, _ = mcp.find_costs([tuple(s)])
        d = np.asarray(costs) * layout.resolution_m
        d[d > max_m] = np.inf
        return d
    grid = _grid(layout, radius_m)
    ws, n = grid.search(s, None, layout.resolution_m, max_m)
    try:
        return _field(ws.cum, grid.h, grid.w, layout.resolution_m)
    finally:
        _clear(ws.cum, ws.back, ws.xref, ws.touched, n)


@njit(cache=True)
def _within(closed, off, length, labels, start_r, start_c, label, cells, scale, min_m, max_m,
            cum, heads, nxt, prv, touched):  # fmt: skip
    """The rows of ``cells`` ``(F, 2)`` whose geodesic distance from cell ``(start_r, start_c)``
    lies in ``[min_m, max_m]``, in component ``label``, and their distances: what
    :func:`geodesic_distance_field` with ``max_m`` gives at those cells, in one call.

    The distances are those of the field bit for bit, though the cells are settled in another
    order. Each is ``min`` over neighbours ``u`` of ``cum[u] + length`` in floating point
    (strict improvements, as :func:`_dijkstra`); a neighbour that is not settled first has a
    cost at least that of the cell and adds a step of at least 1, so it never gives the
    minimum, and the costs are that minimum's unique fixed point whatever the order of
    settling. So the queue is Dial's bucket queue without slots: a cell is taken from the
    first non-empty bin of width ``1 / _BIN_SCALE`` (every cell of it has its final cost,
    since a step costs at least 1), and no tie needs breaking. Cells beyond ``max_m`` are
    taken but not expanded.

    Parameters
    ----------
    closed, off, length, labels :
        The grid (:class:`_Grid`) and the step lengths.
    start_r, start_c, label : int
        The start cell and the component the cells must be in.
    cells : (F, 2) int64
        Candidate ``(row, col)`` cells (unpadded).
    scale, min_m, max_m : float
        Metres per unit of cost and the distance range.
    cum, heads, nxt, prv, touched :
        Workspace of :meth:`_Grid.search` (``cum`` all ``inf``, ``heads`` all ``-1`` and no
        ``prv`` equal to ``-2`` on entry; so again on return).

    Returns
    -------
    index : (K,) int64
        The rows of ``cells`` in range, in order.
    dist : (K,) float64
        Their distances in metres.
    """
    inf = np.inf
    mask = _N_BINS - 1
    wp = labels.shape[1] + 2
    start = (start_r + 1) * wp + start_c + 1
    cum[start] = 0.0
    heads[0] = start
    nxt[start] = -1
    prv[start] = -1
    touched[0] = start
    n_touched = 1
    count = 1
    cur = 0
    # prv[c] == -2 marks a cell taken from the queue (settled, or beyond max_m)
    while count > 0:
        cur, b = _next_bin(heads, cur, mask)
        u = heads[b]
        _bin_unlink(heads, nxt, prv, u, b)  # the head: its prv is -1
        prv[u] = -2
        count -= 1
        cu = cum[u]
        if cu * scale > max_m:
            continue
        for k in range(8):
            v = u + off[k]
            if closed[v] or prv[v] == -2:
                continue
            nc = cu + length[k]
            old = cum[v]
            if not nc < old:
                continue
            b_new = int(nc * _BIN_SCALE) & mask
            if old == inf:
                touched[n_touched] = v
                n_touched += 1
                count += 1
            else:
                b_old = int(old * _BIN_SCALE) & mask
                if b_old == b_new:
                    cum[v] = nc
                    continue
                _bin_unlink(heads, nxt, prv, v, b_old)
            _bin_push(heads, nxt, prv, v, b_new)
            cum[v] = nc
    index = np.empty(cells.shape[0], dtype=np.int64)
    dist = np.empty(cells.shape[0])
    n = 0
    for j in range(cells.shape[0]):
        r = cells[j, 0]
        c = cells[j, 1]
        d = cum[(r + 1) * wp + c + 1] * scale
        if d <= max_m and d >= min_m and d < inf and labels[r, c] == label:
            index[n] = j
            dist[n] = d
            n += 1
    for j in range(n_touched):
        cum[touched[j]] = inf
        prv[touched[j]] = -1
    return index[:n], dist[:n]


def distances_within(
    layout: Layout,
    start_xy: np.ndarray,
    cells: np.ndarray,
    radius_m: float = BODY_RADIUS_M,
    min_m: float = 0.0,
    max_m: float = np.inf,
    *,
    component: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The rows of ``cells`` (``(F, 2)`` ``(row, col)``) whose geodesic distance from
    ``start_xy`` lies in ``[min_m, max_m]`` and whose component of the inflated grid is
    ``component`` (default: the start's), and those distances: exactly
    ``geodesic_distance_field(layout, start_xy, radius_m, max_m=max_m)`` read at ``cells``
    and filtered, without building the field (:func:`_within`).

    Returns:
        ``(index, dist)``: int64 rows of ``cells`` in order, float64 metres.
    """
    if not max_m >= 0:
        raise ValueError(f"max_m: {max_m} is not a non-negative distance")
    s = snap_to_free(layout, start_xy, radius_m)
    cells = np.ascontiguousarray(cells, dtype=np.int64).reshape(-1, 2)
    lab = components(layout, radius_m)
    label = int(lab[s[0], s[1]]) if component is None else int(component)
    if _USE_SKIMAGE:
        d = geodesic_distance_field(layout, start_xy, radius_m, max_m=max_m)
        d = d[cells[:, 0], cells[:, 1]]
        ok = (d >= min_m) & (d <= max_m) & np.isfinite(d)
        ok &= lab[cells[:, 0], cells[:, 1]] == label
        idx = np.flatnonzero(ok)
        return idx, d[idx]
    grid = _grid(layout, radius_m)
    ws = _WORK.fit(grid.closed.shape[0])
    return _within(
        grid.closed,
        grid.off,
        _LENGTHS,
        grid.labels,
        int(s[0]),
        int(s[1]),
        label,
        cells,
        float(layout.resolution_m),
        float(min_m),
        float(max_m),
        ws.cum,
        ws.heads,
        ws.nxt,
        ws.prv,
        ws.touched,
    )


def goal_distance_field(layout: Layout, goal_xy: np.ndarray, body_radius_m: float) -> np.ndarray:
    """:func:`geodesic_distance_field` from a goal for a body of ``body_radius_m``, on the grid
    inflated by that radius less one cell, so that every pose the body can stand on (clearance
    at least its radius) has a value (the HERO lookahead's geodesic goal distance and the
    clairvoyant search's pruning)."""
    radius = max(body_radius_m - layout.resolution_m, 0.0)
    return geodesic_distance_field(layout, goal_xy, radius)


@njit(cache=True)
def _smooth(blocked, cells, step_cells):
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


_OK, _START_FAR, _GOAL_FAR, _APART, _UNREACHED = 0, 1, 2, 3, 4
"""Status codes of :func:`_paths` (errors in the order :func:`geodesic_path` raises them)."""


@njit(cache=True)
def _paths(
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
    """:func:`geodesic_path` for each row of ``starts`` / ``goals`` ``(M, 2)`` in one call.

    Per pair: snap both ends (:func:`_snap`), compare their components, search from the start
    cell to the goal cell (:func:`_dijkstra`), trace the cells (:func:`_trace`), reset the
    workspace (:func:`_clear`), string-pull (:func:`_smooth`) and write the kept cells' centres
    (``origin + ((col, row) + 0.5) * resolution`` as ``cell_centres``) with the start and goal
    themselves at the ends (a single kept cell gives ``[start, goal]``). The workspace arrays
    are those of :meth:`_Grid.search`.

    Where the box spanned by the two cells is free (``blocked_sum``, :func:`_box_is_free`) the
    route is ``[start, goal]`` without a search, and is exactly what the search gives: every
    least-cost path on the 8-connected grid is monotone in rows and columns (a step against
    the direction adds at least ``2 (sqrt 2 - 1)`` to the cost), so it stays in the box, and
    every sight line between two cells of the free box samples only cells of the box
    (:func:`segment_is_clear_rc`), so the string pulling keeps only the first and last cell.

    Returns
    -------
    points : (T, 2) float64
        The waypoints of every pair that has a path, concatenated.
    counts : (M,) int64
        Waypoints per pair (0 without a path).
    status : (M,) int64
        ``_OK`` or the reason there is no path.
    """
    m = starts.shape[0]
    counts = np.zeros(m, dtype=np.int64)
    status = np.zeros(m, dtype=np.int64)
    buf = np.empty((8 * m + 8, 2))
    n_buf = 0
    wp = free.shape[1] + 2
    ox, oy, res = frame[0], frame[1], frame[2]
    for q in range(m):
        sr, sc = _snap(free, starts[q, 0], starts[q, 1], frame)
        if sr < 0:
            status[q] = _START_FAR
            continue
        gr, gc = _snap(free, goals[q, 0], goals[q, 1], frame)
        if gr < 0:
            status[q] = _GOAL_FAR
            continue
        if labels[sr, sc] != labels[gr, gc]:
            status[q] = _APART
            continue
        if _box_is_free(blocked_sum, sr, sc, gr, gc):  # the route is [start, goal]
            cells = np.empty((0, 2))
            keep = np.empty(0, dtype=np.int64)
        else:
            end = (gr + 1) * wp + gc + 1
            n = _dijkstra(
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
            cells = _trace(back, off, wp, end)
            _clear(cum, back, xref, touched, n)
            if cells.shape[0] == 0:
                status[q] = _UNREACHED
                continue
            keep = _smooth(blocked, cells, step_cells)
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


def geodesic_paths(
    layout: Layout,
    starts_xy: np.ndarray,
    goals_xy: np.ndarray,
    radius_m: float = BODY_RADIUS_M,
) -> list[np.ndarray | UnreachableError]:
    """:func:`geodesic_path` for each row of ``starts_xy`` / ``goals_xy`` ``(M, 2)``, in one
    compiled call (the routes of an episode's pedestrians; issue #4).

    Returns:
        Per pair the ``(K, 2)`` waypoints, or the ``UnreachableError`` that
        :func:`geodesic_path` would raise for it.
    """
    starts = np.ascontiguousarray(starts_xy, dtype=np.float64).reshape(-1, 2)
    goals = np.ascontiguousarray(goals_xy, dtype=np.float64).reshape(-1, 2)
    if _USE_SKIMAGE:
        out: list[np.ndarray | UnreachableError] = []
        for s, g in zip(starts, goals, strict=True):
            try:
                out.append(_geodesic_path_reference(layout, s, g, radius_m))
            except UnreachableError as e:
                out.append(e)
        return out
    grid = _grid(layout, radius_m)
    ws = _WORK.fit(grid.closed.shape[0])
    pts, counts, status = _paths(
        grid.free,
        grid.labels,
        grid.closed,
        grid.off,
        _LENGTHS,
        grid.blocked,
        grid.blocked_sum,
        grid.frame,
        starts,
        goals,
        LOS_STEP_CELLS,
        ws.cum,
        ws.back,
        ws.xref,
        ws.leaf,
        ws.refs,
        ws.heads,
        ws.nxt,
        ws.prv,
        ws.touched,
    )
    out = []
    o = 0
    for q, (n, st) in enumerate(zip(counts.tolist(), status.tolist(), strict=True)):
        if st == _OK:
            out.append(pts[o : o + n])
            o += n
        else:
            out.append(_unreachable(layout, st, starts[q], goals[q], radius_m))
    return out


def _unreachable(
    layout: Layout, status: int, start_xy: np.ndarray, goal_xy: np.ndarray, radius_m: float
) -> UnreachableError:
    """The error :func:`geodesic_path` raises for a ``_paths`` status."""
    if status == _START_FAR:
        return UnreachableError(_far_message(start_xy))
    if status == _GOAL_FAR:
        return UnreachableError(_far_message(goal_xy))
    if status == _APART:
        return UnreachableError(
            f"{layout.name}: goal {tuple(np.round(goal_xy, 3))} is not reachable from "
            f"{tuple(np.round(start_xy, 3))} with radius {radius_m} m"
        )
    s = snap_to_free(layout, start_xy, radius_m)
    g = snap_to_free(layout, goal_xy, radius_m)
    return UnreachableError(f"{layout.name}: cell {tuple(g)} is not reachable from {tuple(s)}")


def geodesic_path(
    layout: Layout,
    start_xy: np.ndarray,
    goal_xy: np.ndarray,
    radius_m: float = BODY_RADIUS_M,
) -> np.ndarray:
    """Shortest path on the inflated grid, smoothed by line of sight (DESIGN.md, "HERO-Sim").

    Args:
        layout: the layout.
        start_xy: ``(2,)`` world start.
        goal_xy: ``(2,)`` world goal.
        radius_m: body radius the grid is inflated by.

    Returns:
        ``(K, 2)`` waypoints in world metres, ``K >= 2``: the start, the turning points, the goal.
        Every segment between consecutive waypoints keeps ``radius_m`` from obstacle cells
        (line of sight on the inflated grid, sampled every ``LOS_STEP_CELLS``), except the
        first and last where the start or goal
        had to be snapped onto it.

    Raises:
        UnreachableError: when start and goal are in different components.
    """
    (out,) = geodesic_paths(layout, start_xy, goal_xy, radius_m)
    if isinstance(out, UnreachableError):
        raise out
    return out


def _geodesic_path_reference(
    layout: Layout,
    start_xy: np.ndarray,
    goal_xy: np.ndarray,
    radius_m: float = BODY_RADIUS_M,
) -> np.ndarray:
    """:func:`geodesic_path` composed of the separate steps (the search of :func:`_path_cells`,
    so ``MCP_Geometric`` under :func:`use_skimage_search`): what :func:`_paths` fuses."""
    s = snap_to_free(layout, start_xy, radius_m)
    g = snap_to_free(layout, goal_xy, radius_m)
    lab = components(layout, radius_m)
    if lab[s[0], s[1]] != lab[g[0], g[1]]:
        raise UnreachableError(
            f"{layout.name}: goal {tuple(np.round(goal_xy, 3))} is not reachable from "
            f"{tuple(np.round(start_xy, 3))} with radius {radius_m} m"
        )
    cells = _path_cells(layout, s, g, radius_m)
    keep = _smooth(_grid(layout, radius_m).blocked, cells, LOS_STEP_CELLS)
    pts = cell_centres(cells[keep], layout.origin_m, layout.resolution_m)
    pts[0] = start_xy
    if len(pts) == 1:
        pts = np.vstack([pts, pts])
    pts[-1] = goal_xy
    return pts


def path_length(waypoints: np.ndarray) -> float:
    """Polyline length of ``(K, 2)`` waypoints."""
    return float(np.linalg.norm(np.diff(waypoints, axis=0), axis=1).sum())
