"""Semantic attractors: places beside shelves, tables, counters and sofas where pedestrians
linger and gather (paper section 1: "customers tend to linger and gather under shelves";
DESIGN.md, "HERO-Sim").
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from heronav.geometry import cell_centres
from heronav.layouts.categories import CATEGORY_IDS
from heronav.layouts.layout import Layout
from heronav.layouts.routing import BODY_RADIUS_M, components, traversable
from heronav.layouts.sampling import sample_free_points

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
        dist = cv2.distanceTransform((~obj).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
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

    Returns:
        ``(goal_xy, dwell_s)``.
    """
    from heronav.layouts.routing import snap_to_free

    lab = components(layout, radius_m)
    s = snap_to_free(layout, from_xy, radius_m)
    comp = lab[s[0], s[1]]
    att = attractors(layout, radius_m)
    if len(att) and rng.random() < attractor_prob:
        rc = np.floor((att.positions - layout.origin_m) / layout.resolution_m).astype(int)[:, ::-1]
        same = np.flatnonzero(lab[rc[:, 0], rc[:, 1]] == comp)
        if same.size:
            k = int(same[int(rng.integers(same.size))])
            return att.positions[k].copy(), float(att.sample_dwell(rng, k))
    for _ in range(100):
        p = sample_free_points(layout, rng, 1, radius_m)[0]
        r, c = np.floor((p - layout.origin_m) / layout.resolution_m).astype(int)[::-1]
        if lab[r, c] == comp:
            return p, 0.0
    return np.asarray(from_xy, dtype=np.float64).copy(), 0.0
