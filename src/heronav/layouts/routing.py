"""Geodesic distances and paths on the occupancy grid inflated by the body radius (DESIGN.md,
"HERO-Sim": ORCA alone cannot route around furniture, so pedestrians follow geodesic waypoints).

The search is Dijkstra's algorithm on the 8-connected grid with the step costs, neighbour order
and tie-breaking of scikit-image's ``MCP_Geometric``, compiled (``heronav.layouts._search``; the
route kernels in ``heronav.layouts._routes``) and run on a workspace reused between queries, so
it returns the same distances and the same cell paths as ``MCP_Geometric`` without its
per-query set-up. The queries run on a :class:`Search`: :class:`CompiledSearch`, unless
:func:`using_search` names another for a block (``heronav.layouts.routing_reference`` holds
``MCP_Geometric`` itself as one, which tests and benchmarks compare with).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Protocol

import numpy as np

from heronav.layouts._routes import APART, GOAL_FAR, OK, START_FAR, paths, snap
from heronav.layouts._search import (
    LENGTHS,
    OFFSETS,
    WORK,
    Workspace,
    clear,
    dijkstra,
    field,
    trace,
    within,
)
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


class Search(Protocol):
    """What routing's queries ask of a search: :class:`CompiledSearch`, or the scikit-image
    reference ``routing_reference.MCPSearch``. Start and goal cells are ``(row, col)`` cells of
    the inflated free space (already snapped); both searches give the same values bit for bit.
    """

    def path_cells(
        self, layout: Layout, s: np.ndarray, g: np.ndarray, radius_m: float
    ) -> np.ndarray:
        """``(K, 2)`` float64 cells of the least-cost path from ``s`` to ``g``, as
        ``MCP_Geometric.find_costs([s], [g])`` then ``traceback(g)``; ``(0, 2)`` when ``g`` is
        not reached."""
        ...

    def distance_field(
        self, layout: Layout, s: np.ndarray, radius_m: float, max_m: float
    ) -> np.ndarray:
        """:func:`geodesic_distance_field` from cell ``s``."""
        ...

    def distances_within(
        self,
        layout: Layout,
        s: np.ndarray,
        cells: np.ndarray,
        label: int,
        radius_m: float,
        min_m: float,
        max_m: float,
    ) -> tuple[np.ndarray, np.ndarray]:
        """:func:`distances_within` from cell ``s`` over the int64 ``(F, 2)`` ``cells``, in
        component ``label``."""
        ...

    def paths(
        self, layout: Layout, starts: np.ndarray, goals: np.ndarray, radius_m: float
    ) -> list[np.ndarray | UnreachableError]:
        """:func:`geodesic_paths` between the rows of the float64 ``(M, 2)`` world points."""
        ...


class _Grid:
    """The inflated grid of one ``(layout, radius)`` as the search reads it (read-only; the
    search state lives in the per-thread workspace).

    Attributes
    ----------
    closed : (P,) uint8
        1 on blocked cells and on a one-cell padding around the grid, flat, C order.
    off : (8,) int64
        Flat neighbour offsets in ``_search.OFFSETS`` order.
    blocked : (H, W) bool
        Blocked cells (line of sight).
    blocked_sum : (H + 1, W + 1) int64
        Its summed-area table: ``blocked_sum[r, c]`` counts the blocked cells above and left of
        ``(r, c)`` (the free-box test of ``_routes.paths``).
    free, labels : (H, W) bool, (H, W) int32
        :func:`traversable` and :func:`components` of the layout at the radius.
    frame : (4,) float64
        Origin x, origin y, resolution and the snapping reach in cells
        (``ceil(SNAP_RADIUS_M / resolution)``), as ``_routes.snap`` reads them.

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
        self.off = OFFSETS[:, 0] * self.wp + OFFSETS[:, 1]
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
    ) -> tuple[Workspace, int]:
        ws = WORK.fit(self.closed.shape[0])
        end = -1 if end_rc is None else self.flat(end_rc)
        n = dijkstra(
            self.closed,
            self.off,
            LENGTHS,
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


class CompiledSearch:
    """The compiled search (``_search``, ``_routes``) on the layout's :class:`_Grid` and the
    per-thread workspace: the search routing's queries run on."""

    def path_cells(
        self, layout: Layout, s: np.ndarray, g: np.ndarray, radius_m: float
    ) -> np.ndarray:
        grid = _grid(layout, radius_m)
        ws, n = grid.search(s, g)
        try:
            return trace(ws.back, grid.off, grid.wp, grid.flat(g))
        finally:
            clear(ws.cum, ws.back, ws.xref, ws.touched, n)

    def distance_field(
        self, layout: Layout, s: np.ndarray, radius_m: float, max_m: float
    ) -> np.ndarray:
        grid = _grid(layout, radius_m)
        ws, n = grid.search(s, None, layout.resolution_m, max_m)
        try:
            return field(ws.cum, grid.h, grid.w, layout.resolution_m)
        finally:
            clear(ws.cum, ws.back, ws.xref, ws.touched, n)

    def distances_within(
        self,
        layout: Layout,
        s: np.ndarray,
        cells: np.ndarray,
        label: int,
        radius_m: float,
        min_m: float,
        max_m: float,
    ) -> tuple[np.ndarray, np.ndarray]:
        grid = _grid(layout, radius_m)
        ws = WORK.fit(grid.closed.shape[0])
        return within(
            grid.closed,
            grid.off,
            LENGTHS,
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

    def paths(
        self, layout: Layout, starts: np.ndarray, goals: np.ndarray, radius_m: float
    ) -> list[np.ndarray | UnreachableError]:
        grid = _grid(layout, radius_m)
        ws = WORK.fit(grid.closed.shape[0])
        pts, counts, status = paths(
            grid.free,
            grid.labels,
            grid.closed,
            grid.off,
            LENGTHS,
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
        out: list[np.ndarray | UnreachableError] = []
        o = 0
        for q, (n, st) in enumerate(zip(counts.tolist(), status.tolist(), strict=True)):
            if st == OK:
                out.append(pts[o : o + n])
                o += n
            else:
                out.append(_unreachable(layout, st, starts[q], goals[q], radius_m))
        return out


_SEARCH: Search = CompiledSearch()


@contextmanager
def using_search(search: Search) -> Iterator[None]:
    """Within the block, routing's queries (and so everything that routes: sampling, episode
    resets) run on ``search`` instead of :class:`CompiledSearch`, in every thread.

    For comparisons and benchmarks (``routing_reference.use_skimage_search``).
    """
    global _SEARCH
    old, _SEARCH = _SEARCH, search
    try:
        yield
    finally:
        _SEARCH = old


def path_cells(
    layout: Layout,
    s: np.ndarray,
    g: np.ndarray,
    radius_m: float,
    *,
    search: Search | None = None,
) -> np.ndarray:
    """``(K, 2)`` float64 cells of the least-cost path from cell ``s`` to cell ``g``
    (connected), as ``MCP_Geometric.find_costs([s], [g])`` then ``traceback(g)``, on ``search``
    (default: the one routing's queries run on).

    Raises:
        UnreachableError: when ``g`` is not reached.
    """
    cells = (_SEARCH if search is None else search).path_cells(layout, s, g, radius_m)
    if not len(cells):
        raise UnreachableError(f"{layout.name}: cell {tuple(g)} is not reachable from {tuple(s)}")
    return cells


def snap_to_free(layout: Layout, xy: np.ndarray, radius_m: float = BODY_RADIUS_M) -> np.ndarray:
    """The ``(row, col)`` of the inflated-free cell nearest to ``xy`` (within ``SNAP_RADIUS_M``).

    Raises:
        UnreachableError: when no free cell is that close.
    """
    p = np.asarray(xy, dtype=np.float64)
    if p.shape != (2,):
        raise ValueError(f"xy: expected one point (x, y) of shape (2,), got shape {p.shape}")
    grid = _grid(layout, radius_m)
    r, c = snap(grid.free, p[0], p[1], grid.frame)
    if r < 0:
        raise UnreachableError(_far_message(xy))
    return np.array([r, c], dtype=np.int64)


def _far_message(xy: np.ndarray) -> str:
    return f"point {tuple(np.round(xy, 3))} is not within {SNAP_RADIUS_M} m of free space"


_snap = snap
"""The snapping kernel (``_routes.snap``) by the name ``attractors`` reads it under."""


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
    return _SEARCH.distance_field(layout, s, radius_m, max_m)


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
    and filtered, without building the field (``_search.within``).

    Returns:
        ``(index, dist)``: int64 rows of ``cells`` in order, float64 metres.
    """
    if not max_m >= 0:
        raise ValueError(f"max_m: {max_m} is not a non-negative distance")
    s = snap_to_free(layout, start_xy, radius_m)
    cells = np.ascontiguousarray(cells, dtype=np.int64).reshape(-1, 2)
    lab = components(layout, radius_m)
    label = int(lab[s[0], s[1]]) if component is None else int(component)
    return _SEARCH.distances_within(layout, s, cells, label, radius_m, min_m, max_m)


def goal_distance_field(layout: Layout, goal_xy: np.ndarray, body_radius_m: float) -> np.ndarray:
    """:func:`geodesic_distance_field` from a goal for a body of ``body_radius_m``, on the grid
    inflated by that radius less one cell, so that every pose the body can stand on (clearance
    at least its radius) has a value (the HERO lookahead's geodesic goal distance and the
    clairvoyant search's pruning)."""
    radius = max(body_radius_m - layout.resolution_m, 0.0)
    return geodesic_distance_field(layout, goal_xy, radius)


def geodesic_paths(
    layout: Layout,
    starts_xy: np.ndarray,
    goals_xy: np.ndarray,
    radius_m: float = BODY_RADIUS_M,
) -> list[np.ndarray | UnreachableError]:
    """:func:`geodesic_path` for each row of ``starts_xy`` / ``goals_xy`` ``(M, 2)``, in one
    compiled call (the routes of an episode's pedestrians).

    Returns:
        Per pair the ``(K, 2)`` waypoints, or the ``UnreachableError`` that
        :func:`geodesic_path` would raise for it.
    """
    starts = np.ascontiguousarray(starts_xy, dtype=np.float64).reshape(-1, 2)
    goals = np.ascontiguousarray(goals_xy, dtype=np.float64).reshape(-1, 2)
    return _SEARCH.paths(layout, starts, goals, radius_m)


def _unreachable(
    layout: Layout, status: int, start_xy: np.ndarray, goal_xy: np.ndarray, radius_m: float
) -> UnreachableError:
    """The error :func:`geodesic_path` raises for a ``_routes.paths`` status."""
    if status == START_FAR:
        return UnreachableError(_far_message(start_xy))
    if status == GOAL_FAR:
        return UnreachableError(_far_message(goal_xy))
    if status == APART:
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


def path_length(waypoints: np.ndarray) -> float:
    """Polyline length of ``(K, 2)`` waypoints."""
    return float(np.linalg.norm(np.diff(waypoints, axis=0), axis=1).sum())
