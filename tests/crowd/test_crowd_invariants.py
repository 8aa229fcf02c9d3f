"""Invariants over long seeded runs: no overlap beyond 1 mm, no entry into obstacles.

Pedestrians simulate with CrowdNav's 0.01 m safety margin on the 0.3 m body (DESIGN.md); the
checks use the true 0.3 m body.
"""

import numpy as np
import pytest
import shapely

from heronav.crowd import ObstacleSet, nash_responsibility, personalities, step
from heronav.crowd.scenarios import circle_crossing, pref_toward, rectangle, room

BODY = 0.3
SIM_RADIUS = BODY + 0.01
TOL = 1e-3


def _check(pos, solids, segments):
    d = np.linalg.norm(pos[:, None] - pos[None], axis=-1)
    np.fill_diagonal(d, np.inf)
    assert d.min() >= 2 * BODY - TOL, f"pedestrian overlap {2 * BODY - d.min():.4f} m"
    for p in pos:
        pt = shapely.Point(p)
        assert not any(s.contains(pt) for s in solids), "pedestrian inside an obstacle"
        if segments is not None:
            assert segments.distance(pt) >= BODY - TOL, "pedestrian body enters an obstacle"


def _run(starts, goal_fn, polys, solids, steps, seed, nash, guard=True):
    rng = np.random.default_rng(seed)
    obstacles = ObstacleSet.from_polygons(polys)
    segs = shapely.MultiLineString([np.vstack([p, p[:1]]) for p in polys]) if polys else None
    n = len(starts)
    _check(starts, solids, segs)
    pos, vel = starts.copy(), np.zeros((n, 2))
    goals = goal_fn(rng, pos, None)
    alpha = nash_responsibility(personalities(np.arange(n), seed)) if nash else None
    radii, vmax = np.full(n, SIM_RADIUS), np.ones(n)
    for _ in range(steps):
        pref = pref_toward(goals, pos)
        pos, vel = step(pos, vel, pref, radii, vmax, obstacles, None, alpha, contact_guard=guard)
        _check(pos, solids, segs)
        goals = goal_fn(rng, pos, goals)
    return pos


@pytest.mark.parametrize(("n", "nash"), [(10, False), (10, True), (20, False), (20, True)])
def test_circle_crossing(n, nash):
    starts, goals = circle_crossing(n, np.random.default_rng(0))

    def goal_fn(rng, pos, current):
        return goals if current is None else current

    end = _run(starts, goal_fn, [], [], 200, seed=1, nash=nash)
    assert np.median(np.linalg.norm(end - goals, axis=1)) < 0.5  # they do get through


@pytest.mark.parametrize("nash", [False, True])
def test_corridor_bidirectional(nash):
    walls = [np.array([[-6.0, 1.25], [6.0, 1.25]]), np.array([[-6.0, -1.25], [6.0, -1.25]])]
    rng = np.random.default_rng(2)
    left = np.stack(
        [
            np.linspace(-5.6, -1.4, 8) + rng.uniform(-0.05, 0.05, 8),
            np.tile([-0.8, 0.0, 0.8, -0.4], 2),
        ],
        1,
    )
    right = np.stack(
        [
            np.linspace(1.4, 5.6, 8) + rng.uniform(-0.05, 0.05, 8),
            np.tile([-0.8, 0.0, 0.8, -0.4], 2),
        ],
        1,
    )
    starts = np.vstack([left, right])
    goals = np.vstack([right + [0.3, 0], left - [0.3, 0]])[:, :] * [1, -1]

    def goal_fn(rng, pos, current):
        return goals if current is None else current

    _run(starts, goal_fn, walls, [], 150, seed=3, nash=nash)


@pytest.mark.parametrize("nash", [False, True])
def test_furnished_room(nash):
    furniture = [
        rectangle((-2.5, 1.5), 1.6, 0.8, 0.0),  # sofa
        rectangle((0.5, 0.0), 1.2, 0.8, 0.3),  # table
        rectangle((2.8, -2.0), 1.0, 0.5, 0.0),  # shelf
        rectangle((-1.5, -1.8), 0.5, 0.5, 0.7),  # chair
        rectangle((2.5, 2.0), 0.6, 0.6, 0.2),  # plant
    ]
    polys = [room(9.0, 6.0)] + furniture
    solids = [shapely.Polygon(p) for p in furniture]
    free = shapely.box(-4.1, -2.6, 4.1, 2.6).difference(shapely.union_all(solids).buffer(0.4))

    def sample(rng, k):
        out = []
        while len(out) < k:
            p = rng.uniform([-4.1, -2.6], [4.1, 2.6])
            if free.contains(shapely.Point(p)):
                out.append(p)
        return np.array(out)

    def goal_fn(rng, pos, current):
        if current is None:
            return sample(rng, len(pos))
        arrived = np.linalg.norm(pos - current, axis=1) < 0.3
        current = current.copy()
        if arrived.any():
            current[arrived] = sample(rng, int(arrived.sum()))
        return current

    rng = np.random.default_rng(4)
    starts = []
    while len(starts) < 12:
        p = sample(rng, 1)[0]
        if all(np.linalg.norm(p - q) > 0.8 for q in starts):
            starts.append(p)
    _run(np.array(starts), goal_fn, polys, solids, 400, seed=5, nash=nash)


def test_plain_orca_overlaps_where_the_guard_is_needed():
    """RVO2's LP3 lets 20 agents crossing a 4 m circle overlap (RVO2 itself: 0.059 m)."""
    starts, goals = circle_crossing(20, np.random.default_rng(0))
    with pytest.raises(AssertionError, match="overlap"):
        _run(starts, lambda rng, pos, cur: goals, [], [], 200, seed=1, nash=False, guard=False)
