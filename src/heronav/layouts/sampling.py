"""Free-space sampling of starts and goals (paper section 6.1: start and goal positions are
randomly sampled in the maps) with clearance, a geodesic distance range and guaranteed
reachability (same component of the grid inflated by the body radius).
"""

from __future__ import annotations

import numpy as np

from heronav.geometry import cell_centres
from heronav.geometry.polygons import point_segment_distance
from heronav.layouts.layout import Layout
from heronav.layouts.routing import BODY_RADIUS_M, components, distances_within, traversable

EXACT_BAND_M: float = 0.1
"""Cells within this much of the clearance (on the grid) are also checked against the obstacle
polygons' edges (:func:`free_cells`)."""


def free_cells(layout: Layout, clearance_m: float) -> np.ndarray:
    """``(N, 2)`` ``(row, col)`` of cells with at least ``clearance_m`` clearance. Cached.

    Clearance on the grid (to the nearest obstacle cell) and to the obstacle polygons, which
    collisions use: a polygon traced around the cells may reach a few millimetres beyond them,
    so the cells near the limit (within :data:`EXACT_BAND_M`) whose centre lies closer than
    ``clearance_m`` to an obstacle edge are left out as well."""
    key = ("free_cells", round(float(clearance_m), 6))
    if key not in layout._cache:
        cells = np.argwhere(traversable(layout, clearance_m))
        segs = np.asarray(layout.obstacle_segments(), dtype=np.float64).reshape(-1, 2, 2)
        grid = layout.clearance_m()[cells[:, 0], cells[:, 1]]
        near = np.flatnonzero(grid < clearance_m + EXACT_BAND_M)
        if len(segs) and len(near):
            pts = cell_centres(cells[near], layout.origin_m, layout.resolution_m)
            d = np.concatenate(
                [point_segment_distance(pts[i : i + 1024], segs).min(axis=1)
                 for i in range(0, len(pts), 1024)]
            )  # fmt: skip
            cells = np.delete(cells, near[d < clearance_m], axis=0)
        cells.setflags(write=False)
        layout._cache[key] = cells
    return layout._cache[key]


def sample_free_points(
    layout: Layout, rng: np.random.Generator, n: int, clearance_m: float = BODY_RADIUS_M
) -> np.ndarray:
    """``n`` cell-centre points, uniform over the cells with ``clearance_m`` clearance.

    Raises:
        ValueError: when no cell has that clearance.
    """
    cells = free_cells(layout, clearance_m)
    if not len(cells):
        raise ValueError(f"{layout.name}: no free cell with clearance {clearance_m} m")
    idx = rng.integers(len(cells), size=n)
    return cell_centres(cells[idx], layout.origin_m, layout.resolution_m)


def sample_start_goal(
    layout: Layout,
    rng: np.random.Generator,
    clearance_m: float = BODY_RADIUS_M,
    min_geodesic_m: float = 0.0,
    max_geodesic_m: float = np.inf,
    *,
    radius_m: float = BODY_RADIUS_M,
    max_tries: int = 50,
) -> tuple[np.ndarray, np.ndarray, float]:
    """A start and a goal, both with ``clearance_m`` clearance, connected on the inflated grid,
    with geodesic distance in ``[min_geodesic_m, max_geodesic_m]``.

    Deterministic for a given generator state; draws from ``rng`` only.

    Args:
        layout: the layout.
        rng: the caller's generator.
        clearance_m: minimum distance from any obstacle cell (at least ``radius_m`` is used).
        min_geodesic_m: minimum geodesic start-goal distance.
        max_geodesic_m: maximum geodesic start-goal distance.
        radius_m: body radius defining reachability.
        max_tries: starts tried before giving up.

    Returns:
        ``(start_xy, goal_xy, geodesic_m)``.

    Raises:
        ValueError: when no pair satisfies the constraints within ``max_tries`` starts.
    """
    clearance_m = max(float(clearance_m), float(radius_m))
    cells = free_cells(layout, clearance_m)
    if not len(cells):
        raise ValueError(f"{layout.name}: no free cell with clearance {clearance_m} m")
    lab = components(layout, radius_m)
    for _ in range(max_tries):
        s = cells[int(rng.integers(len(cells)))]
        start = cell_centres(s, layout.origin_m, layout.resolution_m)
        # the cells in range of the field cut off at the range (the full field's values)
        idx, dist = distances_within(
            layout,
            start,
            cells,
            radius_m,
            min_geodesic_m,
            max_geodesic_m,
            component=lab[s[0], s[1]],
        )
        if idx.size:
            k = int(rng.integers(idx.size))
            g = cells[idx[k]]
            goal = cell_centres(g, layout.origin_m, layout.resolution_m)
            return start, goal, float(dist[k])
    raise ValueError(
        f"{layout.name}: no start/goal pair with clearance {clearance_m} m and geodesic "
        f"distance in "
        f"[{min_geodesic_m}, {max_geodesic_m}] m after {max_tries} starts"
    )
