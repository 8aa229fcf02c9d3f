"""The reference search of ``heronav.layouts.routing``: scikit-image's ``MCP_Geometric`` (a fresh
one per query), which the compiled search replicates bit for bit (same distances, same cell
paths, same ties), and the routes composed of their separate steps.

For tests and benchmarks only:

- :func:`mcp`: an ``MCP_Geometric`` over the inflated grid of a layout.
- :class:`MCPSearch`: a ``routing.Search`` on it (cell paths, distance fields, the distances of
  a set of cells, routes).
- :func:`geodesic_path_steps`: ``routing.geodesic_path`` composed of the separate steps (snap,
  component test, cell path, string pulling, waypoints), which ``_routes.paths`` fuses.
- :func:`use_skimage_search`: within a block, every routing query (and so sampling and episode
  resets) runs on :class:`MCPSearch` (``tests/layouts/test_routing_search.py``,
  ``benchmarks/layouts.py``, ``benchmarks/env_throughput.py --compare-skimage``).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
from skimage.graph import MCP_Geometric

from heronav.geometry import cell_centres
from heronav.layouts._routes import smooth
from heronav.layouts.layout import Layout
from heronav.layouts.routing import (
    BODY_RADIUS_M,
    LOS_STEP_CELLS,
    Search,
    UnreachableError,
    components,
    path_cells,
    snap_to_free,
    traversable,
    using_search,
)


def mcp(layout: Layout, radius_m: float) -> MCP_Geometric:
    """A fresh scikit-image ``MCP_Geometric`` over the inflated grid: cost 1 on the
    :func:`~heronav.layouts.routing.traversable` cells, ``inf`` elsewhere (cached per radius)."""
    key = ("costs", round(float(radius_m), 6))
    if key not in layout._cache:
        layout._cache[key] = np.where(traversable(layout, radius_m), 1.0, np.inf)
    return MCP_Geometric(layout._cache[key], fully_connected=True)


class MCPSearch:
    """``routing.Search`` with a fresh :func:`mcp` per query."""

    def path_cells(
        self, layout: Layout, s: np.ndarray, g: np.ndarray, radius_m: float
    ) -> np.ndarray:
        m = mcp(layout, radius_m)
        costs, _ = m.find_costs([tuple(s)], [tuple(g)])
        if not np.isfinite(costs[g[0], g[1]]):
            return np.empty((0, 2))
        return np.asarray(m.traceback(tuple(g)), dtype=np.float64)

    def distance_field(
        self, layout: Layout, s: np.ndarray, radius_m: float, max_m: float
    ) -> np.ndarray:
        costs, _ = mcp(layout, radius_m).find_costs([tuple(s)])
        d = np.asarray(costs) * layout.resolution_m
        d[d > max_m] = np.inf
        return d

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
        d = self.distance_field(layout, s, radius_m, max_m)[cells[:, 0], cells[:, 1]]
        ok = (d >= min_m) & (d <= max_m) & np.isfinite(d)
        ok &= components(layout, radius_m)[cells[:, 0], cells[:, 1]] == label
        idx = np.flatnonzero(ok)
        return idx, d[idx]

    def paths(
        self, layout: Layout, starts: np.ndarray, goals: np.ndarray, radius_m: float
    ) -> list[np.ndarray | UnreachableError]:
        out: list[np.ndarray | UnreachableError] = []
        for s, g in zip(starts, goals, strict=True):
            try:
                out.append(geodesic_path_steps(layout, s, g, radius_m, search=self))
            except UnreachableError as e:
                out.append(e)
        return out


def geodesic_path_steps(
    layout: Layout,
    start_xy: np.ndarray,
    goal_xy: np.ndarray,
    radius_m: float = BODY_RADIUS_M,
    *,
    search: Search | None = None,
) -> np.ndarray:
    """``routing.geodesic_path`` composed of the separate steps, with the cell path of
    ``routing.path_cells`` on ``search`` (default: the one routing's queries run on): what
    ``_routes.paths`` fuses.

    Raises:
        UnreachableError: as ``routing.geodesic_path``, with the same messages.
    """
    s = snap_to_free(layout, start_xy, radius_m)
    g = snap_to_free(layout, goal_xy, radius_m)
    lab = components(layout, radius_m)
    if lab[s[0], s[1]] != lab[g[0], g[1]]:
        raise UnreachableError(
            f"{layout.name}: goal {tuple(np.round(goal_xy, 3))} is not reachable from "
            f"{tuple(np.round(start_xy, 3))} with radius {radius_m} m"
        )
    cells = path_cells(layout, s, g, radius_m, search=search)
    keep = smooth(~traversable(layout, radius_m), cells, LOS_STEP_CELLS)
    pts = cell_centres(cells[keep], layout.origin_m, layout.resolution_m)
    pts[0] = start_xy
    if len(pts) == 1:
        pts = np.vstack([pts, pts])
    pts[-1] = goal_xy
    return pts


@contextmanager
def use_skimage_search() -> Iterator[None]:
    """Within the block, every routing query runs on :class:`MCPSearch` instead of the compiled
    search (``routing.using_search``): the public functions of ``routing`` and everything that
    calls them (start/goal sampling, episode resets). Both give the same paths and
    distances (``tests/layouts/test_routing_search.py``)."""
    with using_search(MCPSearch()):
        yield
