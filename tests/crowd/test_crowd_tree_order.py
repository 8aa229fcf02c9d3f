"""The order of tied obstacle neighbours: the kernel's ``_tree_before`` (with its stored
meeting points of successive edges) against RVO2's tree query written as a plain traversal."""

import numpy as np
import pytest

from heronav.crowd import ObstacleSet
from heronav.crowd.kernel import _tree_before
from heronav.crowd.orca import pack_obstacles
from heronav.crowd.scenarios import ring_of_rectangles
from heronav.layouts import load_layout


def query_order(obs_f, obs_i, px, py):
    """Edges in the order RVO2's ``queryObstacleTreeRecursive`` visits them at ``(px, py)``
    (no range pruning: it removes edges, it does not reorder them): the child on the agent's
    left side first when the agent is left of or on the node's line, then the node, then the
    other child."""
    roots = [v for v in range(obs_i.shape[0]) if obs_i[v, 5] == -1]
    order = []

    def visit(v):
        if v == -1:
            return
        ax, ay = obs_f[v, :2]
        bx, by = obs_f[obs_i[v, 0], :2]
        left = (ax - px) * (by - ay) - (ay - py) * (bx - ax) >= 0.0  # RVO2 leftOf(a, b, p)
        near, far = (obs_i[v, 3], obs_i[v, 4]) if left else (obs_i[v, 4], obs_i[v, 3])
        visit(near)
        order.append(v)
        visit(far)

    for r in roots:  # one tree per packed layout
        visit(r)
    return order


def obstacle_sets():
    room = np.array([[0.0, 0.0], [0.0, 6.0], [8.0, 6.0], [8.0, 0.0]])  # enclosing wall (cw)
    wall = np.array([[2.0, 2.0], [5.0, 2.0]])  # two-sided wall
    table = np.array([[5.5, 3.5], [7.0, 3.5], [7.0, 4.5], [5.5, 4.5]])
    ell = np.array([[1.0, 3.0], [3.0, 3.0], [3.0, 3.5], [1.5, 3.5], [1.5, 5.0], [1.0, 5.0]])
    house = load_layout("procthor/house_100")
    return {
        "ring": [ObstacleSet.from_polygons(ring_of_rectangles(4.0))],
        "room": [ObstacleSet.from_polygons([room, wall, table, ell])],
        "house_100": [ObstacleSet.from_polygons(house.obstacle_polygons)],
        "two layouts": [
            ObstacleSet.from_polygons([room, table]),
            ObstacleSet.from_polygons(ring_of_rectangles(4.0)),
        ],
    }


@pytest.mark.parametrize("name", ["ring", "room", "house_100", "two layouts"])
def test_tree_before_matches_the_query_order(name):
    pk = pack_obstacles(obstacle_sets()[name], 5.3)
    obs_f, obs_i = pk.obs_f, pk.obs_i
    v = obs_i.shape[0]
    lo = obs_f[:, :2].min(axis=0) - 1.0
    hi = obs_f[:, :2].max(axis=0) + 1.0
    rng = np.random.default_rng(0)
    points = rng.uniform(lo, hi, size=(60, 2))
    # points exactly on vertices and on node lines take the ">= 0" side
    points = np.vstack([points, obs_f[rng.choice(v, 10), :2]])
    successors = [(e, int(obs_i[e, 0])) for e in range(v)]
    root = np.arange(v)
    for _ in range(v):
        root = np.where(obs_i[root, 5] >= 0, obs_i[root, 5], root)
    others = [tuple(rng.choice(v, 2, replace=False)) for _ in range(200)]
    others = [(a, b) for a, b in others if root[a] == root[b]]  # a kernel never mixes layouts
    checked = 0
    for px, py in points:
        pos = {e: k for k, e in enumerate(query_order(obs_f, obs_i, px, py))}
        assert len(pos) == v
        for e1, e2 in successors + others:
            want = pos[e1] < pos[e2]
            assert _tree_before(e1, e2, px, py, obs_f, obs_i) == want, (name, px, py, e1, e2)
            assert _tree_before(e2, e1, px, py, obs_f, obs_i) == (not want)
            checked += 1
    assert checked > 1000
