"""Observations of HERO-Sim (paper section 3; DESIGN.md "Robot, actions, observations").

A flat ``spaces.Dict`` of ``Box`` leaves with fixed shapes:

* ``robot`` ``(8,)`` float32: the agent state ``w = (px, py, v, gx, gy, rho, v_p, theta)``;
* ``humans`` ``(N_max, lambda + 1, 2)`` float32: pedestrian position histories, oldest first;
* ``humans_mask`` ``(N_max,)`` uint8: 1 for a pedestrian inside the 6.4 m window now;
* ``humans_velocity`` ``(N_max, 2)`` float32, only with ``observation.velocities``;
* ``local_map`` ``(16, M, M)`` uint8, with ``observation.local_map``;
* ``cumulative_map`` ``(18, 64, 64)`` uint8, with ``observation.cumulative_map`` (-g variants).

Invisible pedestrians and padded slots are zero. With ``observation.relative`` positions (robot,
goal, pedestrians) are given relative to the robot's current position.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from heronav.layouts import NUM_CATEGORIES, CumulativeMap, local_map
from heronav.sim import EnvConfig, Simulator, WorldState

_BIG = 1e4


def observation_space(cfg: EnvConfig) -> spaces.Dict:
    """The observation space of a config."""
    ob = cfg.observation
    n = cfg.scenario.max_humans
    leaves: dict[str, spaces.Space] = {
        "robot": spaces.Box(-_BIG, _BIG, (8,), np.float32),
        "humans": spaces.Box(-_BIG, _BIG, (n, ob.history + 1, 2), np.float32),
        "humans_mask": spaces.Box(0, 1, (n,), np.uint8),
    }
    if ob.velocities:
        leaves["humans_velocity"] = spaces.Box(-_BIG, _BIG, (n, 2), np.float32)
    if ob.local_map:
        m = ob.map_cells
        leaves["local_map"] = spaces.Box(0, 1, (NUM_CATEGORIES, m, m), np.uint8)
    if ob.cumulative_map:
        leaves["cumulative_map"] = spaces.Box(0, 1, (NUM_CATEGORIES + 2, 64, 64), np.uint8)
    return spaces.Dict(leaves)


class Observer:
    """Builds batched observations of a simulator's state (one call for every env)."""

    def __init__(self, sim: Simulator) -> None:
        self.sim = sim
        self.cfg = sim.cfg
        m = self.cfg.observation.map_cells
        self._floor = np.zeros((NUM_CATEGORIES, m, m), dtype=np.uint8)
        self._floor[0] = 1
        self._cum: list[CumulativeMap | None] = [None] * sim.n_env

    def reset_env(self, state: WorldState, e: int) -> None:
        """Episode start of env ``e`` (the cumulative map forgets)."""
        if self.cfg.observation.cumulative_map and state.layout[e] >= 0:
            cm = CumulativeMap(self.sim.layout(state.layout[e]))
            cm.reset()
            self._cum[e] = cm
        else:
            self._cum[e] = None

    def visible(self, state: WorldState) -> np.ndarray:
        """``(E, N)`` bool: active pedestrians inside the square window around the robot."""
        half = self.cfg.observation.window_m / 2
        d = np.abs(state.ped_pos - state.robot_pos[:, None, :])
        return state.ped_active & (d[..., 0] <= half) & (d[..., 1] <= half)

    def observe(self, state: WorldState) -> dict[str, np.ndarray]:
        """Observations of every env, each leaf with a leading env axis."""
        cfg, ob = self.cfg, self.cfg.observation
        ne = state.n_env
        vis = self.visible(state)
        origin = state.robot_pos if ob.relative else np.zeros_like(state.robot_pos)
        robot = np.empty((ne, 8), dtype=np.float32)
        robot[:, 0:2] = state.robot_pos - origin
        robot[:, 2] = np.hypot(state.robot_vel[:, 0], state.robot_vel[:, 1])
        robot[:, 3:5] = state.robot_goal - origin
        robot[:, 5] = cfg.robot.radius_m
        robot[:, 6] = cfg.robot.v_pref
        robot[:, 7] = state.robot_theta
        hum = (state.ped_hist - origin[:, None, None, :]).astype(np.float32)
        hum[~vis] = 0.0
        out = {"robot": robot, "humans": hum, "humans_mask": vis.astype(np.uint8)}
        if ob.velocities:
            v = state.ped_vel.astype(np.float32)
            v[~vis] = 0.0
            out["humans_velocity"] = v
        if ob.local_map:
            maps = np.empty((ne, NUM_CATEGORIES, ob.map_cells, ob.map_cells), dtype=np.uint8)
            for e in range(ne):
                li = state.layout[e]
                if li < 0:
                    maps[e] = self._floor
                else:
                    maps[e] = local_map(
                        self.sim.layout(li),
                        state.robot_pos[e],
                        size_m=ob.window_m,
                        out_cells=ob.map_cells,
                    )
            out["local_map"] = maps
        if ob.cumulative_map:
            cum = np.zeros((ne, NUM_CATEGORIES + 2, 64, 64), dtype=np.uint8)
            for e in range(ne):
                cm = self._cum[e]
                if cm is None:
                    cum[e, 0] = 1
                else:
                    cm.observe(state.robot_pos[e])
                    cum[e] = cm.view(state.robot_pos[e])
            out["cumulative_map"] = cum
        return out
