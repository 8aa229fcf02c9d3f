"""Geodesic distances and paths on the occupancy grid inflated by the body radius (DESIGN.md,
"HERO-Sim": ORCA alone cannot route around furniture, so pedestrians follow geodesic waypoints).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from skimage.graph import MCP_Geometric

from heronav.geometry import cell_centres, world_to_cell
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
    # A fresh MCP per query: a reused one keeps traceback state between searches.
    key = ("costs", round(float(radius_m), 6))
    if key not in layout._cache:
        layout._cache[key] = np.where(traversable(layout, radius_m), 1.0, np.inf)
    return MCP_Geometric(layout._cache[key], fully_connected=True)


def snap_to_free(layout: Layout, xy: np.ndarray, radius_m: float = BODY_RADIUS_M) -> np.ndarray:
    """The ``(row, col)`` of the inflated-free cell nearest to ``xy`` (within ``SNAP_RADIUS_M``).

    Raises:
        UnreachableError: when no free cell is that close.
    """
    free = traversable(layout, radius_m)
    rc = world_to_cell(np.asarray(xy, dtype=np.float64), layout.origin_m, layout.resolution_m)
    h, w = free.shape
    if 0 <= rc[0] < h and 0 <= rc[1] < w and free[rc[0], rc[1]]:
        return rc
    k = int(np.ceil(SNAP_RADIUS_M / layout.resolution_m))
    r0, c0 = max(rc[0] - k, 0), max(rc[1] - k, 0)
    win = free[r0 : rc[0] + k + 1, c0 : rc[1] + k + 1]
    rr, cc = np.nonzero(win)
    if not rr.size:
        raise UnreachableError(
            f"point {tuple(np.round(xy, 3))} is not within {SNAP_RADIUS_M} m of free space"
        )
    d = (rr + r0 - rc[0]) ** 2 + (cc + c0 - rc[1]) ** 2
    j = int(np.argmin(d))
    return np.array([rr[j] + r0, cc[j] + c0])


def geodesic_distance_field(
    layout: Layout, start_xy: np.ndarray, radius_m: float = BODY_RADIUS_M
) -> np.ndarray:
    """Geodesic distance (metres, 8-connected grid) from ``start_xy`` to every cell.

    Returns:
        ``(H, W)`` float64, ``inf`` where unreachable.
    """
    s = snap_to_free(layout, start_xy, radius_m)
    mcp = _mcp(layout, radius_m)
    costs, _ = mcp.find_costs([tuple(s)])
    return np.asarray(costs) * layout.resolution_m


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
    s = snap_to_free(layout, start_xy, radius_m)
    g = snap_to_free(layout, goal_xy, radius_m)
    lab = components(layout, radius_m)
    if lab[s[0], s[1]] != lab[g[0], g[1]]:
        raise UnreachableError(
            f"{layout.name}: goal {tuple(np.round(goal_xy, 3))} is not reachable from "
            f"{tuple(np.round(start_xy, 3))} with radius {radius_m} m"
        )
    mcp = _mcp(layout, radius_m)
    mcp.find_costs([tuple(s)], [tuple(g)])
    cells = np.asarray(mcp.traceback(tuple(g)), dtype=np.float64)
    blocked = ~traversable(layout, radius_m)
    keep = _smooth(np.ascontiguousarray(blocked), cells, LOS_STEP_CELLS)
    pts = cell_centres(cells[keep], layout.origin_m, layout.resolution_m)
    pts[0] = start_xy
    if len(pts) == 1:
        pts = np.vstack([pts, pts])
    pts[-1] = goal_xy
    return pts


def path_length(waypoints: np.ndarray) -> float:
    """Polyline length of ``(K, 2)`` waypoints."""
    return float(np.linalg.norm(np.diff(waypoints, axis=0), axis=1).sum())
