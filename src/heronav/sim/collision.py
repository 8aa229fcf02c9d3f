"""Continuous collision checks over a step (DESIGN.md "Reward, outcome, metrics"): the robot's
disc swept along its straight move against the pedestrians' swept discs and the static obstacle
segments. Compiled; one call checks every env.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def point_segment_sq(px, py, ax, ay, bx, by):
    """Squared distance from ``p`` to segment ``ab`` and the parameter on ``ab`` of the closest
    point."""
    dx, dy = bx - ax, by - ay
    ll = dx * dx + dy * dy
    t = 0.0
    if ll > 0.0:
        t = ((px - ax) * dx + (py - ay) * dy) / ll
        t = min(1.0, max(0.0, t))
    cx, cy = ax + t * dx - px, ay + t * dy - py
    return cx * cx + cy * cy, t


@njit(cache=True, inline="always")
def _cross(ax, ay, bx, by):
    return ax * by - ay * bx


@njit(cache=True)
def segment_segment(ax, ay, bx, by, cx, cy, dx, dy):
    """Distance between segments ab and cd, and the parameter on ab of the closest point."""
    rx, ry = bx - ax, by - ay
    sx, sy = dx - cx, dy - cy
    den = _cross(rx, ry, sx, sy)
    if den != 0.0:
        t = _cross(cx - ax, cy - ay, sx, sy) / den
        u = _cross(cx - ax, cy - ay, rx, ry) / den
        if 0.0 <= t <= 1.0 and 0.0 <= u <= 1.0:
            return 0.0, t
    best, tb = point_segment_sq(cx, cy, ax, ay, bx, by)
    d2, t2 = point_segment_sq(dx, dy, ax, ay, bx, by)
    if d2 < best:
        best, tb = d2, t2
    d3, _ = point_segment_sq(ax, ay, cx, cy, dx, dy)
    if d3 < best:
        best, tb = d3, 0.0
    d4, _ = point_segment_sq(bx, by, cx, cy, dx, dy)
    if d4 < best:
        best, tb = d4, 1.0
    return math.sqrt(best), tb


@njit(cache=True, inline="always")
def sweep_pedestrians(p0x, p0y, p1x, p1y, robot_radius, q0, q1, human_radii, active):
    """The robot's disc swept straight from ``p0`` to ``p1`` against the pedestrians' discs
    swept from ``q0 (N, 2)`` to ``q1 (N, 2)`` over the same step (radii ``(N,)``, ``active
    (N,)`` bool).

    Returns ``(d_min, hit, t_hit)``: the smallest surface distance over the step (inf without
    pedestrians), the pedestrian first touched (-1: none) and the fraction of the step at that
    first contact (1.0 when none). The relative motion is linear, so the closest approach is
    the distance from the origin to the segment of relative positions.
    """
    best = math.inf
    first_t = 1.0
    first_i = -1
    for i in range(q0.shape[0]):
        if not active[i]:
            continue
        r0x = q0[i, 0] - p0x
        r0y = q0[i, 1] - p0y
        r1x = q1[i, 0] - p1x
        r1y = q1[i, 1] - p1y
        rad = robot_radius + human_radii[i]
        d2, _ = point_segment_sq(0.0, 0.0, r0x, r0y, r1x, r1y)
        surf = math.sqrt(d2) - rad
        if surf < best:
            best = surf
        if surf < 0.0:
            # First contact time: |r0 + (r1 - r0) t| = rad, smallest root in [0, 1].
            wx, wy = r1x - r0x, r1y - r0y
            a = wx * wx + wy * wy
            b = 2.0 * (r0x * wx + r0y * wy)
            c = r0x * r0x + r0y * r0y - rad * rad
            t = 0.0
            if c > 0.0 and a > 0.0:
                disc = max(b * b - 4.0 * a * c, 0.0)
                t = min(1.0, max(0.0, (-b - math.sqrt(disc)) / (2.0 * a)))
            if first_i < 0 or t < first_t:
                first_t = t
                first_i = i
    return best, first_i, first_t


@njit(cache=True, inline="always")
def sweep_segments(p0x, p0y, p1x, p1y, robot_radius, segs, lo, hi):
    """The robot's disc swept straight from ``p0`` to ``p1`` against obstacle segments
    ``segs[lo:hi]`` (``(S, 4)`` rows ``ax, ay, bx, by``).

    Returns ``(d_obst, t_obst)``: the smallest distance between the path and a segment minus
    the radius (negative: collision; inf without segments) and the fraction of the step at that
    closest approach.
    """
    dob = math.inf
    tob = 1.0
    for s in range(lo, hi):
        d, t = segment_segment(
            p0x, p0y, p1x, p1y, segs[s, 0], segs[s, 1], segs[s, 2], segs[s, 3]
        )  # fmt: skip
        if d < dob:
            dob = d
            tob = t
    return dob - robot_radius, tob


@njit(cache=True)
def sweep_collisions(
    p0,
    p1,
    robot_radius,
    q0,
    q1,
    human_radii,
    active,
    segs,
    seg_off,
    env_layout,
    d_min,
    hit_human,
    t_human,
    d_obst,
    t_obst,
):
    """Swept-disc collision tests of one step for every env (outputs written in place):
    :func:`sweep_pedestrians` and :func:`sweep_segments` per env.

    Args:
        p0, p1: ``(E, 2)`` robot position at the start and end of the step (straight motion).
        robot_radius: ``(E,)`` robot radii.
        q0, q1: ``(E, N, 2)`` pedestrian positions at the start and end of the step.
        human_radii: ``(E, N)`` pedestrian radii (the true 0.3 m, not the ORCA radius).
        active: ``(E, N)`` bool.
        segs: ``(S, 4)`` obstacle segments ``(ax, ay, bx, by)`` of every layout, concatenated.
        seg_off: ``(L + 1,)`` segment offsets per layout; env ``e`` uses layout ``env_layout[e]``
            (``-1``: no obstacles).
        d_min: out ``(E,)`` smallest surface distance to any pedestrian over the step (inf: none).
        hit_human: out ``(E,)`` index of the pedestrian first touched during the step, or -1.
        t_human: out ``(E,)`` fraction of the step at that first contact (1.0 when none).
        d_obst: out ``(E,)`` smallest distance between the robot's path and an obstacle segment,
            minus its radius (negative: collision).
        t_obst: out ``(E,)`` fraction of the step at the closest approach to that segment.
    """
    for e in range(q0.shape[0]):
        p0x, p0y, p1x, p1y = p0[e, 0], p0[e, 1], p1[e, 0], p1[e, 1]
        d_min[e], hit_human[e], t_human[e] = sweep_pedestrians(
            p0x, p0y, p1x, p1y, robot_radius[e], q0[e], q1[e], human_radii[e], active[e]
        )
        lay = env_layout[e]
        lo = seg_off[lay] if lay >= 0 else 0
        hi = seg_off[lay + 1] if lay >= 0 else 0
        d_obst[e], t_obst[e] = sweep_segments(p0x, p0y, p1x, p1y, robot_radius[e], segs, lo, hi)


def pack_segments(segment_sets: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Concatenate ``(S_l, 2, 2)`` segment arrays into ``(S, 4)`` and ``(L + 1,)`` offsets."""
    segs = [np.asarray(s, dtype=np.float64).reshape(-1, 4) for s in segment_sets]
    off = np.zeros(len(segs) + 1, dtype=np.int64)
    off[1:] = np.cumsum([len(s) for s in segs])
    flat = np.concatenate(segs) if segs else np.zeros((0, 4))
    return np.ascontiguousarray(flat.reshape(-1, 4)), off
