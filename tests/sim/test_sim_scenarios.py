"""Layout episodes are drawn as before the batched placement and routing of issue #4."""

from __future__ import annotations

import math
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
from heronav.sim.scenarios import crowdnav_humans, layout_episode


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


def _crowdnav_loop(rule, n, rng, start, goal, r, r_robot, circle_r, width, sep, v_pref):
    """CrowdNav's generators as written before the block draws: one scalar draw at a time."""
    pos = [(float(start[0]), float(start[1]))]
    goals = [(float(goal[0]), float(goal[1]))]
    lims = [r + r_robot + sep]

    def clear(x, y, pts):
        for (qx, qy), lim in zip(pts, lims, strict=True):
            dx, dy = qx - x, qy - y
            if math.sqrt(dx * dx + dy * dy) < lim:
                return False
        return True

    for _ in range(n):
        if rule == "circle_crossing":
            while True:
                angle = rng.random() * np.pi * 2
                px_noise = (rng.random() - 0.5) * v_pref
                py_noise = (rng.random() - 0.5) * v_pref
                x = float(circle_r * np.cos(angle) + px_noise)
                y = float(circle_r * np.sin(angle) + py_noise)
                if clear(x, y, pos) and clear(x, y, goals):
                    break
            g = (-x, -y)
        else:
            sign = -1.0 if rng.random() > 0.5 else 1.0
            while True:
                x = rng.random() * width * 0.5 * sign
                y = (rng.random() - 0.5) * width
                if clear(x, y, pos):
                    break
            while True:
                gx = rng.random() * width * 0.5 * -sign
                gy = (rng.random() - 0.5) * width
                if clear(gx, gy, goals):
                    break
            g = (gx, gy)
        pos.append((x, y))
        goals.append(g)
        lims.append(r + r + sep)
    return np.array(pos[1:]).reshape(n, 2), np.array(goals[1:]).reshape(n, 2)


@pytest.mark.parametrize("rule", ["circle_crossing", "square_crossing"])
@pytest.mark.parametrize("n", [0, 1, 5, 10, 16])
@pytest.mark.parametrize("small_blocks", [False, True])
def test_crowdnav_humans_equal_the_scalar_draws(rule, n, small_blocks, monkeypatch):
    """Block draws give CrowdNav's humans bit for bit, and leave the generator where the
    scalar draws leave it (the rest of the episode draws the same numbers); also when tiny
    first blocks put many block ends inside candidates and humans."""
    from heronav.sim import scenarios

    if small_blocks:  # circle blocks stay multiples of 3; square blocks of 1, 2, 4, ... draws
        monkeypatch.setattr(scenarios, "_first_block", lambda n: 3 if rule[0] == "c" else 1)
    args = dict(radius_m=0.3, robot_radius_m=0.3, circle_radius_m=4.0, square_width_m=10.0,
                separation_m=0.2, v_pref=1.0)  # fmt: skip
    start, goal = np.array([0.0, -4.0]), np.array([0.0, 4.0])
    for seed in range(25 if n < 16 else 3):
        rng_a, rng_b = np.random.default_rng(seed), np.random.default_rng(seed)
        pos, goals = crowdnav_humans(rule, n, rng_a, robot_start=start, robot_goal=goal, **args)
        ref_pos, ref_goals = _crowdnav_loop(rule, n, rng_b, start, goal, *args.values())
        assert np.array_equal(pos, ref_pos) and np.array_equal(goals, ref_goals), seed
        assert rng_a.bit_generator.state == rng_b.bit_generator.state, seed
    with pytest.raises(ValueError, match="crowd_rule"):
        crowdnav_humans("ring", 1, rng_a, robot_start=start, robot_goal=goal, **args)


def test_crowdnav_humans_start_over_when_jammed_and_reject_a_crowd_that_cannot_fit(monkeypatch):
    """A jammed placement starts over with the following draws; a crowd that cannot fit at
    all is a ValueError naming the field (CrowdNav's loop would never end)."""
    from heronav.sim import scenarios

    args = dict(radius_m=0.3, robot_radius_m=0.3, circle_radius_m=4.0, square_width_m=10.0,
                separation_m=0.2, v_pref=1.0)  # fmt: skip
    start, goal = np.array([0.0, -4.0]), np.array([0.0, 4.0])
    monkeypatch.setattr(scenarios, "MAX_CANDIDATES", 150)
    # seed 23, 16 humans: the first 150 candidates do not hold the crowd, the next 150 do
    ref = _crowdnav_loop("circle_crossing", 16, np.random.default_rng(23), start, goal,
                         *args.values())  # fmt: skip
    rng = np.random.default_rng(23)
    pos, goals = crowdnav_humans(
        "circle_crossing", 16, rng, robot_start=start, robot_goal=goal, **args
    )
    skip = np.random.default_rng(23)
    skip.random(3 * 150)  # the draws of the jammed placement
    again = _crowdnav_loop("circle_crossing", 16, skip, start, goal, *args.values())
    assert not np.array_equal(pos, ref[0])
    assert np.array_equal(pos, again[0]) and np.array_equal(goals, again[1])
    assert rng.bit_generator.state == skip.bit_generator.state
    monkeypatch.setattr(scenarios, "MAX_CANDIDATES", 200)
    with pytest.raises(ValueError, match=r"n_humans: no room for 40 humans.*circle_radius_m"):
        crowdnav_humans("circle_crossing", 40, rng, robot_start=start, robot_goal=goal, **args)
