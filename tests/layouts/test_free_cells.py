"""Free cells (starts, goals, pedestrian spawns) keep their clearance to the obstacle polygons
that collisions use, not only to the obstacle cells of the grid."""

from __future__ import annotations

import numpy as np
import pytest

from heronav.geometry import cell_centres
from heronav.geometry.polygons import point_segment_distance
from heronav.layouts import load_layout
from heronav.layouts.routing import traversable
from heronav.layouts.sampling import free_cells

# layouts whose traced polygons reach up to 8.7 mm beyond the obstacle cells at the limit
NAMES = ("r2v/115c3a7a64424e4f2a7b94bb7d1f", "r2v/e0640c1cbe50a3dba16d910eb8d2")


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("clearance", [0.3, 0.35])
def test_free_cells_clear_the_obstacle_edges(name, clearance):
    lay = load_layout(name)
    cells = free_cells(lay, clearance)
    pts = cell_centres(cells, lay.origin_m, lay.resolution_m)
    segs = lay.obstacle_segments()
    d = np.concatenate(
        [point_segment_distance(pts[i : i + 2048], segs).min(1) for i in range(0, len(pts), 2048)]
    )
    assert d.min() >= clearance
    # the exact check removes only the few cells at the limit the grid lets through
    grid = np.argwhere(traversable(lay, clearance))
    assert 0 < len(grid) - len(cells) < 0.01 * len(grid)
