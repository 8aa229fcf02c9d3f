"""Agent-centric semantic window maps of a batch of envs, from packed bit grids (paper section 3).

The env's local map (``observation.local_map``) and any other square window around the robot
(e.g. the lookahead's window that covers every pose one action can reach) are computed here, by
one compiled call for every env (:func:`local_maps`), with what :func:`heronav.layouts.local_map`
computes (world-aligned): the fine cells whose centres lie in the window (outside the grid:
wall), OR-pooled to the window's cells, one channel per semantic category. Each layout's grid is
packed once per pooling factor into a block grid (:func:`block_bits`), so that a pooled cell is
one read; :class:`WindowMaps` keeps those per simulator.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from heronav.layouts import NUM_CATEGORIES, WALL, Layout
from heronav.sim import Simulator, WorldState


@njit(cache=True)
def local_maps(blocks, grid, robot_pos, env_layout, wall_bit, out):
    """World-aligned local maps of every env into ``out`` ``(E, C, M, M)`` uint8.

    As :func:`heronav.layouts.local_map`: the ``N x N`` fine cells whose centres lie in the
    window (outside the grid: wall), OR-pooled over ``k = N / M`` blocks, bit ``c`` to channel
    ``c``. ``blocks``: the pool's block grids (:func:`block_bits`), flattened and concatenated,
    so that a pooled cell is one read; ``grid`` ``(L, 8)`` float rows ``(offset, H, W, origin x,
    origin y, resolution, N, k)`` with ``H x W`` the layout's grid and ``k`` the block side of
    its block grid; env layout -1: open floor (channel 0).
    """
    n_env, n_ch, m = out.shape[0], out.shape[1], out.shape[2]
    pooled = np.empty(m * m, dtype=np.uint16)
    for e in range(n_env):
        li = env_layout[e]
        if li < 0:
            out[e] = 0
            out[e, 0] = 1
            continue
        off, h, w = int(grid[li, 0]), int(grid[li, 1]), int(grid[li, 2])
        res, n, k = grid[li, 5], int(grid[li, 6]), int(grid[li, 7])
        if n != k * m:
            raise ValueError("local_maps: the block grid's k is not the window's N / M")
        c0 = int(math.floor((robot_pos[e, 0] - grid[li, 3]) / res - n / 2 + 0.5))
        r0 = int(math.floor((robot_pos[e, 1] - grid[li, 4]) / res - n / 2 + 0.5))
        # Block (rr, cc) starts at fine cell (r0 + k rr, c0 + k cc); a start s in [1 - k, H)
        # is row s + k - 1 of the block grid, any other block lies wholly outside: wall.
        wq = w + k - 1
        lo = min(max(-((c0 + k - 1) // k), 0), m)  # first cc with c0 + k cc >= 1 - k
        hi = max(min((w - 1 - c0) // k + 1, m), lo)  # past the last cc with c0 + k cc < W
        for rr in range(m):
            s = r0 + k * rr
            q = rr * m
            if s < 1 - k or s >= h:
                for cc in range(m):
                    pooled[q + cc] = wall_bit
                continue
            b = off + (s + k - 1) * wq + c0 + k - 1
            for cc in range(lo):
                pooled[q + cc] = wall_bit
            for cc in range(lo, hi):
                pooled[q + cc] = blocks[b + k * cc]
            for cc in range(hi, m):
                pooled[q + cc] = wall_bit
        oe = out[e]
        for ch in range(n_ch):
            oc = oe[ch]
            sh = np.uint16(ch)
            for rr in range(m):
                q = rr * m
                for cc in range(m):
                    oc[rr, cc] = np.uint8((pooled[q + cc] >> sh) & np.uint16(1))


def block_bits(bits: np.ndarray, k: int, wall_bit: int) -> np.ndarray:
    """``(H + k - 1, W + k - 1)`` uint16: row ``s + k - 1``, column ``t + k - 1`` is the OR of
    the ``k x k`` fine cells from ``(s, t)``, cells outside the ``H x W`` grid ``bits`` counted
    as wall (``s, t >= 1 - k``); :func:`local_maps` reads one per pooled cell."""
    h, w = bits.shape
    pad = np.pad(bits, k - 1, constant_values=np.uint16(wall_bit))
    out = np.zeros((h + k - 1, w + k - 1), dtype=np.uint16)
    for i in range(k):
        for j in range(k):
            out |= pad[i : i + h + k - 1, j : j + w + k - 1]
    return out


def layout_bits(layout: Layout) -> np.ndarray:
    """``1 << category`` per cell, uint16 (the bit grid of :mod:`heronav.layouts.views`)."""
    return (np.uint16(1) << layout.semantic.astype(np.uint16)).astype(np.uint16)


class WindowMaps:
    """Window maps of a simulator's envs, with the block grids of its layouts built on first use.

    Args:
        sim: the simulator whose layouts (``sim.layout(i)``) the envs' ``state.layout`` index.
    """

    def __init__(self, sim: Simulator) -> None:
        self.sim = sim
        # per block side k: (buffer, words in use, layout index -> its row's first six values);
        # the buffer grows by doubling, so that adding a layout copies amortised O(1) words
        self._blocks: dict[int, tuple[np.ndarray, int, dict[int, tuple]]] = {}
        self._rows: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}

    def _add(self, k: int, li: int, lay: Layout) -> None:
        """Append layout ``li``'s block grid for block side ``k`` to that side's buffer."""
        buf, used, table = self._blocks.get(k, (np.zeros(0, np.uint16), 0, {}))
        b = block_bits(layout_bits(lay), k, 1 << WALL).reshape(-1)
        if used + b.size > buf.size:
            grown = np.zeros(max(2 * buf.size, used + b.size), np.uint16)
            grown[:used] = buf[:used]
            buf = grown
        buf[used : used + b.size] = b
        table[li] = (used, *lay.semantic.shape, *lay.origin_m, lay.resolution_m)
        self._blocks[k] = (buf, used + b.size, table)

    def grids(
        self, env_layout: np.ndarray, window_m: float, cells: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """The packed block grids (:func:`block_bits`) of every layout of ``env_layout`` for a
        ``window_m`` window pooled to ``cells`` cells, and their ``(L, 8)`` rows for
        :func:`local_maps` (built on first use, per block side ``k``). ``window_m /
        resolution`` must be ``k * cells`` cells."""
        rows = np.full((len(self.sim.layout_names), 8), -1.0)
        ks = set()
        for li in np.unique(env_layout):
            li = int(li)
            if li < 0:
                continue
            lay = self.sim.layout(li)
            n = int(round(window_m / lay.resolution_m))
            if n % cells or abs(n * lay.resolution_m - window_m) > 1e-9:
                raise ValueError(
                    f"window_m: {window_m} m is not a multiple of {cells} cells of the "
                    f"{lay.resolution_m} m grid of {lay.name}"
                )
            k = n // cells
            if li not in self._blocks.get(k, (None, 0, {}))[2]:
                self._add(k, li, lay)
            rows[li] = (*self._blocks[k][2][li], n, k)
            ks.add(k)
        if len(ks) > 1:
            raise ValueError(f"layouts of one batch pool the window by different factors {ks}")
        blocks = self._blocks[ks.pop()][0] if ks else np.zeros(1, np.uint16)
        return blocks, rows

    def maps(self, state: WorldState, window_m: float, cells: int) -> np.ndarray:
        """``(E, C, cells, cells)`` uint8 local maps over a ``window_m`` square (the local map's
        computation with another window; e.g. the lookahead's window that covers every pose one
        action can reach). ``window_m / resolution`` must be a multiple of ``cells``."""
        key = (float(window_m), int(cells), state.layout.tobytes())
        hit = self._rows.get(key)
        if hit is None:
            if len(self._rows) > 64:  # the batch's layouts change with every reset
                self._rows.clear()
            hit = self._rows[key] = self.grids(state.layout, window_m, cells)
        blocks, grid = hit
        out = np.empty((state.n_env, NUM_CATEGORIES, cells, cells), dtype=np.uint8)
        local_maps(blocks, grid, state.robot_pos, state.layout, np.uint16(1 << WALL), out)
        return out
