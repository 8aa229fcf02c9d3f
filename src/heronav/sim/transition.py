"""The one transition of HERO-Sim (paper sections 3, 4; DESIGN.md "Performance design").

One definition, compiled, of each part of a robot step:

* :func:`robot_motion`: the robot's velocity and heading after an action (holonomic or
  unicycle, :mod:`heronav.sim.actions`);
* swept collisions: :func:`heronav.sim.collision.sweep_pedestrians` and
  :func:`heronav.sim.collision.sweep_segments`;
* :func:`step_outcome`: the outcome precedence (pedestrian > obstacle > goal > timeout) and
  the reward of Eq. 2.

The env's step calls them through two fused kernels around the crowd core's compiled step,
:func:`before_crowd` (robot motion, waypoint steering and the crowd's inputs) and
:func:`after_crowd` (pedestrian update, collisions, history, arrivals, outcome and reward);
the lookahead of every policy calls them through :func:`evaluate_actions` (all actions of all
envs against predicted pedestrians) and the clairvoyant search
(:mod:`heronav.policies.clairvoyant`) per candidate step.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from heronav.sim.collision import (
    point_segment_sq,
    sweep_collisions,
    sweep_pedestrians,
    sweep_segments,
)
from heronav.sim.config import EnvConfig
from heronav.sim.state import (
    OUTCOME_COLLISION_HUMAN,
    OUTCOME_COLLISION_OBSTACLE,
    OUTCOME_RUNNING,
    OUTCOME_SUCCESS,
    OUTCOME_TIMEOUT,
)

# Layout of the float parameter vector of the kernels.
P_DT, P_ARRIVAL, P_V_PREF, P_GOAL_TOL, P_MAX_STEPS = 0, 1, 2, 3, 4
P_TIME_PEN, P_DIS_W, P_DIS_D, P_R_GOAL, P_R_HUMAN, P_R_OBST = 5, 6, 7, 8, 9, 10
P_UNICYCLE, P_NEW_GOALS, P_TIME_ELAPSED = 11, 12, 13
N_PARAMS = 14

# Rows of the float, int and bool event arrays written by :func:`after_crowd`.
F_REWARD, F_D_MIN, F_D_OBST, F_D_GOAL, F_T_HIT, F_PATH, F_T_OBST = range(7)
I_OUTCOME, I_HIT = range(2)
B_TERM, B_TRUNC, B_COL_H, B_COL_O, B_GOAL = range(5)


def kernel_params(cfg: EnvConfig) -> np.ndarray:
    """The kernels' float parameters of a config."""
    p = np.zeros(N_PARAMS)
    p[P_DT] = cfg.dt_s
    p[P_ARRIVAL] = cfg.crowd.arrival_m
    p[P_V_PREF] = cfg.crowd.max_speed
    p[P_GOAL_TOL] = cfg.robot.goal_tolerance_m
    p[P_MAX_STEPS] = cfg.max_steps
    rw = cfg.reward
    p[P_TIME_PEN] = rw.time_penalty
    p[P_DIS_W] = rw.discomfort_weight
    p[P_DIS_D] = rw.discomfort_dist_m
    p[P_R_GOAL] = rw.goal
    p[P_R_HUMAN] = rw.collision_human
    p[P_R_OBST] = rw.collision_obstacle
    p[P_UNICYCLE] = cfg.robot.kinematics == "unicycle"
    p[P_NEW_GOALS] = cfg.crowd.new_goal_on_arrival
    p[P_TIME_ELAPSED] = rw.time_penalty_mode == "elapsed"
    return p


@njit(cache=True, inline="always")
def robot_motion(unicycle, theta, a0, a1):
    """Velocity and heading after action parameters ``(a0, a1)`` from heading ``theta``.

    Holonomic: the velocity is ``(a0, a1)`` and the heading turns to it (kept when stopped).
    Unicycle: ``(speed, rotation)``; the heading rotates first, then the robot moves along it.
    Returns ``(vx, vy, new_theta)``; the robot moves straight by ``v dt`` over the step.
    """
    if unicycle:
        th = (theta + a1 + math.pi) % (2 * math.pi) - math.pi
        return a0 * math.cos(th), a0 * math.sin(th), th
    th = math.atan2(a1, a0) if math.hypot(a0, a1) > 1e-9 else theta
    return a0, a1, th


@njit(cache=True, inline="always")
def step_outcome(par, t_next, hit, d_obst, d_goal, d_min):
    """Outcome code and reward of Eq. 2 of a step (``par``: :func:`kernel_params`).

    ``t_next``: steps elapsed counting this one; ``hit``: the pedestrian first touched (-1:
    none); ``d_obst``: path clearance to the obstacles (negative: collision); ``d_goal``: the
    end position's distance to the goal; ``d_min``: the smallest surface distance to a
    pedestrian over the step. Precedence: a pedestrian collision (``collision_human``), else an
    obstacle collision (``collision_obstacle``), else the goal within ``goal_tolerance_m``
    (``goal``), else alive: ``-time_penalty T`` (``T = t_next``, or 1 in ``constant`` mode) plus
    ``alpha (d_min - d_dis) dt`` when ``d_min < d_dis``, with the timeout code once ``t_next``
    reaches ``max_steps``.
    """
    if hit >= 0:
        return OUTCOME_COLLISION_HUMAN, par[P_R_HUMAN]
    if d_obst < 0.0:
        return OUTCOME_COLLISION_OBSTACLE, par[P_R_OBST]
    if d_goal < par[P_GOAL_TOL]:
        return OUTCOME_SUCCESS, par[P_R_GOAL]
    r = -par[P_TIME_PEN] * (float(t_next) if par[P_TIME_ELAPSED] != 0.0 else 1.0)
    if d_min < par[P_DIS_D]:
        r = r + par[P_DIS_W] * (d_min - par[P_DIS_D]) * par[P_DT]
    return (OUTCOME_TIMEOUT if t_next >= par[P_MAX_STEPS] else OUTCOME_RUNNING), r


class StepInputs(NamedTuple):
    """``E`` robots and what moves around them over one step (:func:`evaluate_actions`)."""

    robot_pos: np.ndarray
    """``(E, 2)``."""
    robot_theta: np.ndarray
    """``(E,)`` headings."""
    robot_goal: np.ndarray
    """``(E, 2)``."""
    t: np.ndarray
    """``(E,)`` steps elapsed."""
    robot_r: np.ndarray
    """``(E,)`` radii."""
    q0: np.ndarray
    """``(E, N, 2)`` pedestrians at the start of the step (observed, or known)."""
    q1: np.ndarray
    """``(E, N, 2)`` and at its end (predicted, or known)."""
    ped_r: np.ndarray
    """``(E, N)`` radii."""
    active: np.ndarray
    """``(E, N)`` bool."""
    segs: np.ndarray
    """``(S, 4)`` obstacle segments of every layout (:attr:`Simulator.segments`)."""
    seg_off: np.ndarray
    """``(L + 1,)`` their offsets per layout."""
    layout: np.ndarray
    """``(E,)`` each env's layout (-1: open space)."""


class ActionResults(NamedTuple):
    """What :func:`evaluate_actions` writes for ``A`` actions of ``E`` envs."""

    p1: np.ndarray
    """``(E, A, 2)`` end positions."""
    vel: np.ndarray
    """``(E, A, 2)`` velocities."""
    theta: np.ndarray
    """``(E, A)`` headings."""
    reward: np.ndarray
    """``(E, A)`` Eq. 2."""
    outcome: np.ndarray
    """``(E, A)`` outcome codes."""
    d_obst: np.ndarray
    """``(E, A)`` the path's obstacle clearance (negative: the disc meets a segment, whatever
    the outcome's precedence; inf where no segment is within the step's reach)."""

    @classmethod
    def empty(cls, n_env: int, n_actions: int) -> ActionResults:
        """Uninitialised arrays for ``n_env`` envs and ``n_actions`` actions."""
        e, a = n_env, n_actions
        return cls(
            np.empty((e, a, 2)),
            np.empty((e, a, 2)),
            np.empty((e, a)),
            np.empty((e, a)),
            np.empty((e, a), dtype=np.int64),
            np.empty((e, a)),
        )


@njit(cache=True)
def evaluate_actions(par, table, inp, out):
    """Every action of every env, one step ahead: the lookahead's transition (Eq. 1).

    The robot of env ``e`` (:class:`StepInputs`) takes each action ``table[a]`` (``(A, 2)``
    parameters) from its current pose while the pedestrians move from ``inp.q0`` to
    ``inp.q1``; writes into ``out`` (:class:`ActionResults`) each action's end position,
    velocity, heading, reward and outcome code exactly as the env's step computes them for the
    same pedestrian motion, and the path's obstacle clearance. The obstacle test reads only the
    segments within one step's reach of the robot, the only ones that can decide a collision.
    """
    dt = par[P_DT]
    unicycle = par[P_UNICYCLE] != 0.0
    segs = inp.segs
    near = np.empty_like(segs)
    for e in range(inp.q0.shape[0]):
        x0, y0 = inp.robot_pos[e, 0], inp.robot_pos[e, 1]
        reach = 0.0
        for a in range(table.shape[0]):
            vx, vy, th = robot_motion(unicycle, inp.robot_theta[e], table[a, 0], table[a, 1])
            out.p1[e, a, 0], out.p1[e, a, 1] = x0 + vx * dt, y0 + vy * dt
            out.vel[e, a, 0], out.vel[e, a, 1] = vx, vy
            out.theta[e, a] = th
            reach = max(reach, math.hypot(vx * dt, vy * dt))
        # Every path stays within ``reach`` of the start, so only the segments within
        # ``reach + radius`` of it can be touched: the others cannot change an outcome.
        lay = inp.layout[e]
        n_near = 0
        if lay >= 0:
            lim = reach + inp.robot_r[e] + 1e-6
            for g in range(inp.seg_off[lay], inp.seg_off[lay + 1]):
                d2, _ = point_segment_sq(x0, y0, segs[g, 0], segs[g, 1], segs[g, 2], segs[g, 3])
                if d2 <= lim * lim:
                    near[n_near] = segs[g]
                    n_near += 1
        for a in range(table.shape[0]):
            x1, y1 = out.p1[e, a, 0], out.p1[e, a, 1]
            d_min, hit, _ = sweep_pedestrians(
                x0, y0, x1, y1, inp.robot_r[e], inp.q0[e], inp.q1[e], inp.ped_r[e], inp.active[e]
            )
            d_ob, _ = sweep_segments(x0, y0, x1, y1, inp.robot_r[e], near, 0, n_near)
            gx, gy = x1 - inp.robot_goal[e, 0], y1 - inp.robot_goal[e, 1]
            d_goal = math.sqrt(gx * gx + gy * gy)
            code, r = step_outcome(par, inp.t[e] + 1, hit, d_ob, d_goal, d_min)
            out.outcome[e, a], out.reward[e, a] = code, r
            out.d_obst[e, a] = d_ob


@njit(cache=True)
def before_crowd(
    par,
    action,
    robot_pos,
    robot_theta,
    vel,
    theta,
    p1,
    ped_pos,
    ped_vel,
    wp,
    wp_n,
    wp_i,
    crowd_pos,
    crowd_vel,
    crowd_goal,
):
    """Robot motion and the crowd's inputs, for every env.

    Writes the robot's velocity ``vel``, heading ``theta`` and end position ``p1``
    (:func:`robot_motion`), advances the waypoint indices ``wp_i`` of the
    pedestrians within ``arrival_m`` of an intermediate waypoint, and fills the crowd's live
    arrays: positions, velocities and steering targets (toward an intermediate waypoint pushed
    out along the ray to keep v_pref, else the goal itself).
    """
    dt = par[P_DT]
    arrive = par[P_ARRIVAL]
    v_pref = par[P_V_PREF]
    unicycle = par[P_UNICYCLE] != 0.0
    n_env, n = ped_pos.shape[0], ped_pos.shape[1]
    for e in range(n_env):
        vx, vy, th = robot_motion(unicycle, robot_theta[e], action[e, 0], action[e, 1])
        vel[e, 0], vel[e, 1] = vx, vy
        theta[e] = th
        p1[e, 0] = robot_pos[e, 0] + vx * dt
        p1[e, 1] = robot_pos[e, 1] + vy * dt
        for i in range(n):
            px, py = ped_pos[e, i, 0], ped_pos[e, i, 1]
            k = wp_i[e, i]
            inter = k < wp_n[e, i] - 1
            if inter:
                dx, dy = wp[e, i, k, 0] - px, wp[e, i, k, 1] - py
                if math.sqrt(dx * dx + dy * dy) < arrive:
                    k += 1
                    wp_i[e, i] = k
                    inter = k < wp_n[e, i] - 1
            cx, cy = wp[e, i, k, 0], wp[e, i, k, 1]
            if inter:
                dx, dy = cx - px, cy - py
                push = max(1.0, v_pref / max(math.sqrt(dx * dx + dy * dy), 1e-9))
                cx, cy = px + dx * push, py + dy * push
            crowd_goal[e, i, 0], crowd_goal[e, i, 1] = cx, cy
            crowd_pos[e, i, 0], crowd_pos[e, i, 1] = px, py
            crowd_vel[e, i, 0], crowd_vel[e, i, 1] = ped_vel[e, i, 0], ped_vel[e, i, 1]


@njit(cache=True)
def after_crowd(
    par,
    robot_r,
    ped_r,
    t,
    layout,
    robot_pos,
    robot_vel,
    robot_theta,
    robot_goal,
    vel,
    theta,
    p1,
    ped_pos,
    ped_vel,
    ped_active,
    ped_goal,
    ped_dwell,
    wp_n,
    wp_i,
    hist,
    crowd_pos,
    crowd_vel,
    segs,
    seg_off,
    ev_f,
    ev_i,
    ev_b,
    todo,
):
    """Everything after the crowd's step, for every env (state updated in place).

    Swept collisions of the robot's straight move against the pedestrians (from ``ped_pos`` to
    ``crowd_pos``) and the layout's segments; the new pedestrian and robot state (inactive slots
    zero), ``t + 1``, the history shift; the dwell countdown at the goal and ``todo`` (True:
    takes a new goal now); outcome codes, termination and the reward (:func:`step_outcome`)
    into the event rows ``ev_f`` / ``ev_i`` / ``ev_b``; ``robot_r`` ``(E,)`` and ``ped_r``
    ``(E, N)`` are the collision radii. Returns the number of pedestrians taking a new goal.
    """
    dt = par[P_DT]
    n_env, n = ped_pos.shape[0], ped_pos.shape[1]
    sweep_collisions(
        robot_pos,
        p1,
        robot_r,
        ped_pos,
        crowd_pos,
        ped_r,
        ped_active,
        segs,
        seg_off,
        layout,
        ev_f[F_D_MIN],
        ev_i[I_HIT],
        ev_f[F_T_HIT],
        ev_f[F_D_OBST],
        ev_f[F_T_OBST],
    )
    arrive = par[P_ARRIVAL]
    new_goals = par[P_NEW_GOALS] != 0.0
    n_todo = 0
    n_hist = hist.shape[2]
    for e in range(n_env):
        for i in range(n):
            if ped_active[e, i]:
                ped_pos[e, i, 0], ped_pos[e, i, 1] = crowd_pos[e, i, 0], crowd_pos[e, i, 1]
                ped_vel[e, i, 0], ped_vel[e, i, 1] = crowd_vel[e, i, 0], crowd_vel[e, i, 1]
            else:
                ped_pos[e, i, 0] = ped_pos[e, i, 1] = 0.0
                ped_vel[e, i, 0] = ped_vel[e, i, 1] = 0.0
        dx, dy = p1[e, 0] - robot_pos[e, 0], p1[e, 1] - robot_pos[e, 1]
        ev_f[F_PATH, e] = math.sqrt(dx * dx + dy * dy)
        robot_pos[e, 0], robot_pos[e, 1] = p1[e, 0], p1[e, 1]
        robot_vel[e, 0], robot_vel[e, 1] = vel[e, 0], vel[e, 1]
        robot_theta[e] = theta[e]
        t[e] += 1
        for i in range(n):
            for h in range(n_hist - 1):
                hist[e, i, h, 0] = hist[e, i, h + 1, 0]
                hist[e, i, h, 1] = hist[e, i, h + 1, 1]
            hist[e, i, n_hist - 1, 0] = ped_pos[e, i, 0]
            hist[e, i, n_hist - 1, 1] = ped_pos[e, i, 1]
        for i in range(n):
            todo[e, i] = False
            if wp_i[e, i] >= wp_n[e, i] - 1 and ped_active[e, i]:
                gx, gy = ped_goal[e, i, 0] - ped_pos[e, i, 0], ped_goal[e, i, 1] - ped_pos[e, i, 1]
                if math.sqrt(gx * gx + gy * gy) < arrive:
                    ped_dwell[e, i] -= dt
                    if new_goals and ped_dwell[e, i] <= 0.0:
                        todo[e, i] = True
                        n_todo += 1
        gx, gy = p1[e, 0] - robot_goal[e, 0], p1[e, 1] - robot_goal[e, 1]
        d_goal = math.sqrt(gx * gx + gy * gy)
        code, r = step_outcome(
            par, t[e], ev_i[I_HIT, e], ev_f[F_D_OBST, e], d_goal, ev_f[F_D_MIN, e]
        )  # fmt: skip
        ev_f[F_D_GOAL, e] = d_goal
        ev_i[I_OUTCOME, e] = code
        ev_b[B_COL_H, e] = code == OUTCOME_COLLISION_HUMAN
        ev_b[B_COL_O, e] = code == OUTCOME_COLLISION_OBSTACLE
        ev_b[B_GOAL, e] = code == OUTCOME_SUCCESS
        ev_b[B_TERM, e] = code != OUTCOME_RUNNING and code != OUTCOME_TIMEOUT
        ev_b[B_TRUNC, e] = code == OUTCOME_TIMEOUT
        ev_f[F_REWARD, e] = r
    return n_todo
