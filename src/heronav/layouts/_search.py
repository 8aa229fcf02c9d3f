"""The compiled grid search behind ``heronav.layouts.routing``: Dijkstra's algorithm on a padded,
flat 8-connected grid with the step costs, neighbour order and tie-breaking of scikit-image's
``MCP_Geometric`` (``skimage/graph/_mcp.pyx`` and the binary heap of ``skimage/graph/heap.pyx``),
so that it returns the same distances and the same cell paths (:func:`dijkstra`, read out by
:func:`trace` and :func:`field`), the start/goal distances of a set of cells in one call
(:func:`within`), and the per-thread workspace the searches run on (:class:`Workspace`), reused
between queries: only the cells a search reached are reset (:func:`clear`).

Kernels on arrays only; ``routing`` builds the grids from layouts. The reference search is
``heronav.layouts.routing_reference``.
"""

from __future__ import annotations

import threading

import numpy as np
from numba import njit

OFFSETS = np.array(
    [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)], dtype=np.int64
)
"""Neighbour order of ``skimage.graph._mcp.make_offsets(2, fully_connected=True)`` (C order over
the 3 x 3 block): the order in which a popped cell relaxes its neighbours."""
LENGTHS = np.sqrt(np.sum(OFFSETS.astype(np.float64) ** 2, axis=1))
"""Step lengths in cells, computed as ``MCP.offset_lengths`` (unit sampling)."""

_BIN_SCALE = 128
"""Queue bins per unit of cost: a queued cost ``c`` lies in bin ``int(c * _BIN_SCALE)``."""
_N_BINS = 256
"""Bins kept (circularly): more than the ``sqrt(2) * _BIN_SCALE + 2`` a queue's costs span."""
assert LENGTHS.max() * _BIN_SCALE + 2 < _N_BINS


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
def dijkstra(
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
    when strictly cheaper. Every traversable cell costs 1 (the cost array of
    ``routing_reference.mcp``), so the step cost ``length * 0.5 * (1.0 + 1.0)`` of
    ``MCP_Geometric._travel_cost`` is ``length`` exactly (scaling by 0.5 and by 2 is exact in
    floating point).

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
        Flat neighbour offsets and their lengths, in ``OFFSETS`` order.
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
        (reset them on those cells with :func:`clear`); ``leaf`` and ``heads`` are clean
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
def clear(cum, back, xref, touched, n_touched):
    """Reset the workspace cells a search reached."""
    for j in range(n_touched):
        t = touched[j]
        cum[t] = np.inf
        back[t] = -2
        xref[t] = -1


@njit(cache=True)
def trace(back, off, width, end):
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
def field(cum, h, w, scale):
    """``(h, w)`` settled costs of the padded flat workspace times ``scale``."""
    out = np.empty((h, w))
    wp = w + 2
    for r in range(h):
        for c in range(w):
            out[r, c] = cum[(r + 1) * wp + c + 1] * scale
    return out


class Workspace(threading.local):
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
        self.prv = np.full(size, -1, dtype=np.int32)  # never -2 outside a search (within)

    def fit(self, size: int) -> Workspace:
        if size > self.size:
            self._grow(size)
        return self


WORK = Workspace()


@njit(cache=True)
def within(closed, off, length, labels, start_r, start_c, label, cells, scale, min_m, max_m,
            cum, heads, nxt, prv, touched):  # fmt: skip
    """The rows of ``cells`` ``(F, 2)`` whose geodesic distance from cell ``(start_r, start_c)``
    lies in ``[min_m, max_m]``, in component ``label``, and their distances: what
    :func:`routing.geodesic_distance_field` with ``max_m`` gives at those cells, in one call.

    The distances are those of the field bit for bit, though the cells are settled in another
    order. Each is ``min`` over neighbours ``u`` of ``cum[u] + length`` in floating point
    (strict improvements, as :func:`dijkstra`); a neighbour that is not settled first has a
    cost at least that of the cell and adds a step of at least 1, so it never gives the
    minimum, and the costs are that minimum's unique fixed point whatever the order of
    settling. So the queue is Dial's bucket queue without slots: a cell is taken from the
    first non-empty bin of width ``1 / _BIN_SCALE`` (every cell of it has its final cost,
    since a step costs at least 1), and no tie needs breaking. Cells beyond ``max_m`` are
    taken but not expanded.

    Parameters
    ----------
    closed, off, length, labels :
        The grid (``routing._Grid``) and the step lengths.
    start_r, start_c, label : int
        The start cell and the component the cells must be in.
    cells : (F, 2) int64
        Candidate ``(row, col)`` cells (unpadded).
    scale, min_m, max_m : float
        Metres per unit of cost and the distance range.
    cum, heads, nxt, prv, touched :
        Workspace of ``routing._Grid.search`` (``cum`` all ``inf``, ``heads`` all ``-1`` and no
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
