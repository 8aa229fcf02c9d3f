"""Episode generators (paper sections 4.1, 6.1): CrowdNav's circle and square crossing for the
``crowd`` setting, and free-space sampling in a layout for ``crowd+env``. Every draw comes from
the generator passed in (the env's ``np_random``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from heronav.common.errors import UserInputError
from heronav.layouts import (
    Layout,
    UnreachableError,
    geodesic_paths,
    sample_free_points,
    sample_pedestrian_goal,
    sample_start_goal,
)
from heronav.sim.config import EnvConfig

MAX_CANDIDATES = 1 << 21
"""Candidate positions :func:`crowdnav_humans` draws for one episode before it starts over.

CrowdNav's rejection loops never give up, and a crowd can jam. At 20 humans on the 4 m circle
(seeds 0-9,999 of ``np.random.default_rng``) a placement took a median 1,607 candidates (99th
percentile 38,000), two took 1.2 million, and three found no place in 8.4 million. Starting
over changes only episodes that take more than this many candidates."""
MAX_RESTARTS = 8
"""Placements that jam before :func:`crowdnav_humans` gives up (a crowd too large to fit)."""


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
    After ``3 * MAX_CANDIDATES`` draws (:data:`MAX_CANDIDATES` circle candidates) without a full
    crowd, the placement starts over with the draws that follow (CrowdNav would loop forever);
    ``ValueError`` after :data:`MAX_RESTARTS` such starts.

    Returns:
        ``(starts, goals)``, each ``(n, 2)``.
    """
    # Rejection sampling draws many candidates (tens of thousands at 20 humans on the 4 m
    # circle), so the draws are taken in blocks from the generator and tested in compiled
    # code, each block continuing where the previous one stopped; at the end the generator is
    # set to where the scalar draws one at a time would have left it. The arithmetic is that
    # of the scalar formulation, in the same order.
    lims = np.full(n + 1, radius_m + radius_m + separation_m)
    lims[0] = radius_m + robot_radius_m + separation_m
    if rule not in ("circle_crossing", "square_crossing"):
        raise ValueError(f"crowd_rule: {rule!r} is not circle_crossing or square_crossing")
    pos = np.empty((n + 1, 2))
    goals = np.empty((n + 1, 2))
    pos[0] = robot_start
    goals[0] = robot_goal
    bit_gen = rng.bit_generator
    cap = 3 * MAX_CANDIDATES
    at = np.array([1.0, 0.0, 0.0, 0.0, 0.0])  # where the placement stands (see _square_place)
    left = np.empty(0)  # draws of the last block not taken yet (a square candidate takes 2)
    spent, size, restarts = 0, _first_block(n), 0
    while True:
        saved = bit_gen.state
        take = min(size, cap - spent)
        fresh = rng.random(take)
        u = np.concatenate((left, fresh)) if left.size else fresh
        spent += take
        if rule == "circle_crossing":  # three draws a candidate; blocks of multiples of 3
            angle = u[0::3] * np.pi * 2
            xs = circle_radius_m * np.cos(angle) + (u[1::3] - 0.5) * v_pref
            ys = circle_radius_m * np.sin(angle) + (u[2::3] - 0.5) * v_pref
            done, k = _circle_place(xs, ys, pos, goals, lims, at)
        else:
            done, k = _square_place(u, square_width_m, pos, goals, lims, at)
        if done:
            bit_gen.state = saved
            rng.random(k - left.size)  # this block's draws the candidates took
            return pos[1:], goals[1:]
        left = u[k:]
        if spent < cap:
            size *= 2
            continue
        # jammed: start over with the draws that follow
        restarts += 1
        if restarts == MAX_RESTARTS:
            where = (
                f"the circle of radius {circle_radius_m} m (scenario.circle_radius_m)"
                if rule == "circle_crossing"
                else f"the square of side {square_width_m} m (scenario.square_width_m)"
            )
            raise UserInputError(
                f"n_humans: no room for {n} humans on {where}: {MAX_RESTARTS} placements "
                f"of {MAX_CANDIDATES} candidates each jammed"
            )
        at[:] = (1.0, 0.0, 0.0, 0.0, 0.0)
        left = np.empty(0)
        spent, size = 0, _first_block(n)


def _first_block(n: int) -> int:
    """Draws in the first block of :func:`crowdnav_humans` (a multiple of 3)."""
    return 3 * (8 * n + 16)


@njit(cache=True, inline="always")
def _clear(x, y, pts, lims, k):
    """Whether ``(x, y)`` is at least ``lims[i]`` from each of ``pts[:k]``."""
    for i in range(k):
        dx = pts[i, 0] - x
        dy = pts[i, 1] - y
        if math.sqrt(dx * dx + dy * dy) < lims[i]:
            return False
    return True


@njit(cache=True)
def _circle_place(xs, ys, pos, goals, lims, at):
    """Circle crossing on the candidate starts ``(xs[a], ys[a])`` (three draws each), from
    human ``at[0]`` on: fills rows of ``pos`` / ``goals`` (row 0 is the robot). Returns
    ``(done, draws taken)``; when not done every candidate was taken and ``at[0]`` is the
    human still to place."""
    h = int(at[0])
    a = 0
    while h < pos.shape[0]:
        if a == xs.shape[0]:
            break
        x = xs[a]
        y = ys[a]
        a += 1
        if _clear(x, y, pos, lims, h) and _clear(x, y, goals, lims, h):
            pos[h, 0] = x
            pos[h, 1] = y
            goals[h, 0] = -x
            goals[h, 1] = -y
            h += 1
    at[0] = h
    return h == pos.shape[0], 3 * a


@njit(cache=True)
def _square_place(u, width, pos, goals, lims, at):
    """Square crossing on the uniform draws ``u``, from where ``at = (human, stage, sign, x,
    y)`` stands (stage 0: the side is drawn next, 1: the start, 2: the goal of the accepted
    start ``(x, y)``): fills rows of ``pos`` / ``goals`` (row 0 is the robot). Returns
    ``(done, draws taken)``; a candidate is not begun without its two draws, and ``at`` is
    updated where not done."""
    h = int(at[0])
    stage = int(at[1])
    sign = at[2]
    x = at[3]
    y = at[4]
    k = 0
    m = u.shape[0]
    while h < pos.shape[0]:
        if stage == 0:
            if k + 1 > m:
                break
            sign = -1.0 if u[k] > 0.5 else 1.0
            k += 1
            stage = 1
        elif stage == 1:
            if k + 2 > m:
                break
            x = u[k] * width * 0.5 * sign
            y = (u[k + 1] - 0.5) * width
            k += 2
            if _clear(x, y, pos, lims, h):
                stage = 2
        else:
            if k + 2 > m:
                break
            gx = u[k] * width * 0.5 * -sign
            gy = (u[k + 1] - 0.5) * width
            k += 2
            if _clear(gx, gy, goals, lims, h):
                pos[h, 0] = x
                pos[h, 1] = y
                goals[h, 0] = gx
                goals[h, 1] = gy
                h += 1
                stage = 0
    at[0] = h
    at[1] = stage
    at[2] = sign
    at[3] = x
    at[4] = y
    return h == pos.shape[0], k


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
