"""Episode generators (paper sections 4.1, 6.1): CrowdNav's circle and square crossing for the
``crowd`` setting, and free-space sampling in a layout for ``crowd+env``. Every draw comes from
the generator passed in (the env's ``np_random``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from heronav.layouts import (
    Layout,
    UnreachableError,
    geodesic_paths,
    sample_free_points,
    sample_pedestrian_goal,
    sample_start_goal,
)
from heronav.sim.config import EnvConfig


def crowdnav_humans(
    rule: str,
    n: int,
    rng: np.random.Generator,
    *,
    robot_start: np.ndarray,
    robot_goal: np.ndarray,
    radius_m: float,
    robot_radius_m: float,
    circle_radius_m: float,
    square_width_m: float,
    separation_m: float,
    v_pref: float,
) -> tuple[np.ndarray, np.ndarray]:
    """CrowdNav's ``generate_circle_crossing_human`` / ``generate_square_crossing_human``.

    Circle: a uniform angle on the circle plus uniform noise of +-0.5 v_pref on x and y, goal at
    the antipode; rejected while the start is within ``r_i + r_j + separation`` of any earlier
    agent's position or goal (the robot first). Square: start uniform in a random half of the
    square, goal uniform in the other half; start tested against positions, goal against goals.

    Returns:
        ``(starts, goals)``, each ``(n, 2)``.
    """
    # Scalar Python arithmetic (the operations of the array formulation, in the same order):
    # rejection sampling draws many candidates and array calls would dominate the reset.
    pos = [(float(robot_start[0]), float(robot_start[1]))]
    goals = [(float(robot_goal[0]), float(robot_goal[1]))]
    lims = [radius_m + robot_radius_m + separation_m]
    lim_h = radius_m + radius_m + separation_m

    def clear(x: float, y: float, pts: list[tuple[float, float]]) -> bool:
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
                x = float(circle_radius_m * np.cos(angle) + px_noise)
                y = float(circle_radius_m * np.sin(angle) + py_noise)
                if clear(x, y, pos) and clear(x, y, goals):
                    break
            g = (-x, -y)
        elif rule == "square_crossing":
            sign = -1.0 if rng.random() > 0.5 else 1.0
            while True:
                x = rng.random() * square_width_m * 0.5 * sign
                y = (rng.random() - 0.5) * square_width_m
                if clear(x, y, pos):
                    break
            while True:
                gx = rng.random() * square_width_m * 0.5 * -sign
                gy = (rng.random() - 0.5) * square_width_m
                if clear(gx, gy, goals):
                    break
            g = (gx, gy)
        else:
            raise ValueError(f"crowd_rule: {rule!r} is not circle_crossing or square_crossing")
        pos.append((x, y))
        goals.append(g)
        lims.append(lim_h)
    return (
        np.array(pos[1:], dtype=np.float64).reshape(n, 2),
        np.array(goals[1:], dtype=np.float64).reshape(n, 2),
    )


def crowdnav_new_goal(cfg: EnvConfig, rng: np.random.Generator) -> np.ndarray:
    """A new goal for a pedestrian that arrived in the ``crowd`` setting (non-stop humans)."""
    sc = cfg.scenario
    if sc.crowd_rule == "circle_crossing":
        a = rng.random() * 2 * np.pi
        return sc.circle_radius_m * np.array([np.cos(a), np.sin(a)])
    return (rng.random(2) - 0.5) * sc.square_width_m


def _routes(
    layout: Layout, starts: np.ndarray, goals: np.ndarray, dwells: list[float], radius_m: float
) -> list[tuple[np.ndarray, float]]:
    """``(waypoints after the start, dwell)`` per pedestrian: ``geodesic_path(...)[1:]`` for
    every row in one compiled call (``geodesic_paths``); an unreachable goal leaves the
    pedestrian standing for 1 s."""
    out = []
    for p, wp, dwell in zip(
        starts, geodesic_paths(layout, starts, goals, radius_m), dwells, strict=True
    ):
        if isinstance(wp, UnreachableError):
            out.append((np.asarray(p, dtype=np.float64)[None].copy(), 1.0))
        else:
            out.append((wp[1:], float(dwell)))
    return out


def layout_pedestrian_goal(
    layout: Layout, rng: np.random.Generator, from_xy: np.ndarray, cfg: EnvConfig
) -> tuple[np.ndarray, float]:
    """A new goal and its route for a pedestrian in a layout: ``(waypoints (K, 2), dwell_s)``.

    The goal is an attractor (with a dwell) with probability ``attractor_prob``, else a free point
    (DESIGN.md "HERO-Sim"). An unreachable goal (rare: snapping) leaves it standing for 1 s.
    """
    goal, dwell = sample_pedestrian_goal(
        layout, rng, from_xy, cfg.crowd.attractor_prob, radius_m=cfg.crowd.radius_m
    )
    (out,) = _routes(layout, np.asarray(from_xy)[None], goal[None], [dwell], cfg.crowd.radius_m)
    return out


@njit(cache=True)
def _place(cand, near, lim_h, peds, n):
    """Append to ``peds[:n]`` each candidate point (in order) not ``near`` the robot's start or
    goal and at least ``lim_h`` from every pedestrian placed so far, until ``peds`` is full;
    returns the new count. The distance is ``np.linalg.norm(peds - p, axis=1)``'s
    ``sqrt(dx * dx + dy * dy)``."""
    for j in range(cand.shape[0]):
        if n == peds.shape[0]:
            break
        if near[j]:
            continue
        clear = True
        for i in range(n):
            dx = peds[i, 0] - cand[j, 0]
            dy = peds[i, 1] - cand[j, 1]
            if math.sqrt(dx * dx + dy * dy) < lim_h:
                clear = False
                break
        if clear:
            peds[n, 0] = cand[j, 0]
            peds[n, 1] = cand[j, 1]
            n += 1
    return n


def layout_episode(
    layout: Layout, rng: np.random.Generator, cfg: EnvConfig, n_humans: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[tuple[np.ndarray, float]]]:
    """Robot start and goal (free space, geodesic distance in range) and pedestrians.

    Pedestrians start at free points at least ``r_i + r_j + separation`` from the robot's start
    and goal and from each other, each with a sampled goal and its geodesic route. Where 200
    rounds of sampling cannot place ``n_humans`` (a small apartment), the episode has as many
    as were placed. Each round draws ``4 n_humans`` candidates and takes them in order
    (:func:`_place`); the goals are drawn pedestrian by pedestrian, then routed in one call.

    Returns:
        ``(robot_start, robot_goal, ped_starts (n, 2), routes)``, ``routes[i] = (wp, dwell)``.
    """
    sc = cfg.scenario
    start, goal, _ = sample_start_goal(
        layout,
        rng,
        sc.clearance_m,
        sc.min_geodesic_m,
        sc.max_geodesic_m,
        radius_m=cfg.robot.radius_m,
    )
    lim_r = cfg.crowd.radius_m + cfg.robot.radius_m + sc.spawn_separation_m
    lim_h = 2 * cfg.crowd.radius_m + sc.spawn_separation_m
    peds = np.empty((n_humans, 2))
    n = 0
    tries = 0
    while n < n_humans:
        tries += 1
        if tries > 200:
            # A layout too small for the crowd holds as many as fit (docs/env.md); the episode
            # row records the crowd size it had.
            break
        cand = sample_free_points(layout, rng, 4 * n_humans, cfg.crowd.radius_m)
        # np.linalg.norm(p - start) is sqrt((p - start).dot(p - start)); np.vecdot takes the
        # same dot product per row, so the test is the per-point one bit for bit.
        ds, dg = cand - start, cand - goal
        near = np.minimum(np.sqrt(np.vecdot(ds, ds)), np.sqrt(np.vecdot(dg, dg))) < lim_r
        n = _place(cand, near, lim_h, peds, n)
    ped = peds[:n].copy()
    goals = np.empty((n, 2))
    dwells = []
    for i in range(n):
        goals[i], dwell = sample_pedestrian_goal(
            layout, rng, ped[i], cfg.crowd.attractor_prob, radius_m=cfg.crowd.radius_m
        )
        dwells.append(dwell)
    return start, goal, ped, _routes(layout, ped, goals, dwells, cfg.crowd.radius_m)
