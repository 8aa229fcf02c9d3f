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

Every env's vector leaves are written by one compiled call (:func:`observe_kernel`); the local
maps by another (:mod:`heronav.envs.window_maps`); :class:`Observer` assembles the leaves.
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces
from numba import njit

from heronav.envs.window_maps import WindowMaps
from heronav.layouts import NUM_CATEGORIES, CumulativeMap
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


@njit(cache=True)
def observe_kernel(
    par,
    robot_pos,
    robot_vel,
    robot_goal,
    robot_theta,
    ped_pos,
    ped_vel,
    active,
    hist,
    out_robot,
    out_humans,
    out_mask,
    out_vel,
    n_visible,
):
    """The vector leaves of every env (in place) and the visible counts ``n_visible``.

    ``par``: window half side, relative (0/1), robot radius, v_p, velocities (0/1).
    """
    half = par[0]
    relative = par[1] != 0.0
    with_vel = par[4] != 0.0
    n_env, n = ped_pos.shape[0], ped_pos.shape[1]
    n_hist = hist.shape[2]
    for e in range(n_env):
        rx, ry = robot_pos[e, 0], robot_pos[e, 1]
        ox, oy = (rx, ry) if relative else (0.0, 0.0)
        out_robot[e, 0] = rx - ox
        out_robot[e, 1] = ry - oy
        out_robot[e, 2] = math.hypot(robot_vel[e, 0], robot_vel[e, 1])
        out_robot[e, 3] = robot_goal[e, 0] - ox
        out_robot[e, 4] = robot_goal[e, 1] - oy
        out_robot[e, 5] = par[2]
        out_robot[e, 6] = par[3]
        out_robot[e, 7] = robot_theta[e]
        count = 0
        for i in range(n):
            vis = (
                active[e, i]
                and abs(ped_pos[e, i, 0] - rx) <= half
                and abs(ped_pos[e, i, 1] - ry) <= half
            )
            out_mask[e, i] = vis
            count += vis
            for h in range(n_hist):
                if vis:
                    out_humans[e, i, h, 0] = hist[e, i, h, 0] - ox
                    out_humans[e, i, h, 1] = hist[e, i, h, 1] - oy
                else:
                    out_humans[e, i, h, 0] = 0.0
                    out_humans[e, i, h, 1] = 0.0
            if with_vel:
                out_vel[e, i, 0] = ped_vel[e, i, 0] if vis else 0.0
                out_vel[e, i, 1] = ped_vel[e, i, 1] if vis else 0.0
        n_visible[e] = count


class Observer:
    """Builds batched observations of a simulator's state (one compiled call for every env).

    After :meth:`observe`, ``n_visible`` holds the ``(E,)`` visible counts of that state.
    """

    def __init__(self, sim: Simulator) -> None:
        self.sim = sim
        self.cfg = sim.cfg
        ob = self.cfg.observation
        self._cum: list[CumulativeMap | None] = [None] * sim.n_env
        self._par = np.array(
            [
                ob.window_m / 2,
                ob.relative,
                self.cfg.robot.radius_m,
                self.cfg.robot.v_pref,
                ob.velocities,
            ],
            dtype=np.float64,
        )
        self._no_vel = np.zeros((0, 0, 2), dtype=np.float32)
        self.n_visible = np.zeros(sim.n_env, dtype=np.int64)
        self.windows = WindowMaps(sim)
        """The local maps' computation (:class:`heronav.envs.window_maps.WindowMaps`)."""

    def reset_env(self, state: WorldState, e: int) -> None:
        """Episode start of env ``e`` (the cumulative map forgets)."""
        if self.cfg.observation.cumulative_map and state.layout[e] >= 0:
            cm = CumulativeMap(self.sim.layout(state.layout[e]))
            cm.reset()
            self._cum[e] = cm
        else:
            self._cum[e] = None

    def cumulative(self, e: int) -> CumulativeMap | None:
        """Env ``e``'s cumulative map this episode (None in open space and without
        ``observation.cumulative_map``): what :meth:`observe` has seen, no more."""
        return self._cum[e]

    def visible(self, state: WorldState) -> np.ndarray:
        """``(E, N)`` bool: active pedestrians inside the square window around the robot."""
        half = self.cfg.observation.window_m / 2
        d = np.abs(state.ped_pos - state.robot_pos[:, None, :])
        return state.ped_active & (d[..., 0] <= half) & (d[..., 1] <= half)

    def window_maps(self, state: WorldState, window_m: float, cells: int) -> np.ndarray:
        """``(E, C, cells, cells)`` uint8 maps over a ``window_m`` square around each robot
        (:meth:`heronav.envs.window_maps.WindowMaps.maps`; the local map is the one of
        ``observation.window_m`` and ``map_cells``)."""
        return self.windows.maps(state, window_m, cells)

    def observe(self, state: WorldState) -> dict[str, np.ndarray]:
        """Observations of every env, each leaf with a leading env axis (fresh arrays)."""
        ob = self.cfg.observation
        ne, n = state.ped_pos.shape[:2]
        robot = np.empty((ne, 8), dtype=np.float32)
        hum = np.empty((ne, n, ob.history + 1, 2), dtype=np.float32)
        mask = np.empty((ne, n), dtype=np.uint8)
        vel = np.empty((ne, n, 2), dtype=np.float32) if ob.velocities else self._no_vel
        if self.n_visible.shape[0] != ne:
            self.n_visible = np.zeros(ne, dtype=np.int64)
        observe_kernel(
            self._par,
            state.robot_pos,
            state.robot_vel,
            state.robot_goal,
            state.robot_theta,
            state.ped_pos,
            state.ped_vel,
            state.ped_active,
            state.ped_hist,
            robot,
            hum,
            mask,
            vel,
            self.n_visible,
        )
        out = {"robot": robot, "humans": hum, "humans_mask": mask}
        if ob.velocities:
            out["humans_velocity"] = vel
        if ob.local_map:
            out["local_map"] = self.window_maps(state, ob.window_m, ob.map_cells)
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
