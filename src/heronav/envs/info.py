"""The flat, primitive ``info`` of every step: the outcome and the per-step metric values
(DESIGN.md "Reward, outcome, metrics"). Same keys on every step, reset included.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from heronav.sim import EnvConfig, Events, WorldState
from heronav.sim.state import (
    OUTCOME_COLLISION_HUMAN,
    OUTCOME_COLLISION_OBSTACLE,
    OUTCOME_SUCCESS,
    OUTCOME_TIMEOUT,
)

INFO_KEYS: tuple[str, ...] = (
    "step",
    "outcome",
    "is_success",
    "collision_human",
    "collision_obstacle",
    "timeout",
    "reward",
    "d_min",
    "d_obstacle",
    "d_goal",
    "discomfort",
    "intrusion",
    "speed",
    "path_m",
    "jerk",
    "n_humans",
    "n_visible",
    "layout",
)
"""``info`` keys: ints (``step``, ``outcome`` = index into ``heronav.sim.OUTCOMES``, ``n_humans``,
``n_visible``, ``layout`` = pool index or -1), bools (``is_success``, collisions, ``timeout``,
``discomfort``: d_min < d_dis, ``intrusion``: d_min < personal_space_m) and floats (``reward``,
``d_min``: smallest surface distance to a pedestrian during the step, 1e3 without pedestrians;
``d_obstacle``, ``d_goal``, ``speed``, ``path_m`` travelled, ``jerk`` |da/dt| in m/s^3)."""

NO_HUMAN_DIST: float = 1e3
"""``d_min`` reported when there is no pedestrian (finite so that sums stay finite)."""


class Kinematics:
    """Previous velocities and accelerations of the robots, for the jerk."""

    def __init__(self, n_env: int) -> None:
        self.vel = np.zeros((n_env, 2))
        self.acc = np.zeros((n_env, 2))
        self.steps = np.zeros(n_env, dtype=np.int64)

    def reset_env(self, e: int) -> None:
        self.vel[e] = 0.0
        self.acc[e] = 0.0
        self.steps[e] = 0

    def update(self, vel: np.ndarray, dt: float) -> np.ndarray:
        """Jerk ``|a_t - a_{t-1}| / dt`` (0 for the first step; the robot starts at rest)."""
        jerk = np.empty(self.steps.shape[0])
        _jerk(vel, float(dt), self.vel, self.acc, self.steps, jerk)
        return jerk


@njit(cache=True)
def _jerk(vel, dt, prev_vel, prev_acc, steps, out):
    for e in range(vel.shape[0]):
        ax = (vel[e, 0] - prev_vel[e, 0]) / dt
        ay = (vel[e, 1] - prev_vel[e, 1]) / dt
        jx, jy = ax - prev_acc[e, 0], ay - prev_acc[e, 1]
        out[e] = math.sqrt(jx * jx + jy * jy) / dt if steps[e] >= 1 else 0.0
        prev_vel[e, 0], prev_vel[e, 1] = vel[e, 0], vel[e, 1]
        prev_acc[e, 0], prev_acc[e, 1] = ax, ay
        steps[e] += 1


def batch_info(
    cfg: EnvConfig,
    state: WorldState,
    visible: np.ndarray,
    events: Events | None = None,
    jerk: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """``info`` arrays ``(E,)`` after a step (or at reset when ``events`` is None).

    ``visible``: the ``(E, N)`` visibility mask, or the ``(E,)`` visible counts.
    """
    ne = state.n_env
    z = np.zeros(ne, dtype=bool)
    if events is None:
        d = np.linalg.norm(state.ped_pos - state.robot_pos[:, None, :], axis=-1)
        d = d - cfg.robot.radius_m - cfg.crowd.radius_m
        d_min = np.where(state.ped_active, d, np.inf).min(axis=1, initial=np.inf)
        outcome = np.zeros(ne, dtype=np.int64)
        rew = np.zeros(ne)
        d_obst = np.full(ne, np.nan)
        d_goal = np.linalg.norm(state.robot_goal - state.robot_pos, axis=1)
        path = np.zeros(ne)
    else:
        d_min, outcome, rew = events.d_min, events.outcome, events.reward
        d_obst, d_goal, path = events.d_obstacle, events.d_goal, events.path_m
    d_min = np.where(np.isfinite(d_min), d_min, NO_HUMAN_DIST)
    d_obst = np.where(np.isfinite(d_obst), d_obst, NO_HUMAN_DIST)
    return {
        "step": state.t.copy(),
        "outcome": outcome.copy(),
        "is_success": outcome == OUTCOME_SUCCESS,
        "collision_human": outcome == OUTCOME_COLLISION_HUMAN,
        "collision_obstacle": outcome == OUTCOME_COLLISION_OBSTACLE,
        "timeout": outcome == OUTCOME_TIMEOUT,
        "reward": rew.astype(np.float64),
        "d_min": d_min,
        "d_obstacle": d_obst,
        "d_goal": d_goal,
        "discomfort": (d_min < cfg.reward.discomfort_dist_m) if events is not None else z,
        "intrusion": (d_min < cfg.personal_space_m) if events is not None else z,
        "speed": np.hypot(state.robot_vel[:, 0], state.robot_vel[:, 1]),
        "path_m": path,
        "jerk": np.zeros(ne) if jerk is None else jerk,
        "n_humans": state.ped_active.sum(axis=1),
        "n_visible": visible.sum(axis=1) if visible.ndim == 2 else visible.copy(),
        "layout": state.layout.copy(),
    }


def env_info(batch: dict[str, np.ndarray], e: int = 0) -> dict[str, bool | int | float]:
    """Env ``e``'s info as Python primitives."""
    return {k: v[e].item() for k, v in batch.items()}


def step_info(
    cfg: EnvConfig, state: WorldState, n_visible: int, ev: Events, jerk: float, e: int = 0
) -> dict[str, bool | int | float]:
    """Env ``e``'s info after a step as Python primitives, without batch arrays: equals
    ``env_info(batch_info(cfg, state, visible, ev, jerk), e)`` (the single env's fast path)."""
    outcome = int(ev.outcome[e])
    d_min = float(ev.d_min[e])
    d_min = d_min if math.isfinite(d_min) else NO_HUMAN_DIST
    d_obst = float(ev.d_obstacle[e])
    return {
        "step": int(state.t[e]),
        "outcome": outcome,
        "is_success": outcome == OUTCOME_SUCCESS,
        "collision_human": outcome == OUTCOME_COLLISION_HUMAN,
        "collision_obstacle": outcome == OUTCOME_COLLISION_OBSTACLE,
        "timeout": outcome == OUTCOME_TIMEOUT,
        "reward": float(ev.reward[e]),
        "d_min": d_min,
        "d_obstacle": d_obst if math.isfinite(d_obst) else NO_HUMAN_DIST,
        "d_goal": float(ev.d_goal[e]),
        "discomfort": d_min < cfg.reward.discomfort_dist_m,
        "intrusion": d_min < cfg.personal_space_m,
        "speed": float(np.hypot(state.robot_vel[e, 0], state.robot_vel[e, 1])),
        "path_m": float(ev.path_m[e]),
        "jerk": float(jerk),
        "n_humans": int(np.count_nonzero(state.ped_active[e])),
        "n_visible": int(n_visible),
        "layout": int(state.layout[e]),
    }
