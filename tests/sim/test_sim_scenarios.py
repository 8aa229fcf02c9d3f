"""Layout episodes are drawn as before the batched placement and routing of issue #4."""

from __future__ import annotations

import re

import numpy as np
import pytest

from heronav.layouts import (
    UnreachableError,
    geodesic_path,
    load_layout,
    sample_free_points,
    sample_pedestrian_goal,
    sample_start_goal,
)
from heronav.sim import EnvConfig
from heronav.sim.scenarios import layout_episode


def _episode_loop(layout, rng, cfg, n_humans):
    """``layout_episode`` as written before: per-point norms, per-pedestrian goal and route."""
    sc = cfg.scenario
    start, goal, _ = sample_start_goal(
        layout, rng, sc.clearance_m, sc.min_geodesic_m, sc.max_geodesic_m,
        radius_m=cfg.robot.radius_m,
    )  # fmt: skip
    lim_r = cfg.crowd.radius_m + cfg.robot.radius_m + sc.spawn_separation_m
    lim_h = 2 * cfg.crowd.radius_m + sc.spawn_separation_m
    peds: list[np.ndarray] = []
    tries = 0
    while len(peds) < n_humans:
        tries += 1
        if tries > 200:
            break
        for p in sample_free_points(layout, rng, 4 * n_humans, cfg.crowd.radius_m):
            if len(peds) == n_humans:
                break
            if min(np.linalg.norm(p - start), np.linalg.norm(p - goal)) < lim_r:
                continue
            if peds and np.min(np.linalg.norm(np.asarray(peds) - p, axis=1)) < lim_h:
                continue
            peds.append(p)
    ped = np.asarray(peds, dtype=np.float64).reshape(len(peds), 2)
    routes = []
    for p in ped:
        g, dwell = sample_pedestrian_goal(
            layout, rng, p, cfg.crowd.attractor_prob, radius_m=cfg.crowd.radius_m
        )
        try:
            routes.append((geodesic_path(layout, p, g, cfg.crowd.radius_m)[1:], float(dwell)))
        except UnreachableError:
            routes.append((p[None].copy(), 1.0))
    return start, goal, ped, routes


@pytest.mark.parametrize(
    "name",
    ["procthor/house_100", "r2v/84fddc3b9e2acb4f43d450f23c99", "r2v/09a30b61b563f93faf6a6466ffab"],
)
def test_layout_episodes_equal_the_per_pedestrian_loop(name):
    lay = load_layout(name)
    cfg = EnvConfig().replace(scenario={"max_humans": 20})
    for seed in range(12):
        n = (10, 20, 3)[seed % 3]
        a, b = np.random.default_rng(seed), np.random.default_rng(seed)
        try:
            ref = _episode_loop(lay, b, cfg, n)
        except ValueError as e:  # no start/goal pair: the same error, the same draws
            with pytest.raises(ValueError, match=re.escape(str(e))):
                layout_episode(lay, a, cfg, n)
            continue
        out = layout_episode(lay, a, cfg, n)
        for x, y in zip(out[:3], ref[:3], strict=True):
            np.testing.assert_array_equal(x, y)
        assert len(out[3]) == len(ref[3])
        for (wp, dwell), (wp_ref, dwell_ref) in zip(out[3], ref[3], strict=True):
            np.testing.assert_array_equal(wp, wp_ref)
            assert dwell == dwell_ref
        assert a.random() == b.random()
