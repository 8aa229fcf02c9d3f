"""Robot views of a layout: the agent-centric local map ``m_t`` (paper sections 3, 5.2) and the
cumulative map of what the robot has observed in an episode (the -g variants, section 6.1).

Both work on a per-layout bit grid (bit ``k`` set where the cell has category ``k``), so max
pooling of the one-hot channels is a bitwise OR of blocks and a 64 x 64 local map costs tens of
microseconds. Outside the grid is wall. Array convention as the layout: ``[c, row, col]`` with
rows growing with +y (or, heading-aligned, with the robot's left).
"""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np

from heronav.layouts.categories import FLOOR, NUM_CATEGORIES, WALL
from heronav.layouts.layout import Layout

LOCAL_SIZE_M: float = 6.4
LOCAL_CELLS: int = 64
_SHIFTS = np.arange(NUM_CATEGORIES, dtype=np.uint16)[:, None, None]


def _bits(layout: Layout, pad: int) -> tuple[np.ndarray, int]:
    key = ("bits", "pad")
    cached = layout._cache.get(key)
    if cached is None or cached[1] < pad:
        bits = (np.uint16(1) << layout.semantic.astype(np.uint16)).astype(np.uint16)
        bits = np.pad(bits, pad, constant_values=np.uint16(1 << WALL))
        cached = (bits, pad)
        layout._cache[key] = cached
    return cached


def _unpack(pooled: np.ndarray) -> np.ndarray:
    # Little-endian bytes of the uint16 bit mask, unpacked bit by bit: channel k = bit k.
    b = np.ascontiguousarray(pooled, dtype="<u2").view(np.uint8).reshape(*pooled.shape, 2)
    bits = np.unpackbits(b, axis=-1, bitorder="little")  # (M, M, 16)
    return np.ascontiguousarray(np.moveaxis(bits, -1, 0))


def _or_pool(a: np.ndarray, k: int) -> np.ndarray:
    if k == 1:
        return a
    out = a[0::k, 0::k].copy()
    for i in range(k):
        for j in range(k):
            if i or j:
                out |= a[i::k, j::k]
    return out


def local_map(
    layout: Layout,
    pose_xy: np.ndarray,
    heading_rad: float | None = None,
    size_m: float = LOCAL_SIZE_M,
    out_cells: int = LOCAL_CELLS,
) -> np.ndarray:
    """The agent-centric local map ``m_t`` (``C x M x M``, uint8), max-pooled from 5 cm cells.

    World-aligned by default (``heading_rad=None``): the window's fine cells are the grid cells
    ``[r0 : r0 + N, c0 : c0 + N]`` with ``N = size_m / resolution``,
    ``(c0, r0) = floor((pose_xy - origin) / resolution - N / 2 + 1 / 2)`` (the N x N cells whose
    centres lie inside the window), then every ``N / M`` x
    ``N / M`` block is max-pooled per channel. Heading-aligned when ``heading_rad`` is given: the
    fine cell centres are rotated so that the heading points along +col and the robot's left
    along +row, sampled nearest-neighbour, then pooled the same way.

    Args:
        layout: the layout.
        pose_xy: ``(2,)`` robot position.
        heading_rad: None for world-aligned, else the robot heading (CCW from +x).
        size_m: window side (6.4 m, paper section 6.1).
        out_cells: output side ``M``; ``size_m / resolution`` must be a multiple of it.

    Returns:
        ``(C, M, M)`` uint8 in {0, 1}; more than one channel may be set after pooling.
    """
    res = layout.resolution_m
    n = int(round(size_m / res))
    k = n // out_cells
    if k * out_cells != n:
        raise ValueError(
            f"size_m / resolution = {n} cells is not a multiple of out_cells = {out_cells}"
        )
    pad = n + 2
    bits, pad = _bits(layout, pad)
    p = np.asarray(pose_xy, dtype=np.float64)
    if heading_rad is None:
        c0, r0 = np.floor((p - layout.origin_m) / res - n / 2 + 0.5).astype(np.int64) + pad
        if 0 <= r0 and 0 <= c0 and r0 + n <= bits.shape[0] and c0 + n <= bits.shape[1]:
            crop = bits[r0 : r0 + n, c0 : c0 + n]
        else:
            crop = _crop_clipped(bits, r0, c0, n)
    else:
        # Inverse affine map from output fine cell (col j, row i) to padded-grid pixel
        # coordinates (pixel centres at integers), sampled nearest-neighbour.
        ch, sh = float(np.cos(heading_rad)), float(np.sin(heading_rad))
        px = (p[0] - layout.origin_m[0]) / res - 0.5 + pad
        py = (p[1] - layout.origin_m[1]) / res - 0.5 + pad
        d = 0.5 - n / 2
        mat = np.array(
            [[ch, -sh, px + (ch - sh) * d], [sh, ch, py + (sh + ch) * d]], dtype=np.float64
        )
        crop = cv2.warpAffine(
            bits,
            mat,
            (n, n),
            flags=cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP,
            borderMode=cv2.BORDER_CONSTANT,
            borderValue=1 << WALL,
        )
    return _unpack(_or_pool(crop, k))


def _crop_clipped(bits: np.ndarray, r0: int, c0: int, n: int) -> np.ndarray:
    out = np.full((n, n), np.uint16(1 << WALL), dtype=np.uint16)
    h, w = bits.shape
    rs, cs = max(r0, 0), max(c0, 0)
    re, ce = min(r0 + n, h), min(c0 + n, w)
    if rs < re and cs < ce:
        out[rs - r0 : re - r0, cs - c0 : ce - c0] = bits[rs:re, cs:ce]
    return out


class CumulativeMap:
    """The map of everything the robot has observed this episode (for the -g variants).

    Observation model: at each ``observe`` the robot sees every coarse cell that overlaps its
    ``sensor_size_m`` square window (the local map's footprint, no occlusion). ``view`` returns
    an egocentric, world-aligned window of ``out_cells`` coarse cells of ``cell_m`` each
    (default 25.6 m at 0.4 m): the ``C`` category channels (max-pooled, zero where unobserved),
    then ``explored`` and ``visited``. State is two boolean arrays; ``reset`` clears them.
    :meth:`observed_layout` is the layout as observed (never-seen cells free), for a geodesic
    distance on the observed map; :attr:`revision` changes exactly when the observed set does.

    Args:
        layout: the layout.
        cell_m: coarse cell side, a multiple of the layout resolution.
        out_cells: side of the ``view`` window in coarse cells (even).
        sensor_size_m: side of the observed square around the robot.
    """

    EXTRA_CHANNELS: tuple[str, ...] = ("explored", "visited")

    def __init__(
        self,
        layout: Layout,
        *,
        cell_m: float = 0.4,
        out_cells: int = 64,
        sensor_size_m: float = LOCAL_SIZE_M,
    ) -> None:
        self.layout = layout
        self.k = int(round(cell_m / layout.resolution_m))
        if abs(self.k * layout.resolution_m - cell_m) > 1e-9 or out_cells % 2:
            raise ValueError("cell_m must be a multiple of the resolution and out_cells even")
        self.cell_m = cell_m
        self.out_cells = out_cells
        self.sensor_size_m = sensor_size_m
        key = ("coarse_bits", self.k, out_cells)
        if key not in layout._cache:
            h, w = layout.shape
            hp, wp = -(-h // self.k) * self.k, -(-w // self.k) * self.k
            fine = (np.uint16(1) << layout.semantic.astype(np.uint16)).astype(np.uint16)
            fine = np.pad(fine, ((0, hp - h), (0, wp - w)), constant_values=np.uint16(1 << WALL))
            coarse = np.pad(_or_pool(fine, self.k), out_cells, constant_values=np.uint16(1 << WALL))
            layout._cache[key] = coarse
        self.coarse = layout._cache[key]
        self.pad = out_cells
        self.explored = np.zeros(self.coarse.shape, dtype=bool)
        self.visited = np.zeros(self.coarse.shape, dtype=bool)
        self.revision = 0
        """Incremented at every ``reset`` and whenever ``observe`` explores a new cell, so that
        ``(map, revision)`` names one observed set (what a cache of derived data keys by)."""
        self._observed: tuple[int, Layout] | None = None

    def reset(self) -> None:
        """Forget everything (start of an episode)."""
        self.explored[:] = False
        self.visited[:] = False
        self.revision += 1

    def _cell(self, xy: np.ndarray) -> np.ndarray:
        rc = np.floor((np.asarray(xy, dtype=np.float64) - self.layout.origin_m) / self.cell_m)
        rc = rc.astype(np.int64)[::-1] + self.pad
        return np.clip(rc, 0, np.array(self.coarse.shape) - 1)

    def observe(self, pose_xy: np.ndarray) -> None:
        """Mark the sensor window around ``pose_xy`` as explored and its cell as visited."""
        half = self.sensor_size_m / 2
        p = np.asarray(pose_xy, dtype=np.float64)
        lo = self._cell(p - half)
        hi = self._cell(p + half - 1e-9)
        seen = self.explored[lo[0] : hi[0] + 1, lo[1] : hi[1] + 1]
        if not seen.all():
            seen[:] = True
            self.revision += 1
        r, c = self._cell(p)
        self.visited[r, c] = True

    def observed_layout(self) -> Layout:
        """The layout as observed so far: the grid's cells inside explored coarse cells as they
        are, every other cell free floor (``FLOOR``), on the layout's grid and frame.

        A grid only, for routing (:func:`heronav.layouts.goal_distance_field`): no obstacle
        polygons. An explored coarse cell shows its whole ``cell_m`` square, as :meth:`view`
        does. Built once per :attr:`revision`.
        """
        if self._observed is not None and self._observed[0] == self.revision:
            return self._observed[1]
        lay = self.layout
        h, w = lay.shape
        p = self.pad
        hc, wc = -(-h // self.k), -(-w // self.k)
        seen = self.explored[p : p + hc, p : p + wc]
        fine = np.repeat(np.repeat(seen, self.k, axis=0), self.k, axis=1)[:h, :w]
        semantic = np.where(fine, lay.semantic, np.uint8(FLOOR)).astype(np.uint8)
        semantic.setflags(write=False)
        observed = replace(
            lay,
            name=f"{lay.name} (observed)",
            semantic=semantic,
            obstacle_polygons=(),
            obstacle_categories=np.zeros(0, dtype=lay.obstacle_categories.dtype),
            obstacle_instances=np.zeros(0, dtype=lay.obstacle_instances.dtype),
        )
        self._observed = (self.revision, observed)
        return observed

    def view(self, pose_xy: np.ndarray) -> np.ndarray:
        """``(C + 2, M, M)`` uint8 window centred on the robot's coarse cell."""
        r, c = self._cell(pose_xy)
        h = self.out_cells // 2
        sl = (slice(r - h, r + h), slice(c - h, c + h))
        bits = np.where(self.explored[sl], self.coarse[sl], np.uint16(0))
        out = np.empty((NUM_CATEGORIES + 2, self.out_cells, self.out_cells), dtype=np.uint8)
        out[:NUM_CATEGORIES] = _unpack(bits)
        out[NUM_CATEGORIES] = self.explored[sl]
        out[NUM_CATEGORIES + 1] = self.visited[sl]
        return out
