"""Polygon obstacles with RVO2's conventions: vertex links, convexity, BSP edge splitting.

An obstacle is a polygon given as a ``(K, 2)`` array of vertices (paper section 4.2: every
object instance is a closed chain of line segments that ORCA uses as constraints).

RVO2 conventions (``notes/orca.md`` section 2):

* solids are counter-clockwise (agents live outside, on the right of every edge); an enclosing
  wall with agents inside is clockwise; a two-vertex polygon is a two-sided wall (edges A->B and
  B->A, both vertices convex);
* a vertex is convex iff ``leftOf(prev, cur, next) >= 0`` (collinear counts as convex);
* ``processObstacles`` builds a BSP tree over the edges and *splits* every edge that straddles a
  chosen splitting line, adding a convex vertex. The split changes which half-planes are built,
  so it is reproduced exactly here, as is the tree, whose traversal order breaks ties between
  equidistant obstacle neighbours.

Each agent only examines nearby edges: the set is bucketed on a uniform grid whose cells list
every edge that can come within the obstacle range of any point of the cell.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely

from heronav.crowd._cells import build_cell_lists

RVO_EPSILON = 1e-5
"""RVO2's ``RVO_EPSILON``."""


def _left_of(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """RVO2 ``leftOf(a, b, c) = det(a - c, b - a)``: > 0 when ``c`` is left of a->b."""
    return (a[..., 0] - c[..., 0]) * (b[..., 1] - a[..., 1]) - (a[..., 1] - c[..., 1]) * (
        b[..., 0] - a[..., 0]
    )


def _validate_polygon(index: int, verts: object) -> np.ndarray:
    arr = np.asarray(verts, dtype=np.float64)
    where = f"polygons[{index}]"
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{where}: expected a (K, 2) array of vertices, got shape {arr.shape}")
    if arr.shape[0] < 2:
        raise ValueError(f"{where}: a polygon needs at least 2 vertices, got {arr.shape[0]}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{where}: vertices must be finite (found NaN or inf)")
    nxt = np.roll(arr, -1, axis=0)
    edge_len = np.hypot(*(nxt - arr).T)
    if arr.shape[0] == 2:
        if edge_len[0] == 0.0:
            raise ValueError(f"{where}: the two vertices of a wall segment coincide")
        return arr
    if np.any(edge_len == 0.0):
        k = int(np.argmax(edge_len == 0.0))
        raise ValueError(
            f"{where}: vertices {k} and {(k + 1) % arr.shape[0]} coincide (zero-length edge)"
        )
    ring = shapely.LinearRing(arr)
    if not ring.is_simple:
        raise ValueError(f"{where}: the polygon is self-intersecting (expected a simple polygon)")
    area2 = float(np.sum(arr[:, 0] * nxt[:, 1] - nxt[:, 0] * arr[:, 1]))
    if area2 == 0.0:
        raise ValueError(f"{where}: the polygon has zero area (all vertices collinear)")
    return arr


@dataclass(frozen=True)
class CellLists:
    """Per-cell candidate edges for one obstacle range (a CSR table over a uniform grid)."""

    origin: np.ndarray  # (2,) lower-left corner of the grid
    cell_size: float
    ncols: int
    nrows: int
    ptr: np.ndarray  # (ncols * nrows + 1,) int64
    items: np.ndarray  # (nnz,) int64 vertex ids (edges start there)


class ObstacleSet:
    """Static polygon obstacles of one layout, processed as RVO2 processes them.

    Build with :meth:`from_polygons`. Vertex arrays (after BSP splitting):

    * ``point`` ``(V, 2)``, ``unit_dir`` ``(V, 2)`` (direction of the edge leaving the vertex),
    * ``next``/``prev`` ``(V,)`` vertex links, ``convex`` ``(V,)`` bool,
    * ``tree_left``/``tree_right``/``tree_parent``/``tree_depth`` ``(V,)``: the BSP tree, one
      node per edge (indexed by the edge's start vertex), ``-1`` for none.
    """

    def __init__(self, polygons: Sequence[np.ndarray], cell_size_m: float = 1.0) -> None:
        self.polygons: tuple[np.ndarray, ...] = tuple(
            _validate_polygon(i, p) for i, p in enumerate(polygons)
        )
        if not (np.isfinite(cell_size_m) and cell_size_m > 0):
            raise ValueError(f"cell_size_m must be a finite number > 0, got {cell_size_m!r}")
        self.cell_size_m = float(cell_size_m)
        self._add_polygons()
        self._process_obstacles()
        self._cells: dict[float, CellLists] = {}

    @classmethod
    def from_polygons(cls, polygons: Sequence[np.ndarray], cell_size_m: float = 1.0):
        """Obstacles from a list of ``(K_i, 2)`` vertex arrays in RVO2 orientation.

        Raises:
            ValueError: a polygon with fewer than 2 vertices, non-finite or repeated consecutive
                vertices, zero area, or self-intersections; the message names the polygon.
        """
        return cls(polygons, cell_size_m=cell_size_m)

    @classmethod
    def empty(cls) -> ObstacleSet:
        """An obstacle set without obstacles."""
        return cls([])

    # -- RVO2 addObstacle -------------------------------------------------------------------
    def _add_polygons(self) -> None:
        points, nxt, prv, convex, poly_of = [], [], [], [], []
        base = 0
        for k, poly in enumerate(self.polygons):
            n = poly.shape[0]
            ids = np.arange(n)
            points.append(poly)
            nxt.append(base + (ids + 1) % n)
            prv.append(base + (ids - 1) % n)
            if n == 2:
                convex.append(np.ones(2, dtype=bool))
            else:
                convex.append(
                    _left_of(np.roll(poly, 1, axis=0), poly, np.roll(poly, -1, axis=0)) >= 0.0
                )
            poly_of.append(np.full(n, k))
            base += n
        if base == 0:
            self.point = np.zeros((0, 2))
            self.next = np.zeros(0, dtype=np.int64)
            self.prev = np.zeros(0, dtype=np.int64)
            self.convex = np.zeros(0, dtype=bool)
            self.polygon_index = np.zeros(0, dtype=np.int64)
        else:
            self.point = np.concatenate(points)
            self.next = np.concatenate(nxt).astype(np.int64)
            self.prev = np.concatenate(prv).astype(np.int64)
            self.convex = np.concatenate(convex)
            self.polygon_index = np.concatenate(poly_of).astype(np.int64)
        d = self.point[self.next] - self.point
        self.unit_dir = d / np.hypot(d[:, 0], d[:, 1])[:, None] if base else d
        self.num_input_vertices = base

    # -- RVO2 processObstacles / buildObstacleTreeRecursive --------------------------------
    def _process_obstacles(self) -> None:
        point = list(map(tuple, self.point))
        nxt = list(self.next)
        prv = list(self.prev)
        convex = list(self.convex)
        udir = list(map(tuple, self.unit_dir))
        poly_of = list(self.polygon_index)
        left: dict[int, int] = {}
        right: dict[int, int] = {}
        parent: dict[int, int] = {}
        depth: dict[int, int] = {}
        self.tree_root = -1
        # explicit stack in RVO2's recursion order: a node, then its whole left subtree, then right
        stack: list[tuple[list[int], int, int, bool]] = [(list(range(len(point))), -1, 0, True)]
        while stack:
            edges, par, dep, is_left = stack.pop()
            if not edges:
                continue
            pts = np.asarray(point)
            ids = np.asarray(edges)
            a = pts[ids]
            b = pts[np.asarray([nxt[e] for e in edges])]
            # j1[i, j] = leftOf(a_i, b_i, a_j); j2[i, j] = leftOf(a_i, b_i, b_j)
            j1 = _left_of(a[:, None, :], b[:, None, :], a[None, :, :])
            j2 = _left_of(a[:, None, :], b[:, None, :], b[None, :, :])
            is_l = (j1 >= -RVO_EPSILON) & (j2 >= -RVO_EPSILON)
            is_r = ~is_l & (j1 <= RVO_EPSILON) & (j2 <= RVO_EPSILON)
            both = ~is_l & ~is_r
            np.fill_diagonal(is_l, False)
            np.fill_diagonal(is_r, False)
            np.fill_diagonal(both, False)
            n_left = is_l.sum(1) + both.sum(1)
            n_right = is_r.sum(1) + both.sum(1)
            n = len(edges)
            key = np.maximum(n_left, n_right) * (n + 1) + np.minimum(n_left, n_right)
            split = int(np.argmin(key))  # first strict minimum, as RVO2
            node = edges[split]
            if par < 0:
                self.tree_root = node
            elif is_left:
                left[par] = node
            else:
                right[par] = node
            parent[node] = par
            depth[node] = dep
            ai, bi = a[split], b[split]
            left_edges: list[int] = []
            right_edges: list[int] = []
            for jj, e in enumerate(edges):
                if jj == split:
                    continue
                l1, l2 = j1[split, jj], j2[split, jj]
                if l1 >= -RVO_EPSILON and l2 >= -RVO_EPSILON:
                    left_edges.append(e)
                elif l1 <= RVO_EPSILON and l2 <= RVO_EPSILON:
                    right_edges.append(e)
                else:
                    aj, bj = a[jj], b[jj]
                    bi_ai = bi - ai
                    t = _det(bi_ai, aj - ai) / _det(bi_ai, aj - bj)
                    s = aj + t * (bj - aj)
                    new = len(point)
                    old_next = nxt[e]
                    point.append((float(s[0]), float(s[1])))
                    nxt.append(old_next)
                    prv.append(e)
                    convex.append(True)
                    udir.append(udir[e])
                    poly_of.append(poly_of[e])
                    nxt[e] = new
                    prv[old_next] = new
                    if l1 > 0.0:
                        left_edges.append(e)
                        right_edges.append(new)
                    else:
                        right_edges.append(e)
                        left_edges.append(new)
            stack.append((right_edges, node, dep + 1, False))
            stack.append((left_edges, node, dep + 1, True))
        v = len(point)
        self.point = np.asarray(point, dtype=np.float64).reshape(v, 2)
        self.next = np.asarray(nxt, dtype=np.int64)
        self.prev = np.asarray(prv, dtype=np.int64)
        self.convex = np.asarray(convex, dtype=bool)
        self.unit_dir = np.asarray(udir, dtype=np.float64).reshape(v, 2)
        self.polygon_index = np.asarray(poly_of, dtype=np.int64)
        self.tree_left = np.array([left.get(i, -1) for i in range(v)], dtype=np.int64)
        self.tree_right = np.array([right.get(i, -1) for i in range(v)], dtype=np.int64)
        self.tree_parent = np.array([parent.get(i, -1) for i in range(v)], dtype=np.int64)
        self.tree_depth = np.array([depth.get(i, 0) for i in range(v)], dtype=np.int64)

    # -- queries ------------------------------------------------------------------------------
    @property
    def num_vertices(self) -> int:
        """Vertices after BSP splitting (RVO2 ``getNumObstacleVertices``)."""
        return int(self.point.shape[0])

    def segments(self) -> np.ndarray:
        """Every edge as ``(S, 2, 2)`` start/end points (two-sided walls appear twice)."""
        return np.stack([self.point, self.point[self.next]], axis=1)

    def cell_lists(self, range_m: float) -> CellLists:
        """Candidate edges per grid cell for agents whose obstacle range is ``range_m``.

        A cell lists every edge whose distance to some point of the cell is below ``range_m``,
        so an agent only examines the list of the cell it stands in. Cached per range.
        """
        key = float(range_m)
        cached = self._cells.get(key)
        if cached is not None:
            return cached
        c = self.cell_size_m
        if self.num_vertices == 0:
            cells = CellLists(np.zeros(2), c, 0, 0, np.zeros(1, np.int64), np.zeros(0, np.int64))
        else:
            lo = self.point.min(axis=0) - key
            hi = self.point.max(axis=0) + key
            ncols = int(np.ceil((hi[0] - lo[0]) / c)) + 1
            nrows = int(np.ceil((hi[1] - lo[1]) / c)) + 1
            ptr, items = build_cell_lists(
                self.point, self.next, lo, c, ncols, nrows, key + c * np.sqrt(0.5)
            )
            cells = CellLists(lo, c, ncols, nrows, ptr, items)
        self._cells[key] = cells
        return cells

    def __repr__(self) -> str:
        return (
            f"ObstacleSet({len(self.polygons)} polygons, {self.num_input_vertices} vertices, "
            f"{self.num_vertices} after BSP splitting)"
        )


def _det(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])
