"""Semantic attractors: places beside shelves, tables, counters and sofas where pedestrians
linger and gather (paper section 1: "customers tend to linger and gather under shelves";
DESIGN.md, "HERO-Sim").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from heronav.geometry import cell_centres
from heronav.layouts.categories import CATEGORY_IDS
from heronav.layouts.layout import Layout, distance_transform
from heronav.layouts.routing import (
    BODY_RADIUS_M,
    UnreachableError,
    _far_message,
    _grid,
    _snap,
    components,
    snap_to_free,
    traversable,
)
from heronav.layouts.sampling import free_cells

DWELL_S: dict[str, tuple[float, float]] = {
    "cabinet": (5.0, 20.0),
    "table": (10.0, 40.0),
    "counter": (10.0, 30.0),
    "sofa": (20.0, 60.0),
}
"""Uniform dwell-time range per attractor category (seconds; our choice, see docs/layouts.md)."""
GAP_M: float = 0.1
"""A lingering pedestrian's body stands this far from the object."""
SPACING_M: float = 0.7
"""Minimum distance between attractors (so several bodies fit side by side)."""


@dataclass(frozen=True)
class Attractors:
    """Attractor points of a layout.

    Attributes:
        positions: ``(K, 2)`` world positions, each with body clearance.
        categories: ``(K,)`` category id of the object it stands beside.
        dwell_range_s: ``(K, 2)`` uniform dwell-time range ``[low, high)`` in seconds.
    """

    positions: np.ndarray
    categories: np.ndarray
    dwell_range_s: np.ndarray

    def __len__(self) -> int:
        return len(self.positions)

    def sample_dwell(self, rng: np.random.Generator, index: np.ndarray | int) -> np.ndarray:
        """Dwell times for the attractors ``index`` (uniform in their ranges)."""
        lo, hi = self.dwell_range_s[index, 0], self.dwell_range_s[index, 1]
        return lo + (hi - lo) * rng.random(np.shape(lo))


def attractors(layout: Layout, radius_m: float = BODY_RADIUS_M) -> Attractors:
    """Attractor points beside every shelf, table, counter and sofa of ``layout``. Cached.

    A point is a free cell whose distance to the object is ``radius_m + GAP_M`` (one cell band),
    with body clearance, in a component of the inflated free space larger than 2 m^2, kept
    greedily in scan order at least ``SPACING_M`` apart. No randomness: attractors are a property
    of the layout.
    """
    key = ("attractors", round(float(radius_m), 6))
    if key in layout._cache:
        return layout._cache[key]
    res = layout.resolution_m
    free = traversable(layout, radius_m)
    lab = components(layout, radius_m)
    sizes = np.bincount(lab.ravel()) * res * res
    big = sizes > 2.0
    big[0] = False
    eligible = free & big[lab]
    positions, cats, dwell = [], [], []
    ring = (radius_m + GAP_M) / res
    chosen_all = np.zeros((0, 2))
    spacing = SPACING_M / res
    for name, rng_s in DWELL_S.items():
        cid = CATEGORY_IDS[name]
        obj = layout.semantic == cid
        if not obj.any():
            continue
        dist = distance_transform(~obj)  # the same distances on every run
        cand = np.argwhere(eligible & (dist >= ring) & (dist < ring + 1.0))
        chosen: list[np.ndarray] = []
        for rc in cand:
            if (((chosen_all - rc) ** 2).sum(axis=1) >= spacing**2).all():
                chosen.append(rc)
                chosen_all = np.vstack([chosen_all, rc])
        for rc in chosen:
            positions.append(cell_centres(rc, layout.origin_m, res))
            cats.append(cid)
            dwell.append(rng_s)
    out = Attractors(
        positions=np.asarray(positions, dtype=np.float64).reshape(-1, 2),
        categories=np.asarray(cats, dtype=np.int64),
        dwell_range_s=np.asarray(dwell, dtype=np.float64).reshape(-1, 2),
    )
    layout._cache[key] = out
    return out


class _GoalSampler:
    """What :func:`sample_pedestrian_goal` reads, per ``(layout, radius)`` (the reset of a
    layout episode samples a goal for every pedestrian). Cached.

    A free point is the centre of one of ``cells``, computed when drawn with the arithmetic
    of ``cell_centres`` (``origin + ((col, row) + 0.5) * resolution``, float by float), and its
    component is that of the cell the centre falls in, as ``np.floor`` finds it.

    Attributes:
        grid: the layout's search grid (free cells, components, snapping frame).
        att: the layout's :func:`attractors`.
        att_labels: ``(K,)`` component of the cell each attractor point falls in.
        cells: the free cells :func:`sample_free_points` draws from.
        origin, resolution: the layout's grid frame as Python floats.

    Args:
        layout: the layout.
        radius_m: body radius.
        att_labels: the attractors' components when known (the layout cache stores them).
    """

    def __init__(
        self, layout: Layout, radius_m: float, *, att_labels: np.ndarray | None = None
    ) -> None:
        self.grid = _grid(layout, radius_m)
        self.att = attractors(layout, radius_m)
        self.cells = free_cells(layout, radius_m)
        if att_labels is None:
            rc = np.floor((self.att.positions - layout.origin_m) / layout.resolution_m)
            rc = rc.astype(int)
            att_labels = self.grid.labels[rc[:, 1], rc[:, 0]]
        self.att_labels = att_labels
        self.origin = (float(layout.origin_m[0]), float(layout.origin_m[1]))
        self.resolution = float(layout.resolution_m)
        self.dwell = [tuple(r) for r in self.att.dwell_range_s.tolist()]
        self._same: dict[int, list[int]] = {}

    def same(self, comp: int) -> list[int]:
        """Indices of the attractors in component ``comp``."""
        if comp not in self._same:
            self._same[comp] = np.flatnonzero(self.att_labels == comp).tolist()
        return self._same[comp]

    def free_point(self, i: int) -> tuple[float, float, int]:
        """``(x, y, component)`` of the centre of free cell ``i``: ``cell_centres(cells[i])``
        and the component of the cell ``floor((centre - origin) / resolution)``."""
        row, col = self.cells[i].tolist()
        ox, oy = self.origin
        res = self.resolution
        x = ox + (col + 0.5) * res
        y = oy + (row + 0.5) * res
        return x, y, int(self.grid.labels[math.floor((y - oy) / res), math.floor((x - ox) / res)])


def _goal_sampler(layout: Layout, radius_m: float) -> _GoalSampler:
    key = ("goal_sampler", round(float(radius_m), 6))
    if key not in layout._cache:
        layout._cache[key] = _GoalSampler(layout, radius_m)
    return layout._cache[key]


def sample_pedestrian_goal(
    layout: Layout,
    rng: np.random.Generator,
    from_xy: np.ndarray,
    attractor_prob: float = 0.5,
    *,
    radius_m: float = BODY_RADIUS_M,
) -> tuple[np.ndarray, float]:
    """A new goal for a pedestrian at ``from_xy``: an attractor (with a dwell time) with
    probability ``attractor_prob``, else a uniform free point (dwell 0); always reachable.

    Draws as before the cached tables (``_GoalSampler``): ``rng.random()`` for the choice, an
    attractor index in the pedestrian's component and its dwell, else up to 100 free points
    (``sample_free_points(layout, rng, 1)``'s draw) until one is in that component.

    Returns:
        ``(goal_xy, dwell_s)``.
    """
    gs = _goal_sampler(layout, radius_m)
    p = np.asarray(from_xy, dtype=np.float64)
    if p.shape != (2,):
        snap_to_free(layout, p, radius_m)  # raises, naming the shape
    r, c = _snap(gs.grid.free, p[0], p[1], gs.grid.frame)  # snap_to_free's cell
    if r < 0:
        raise UnreachableError(_far_message(from_xy))
    comp = int(gs.grid.labels[r, c])
    if len(gs.att) and rng.random() < attractor_prob:
        same = gs.same(comp)
        if same:
            k = same[int(rng.integers(len(same)))]
            lo, hi = gs.dwell[k]  # Attractors.sample_dwell, in Python floats
            return gs.att.positions[k].copy(), lo + (hi - lo) * rng.random()
    n_cells = len(gs.cells)
    if not n_cells:
        raise ValueError(f"{layout.name}: no free cell with clearance {radius_m} m")
    for _ in range(100):
        # rng.integers(n) draws as sample_free_points' rng.integers(n, size=1)[0]
        x, y, label = gs.free_point(int(rng.integers(n_cells)))
        if label == comp:
            return np.array([x, y]), 0.0
    return np.asarray(from_xy, dtype=np.float64).copy(), 0.0
