"""Reward of Eq. 2 (paper section 3), pure and batched, from a step's events."""

from __future__ import annotations

import numpy as np

from heronav.sim.config import RewardConfig


def reward(
    steps: np.ndarray,
    d_min: np.ndarray,
    collision_human: np.ndarray,
    collision_obstacle: np.ndarray,
    reached_goal: np.ndarray,
    cfg: RewardConfig,
    dt_s: float,
) -> np.ndarray:
    """Eq. 2, case by case, for ``(E,)`` arrays.

    * collision with a human: ``collision_human`` (-0.5); else with an obstacle:
      ``collision_obstacle`` (-0.25); else reached the goal: ``goal`` (+5);
    * otherwise (alive): ``-time_penalty * T`` with ``T = steps`` (steps elapsed, counting this
      one; ``-time_penalty`` with ``time_penalty_mode="constant"``), plus
      ``alpha (d_min - d_dis) dt`` when ``d_min < d_dis`` (d_min: the smallest surface distance
      to a pedestrian during the step, dt in seconds as CrowdNav).
    """
    d = np.asarray(d_min, dtype=np.float64)
    t = np.asarray(steps, dtype=np.float64)
    alive = -cfg.time_penalty * (t if cfg.time_penalty_mode == "elapsed" else np.ones_like(t))
    close = d < cfg.discomfort_dist_m
    alive = alive + np.where(
        close, cfg.discomfort_weight * (np.where(close, d, 0.0) - cfg.discomfort_dist_m) * dt_s, 0.0
    )
    r = np.where(reached_goal, cfg.goal, alive)
    r = np.where(collision_obstacle, cfg.collision_obstacle, r)
    return np.where(collision_human, cfg.collision_human, r)


def discounted_return(rewards: np.ndarray, gamma: float, dt_s: float, v_pref: float) -> float:
    """``sum_t gamma^(t dt v_p) r_t`` with ``t = 0, 1, ...`` (CrowdNav's "total reward")."""
    r = np.asarray(rewards, dtype=np.float64)
    return float(np.sum(gamma ** (np.arange(r.size) * dt_s * v_pref) * r))
