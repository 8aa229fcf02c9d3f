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

Every env's leaves are written by one compiled call (:func:`observe_kernel`); the local maps by
another (:func:`local_maps`), which computes what :func:`heronav.layouts.local_map` computes
(world-aligned) from one packed bit grid of the pool's layouts.
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces
from numba import njit

from heronav.layouts import NUM_CATEGORIES, WALL, CumulativeMap, Layout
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


@njit(cache=True)
def local_maps(bits, grid, robot_pos, env_layout, wall_bit, out):
    """World-aligned local maps of every env into ``out`` ``(E, C, M, M)`` uint8.

    As :func:`heronav.layouts.local_map`: the ``N x N`` fine cells whose centres lie in the
    window (outside the grid: wall), OR-pooled over ``N / M`` blocks, bit ``c`` to channel
    ``c``. ``bits``: the pool's ``1 << category`` grids, flattened and concatenated; ``grid``
    ``(L, 7)`` float rows ``(offset, H, W, origin x, origin y, resolution, N)``; env layout -1:
    open floor (channel 0).
    """
    n_env, n_ch, m = out.shape[0], out.shape[1], out.shape[2]
    pooled = np.empty((m, m), dtype=np.uint16)
    row = np.empty(max(int(grid[:, 6].max()), 0) if grid.shape[0] else 0, dtype=np.uint16)
    for e in range(n_env):
        li = env_layout[e]
        if li < 0:
            out[e] = 0
            out[e, 0] = 1
            continue
        off, h, w = int(grid[li, 0]), int(grid[li, 1]), int(grid[li, 2])
        res, n = grid[li, 5], int(grid[li, 6])
        k = n // m
        c0 = int(math.floor((robot_pos[e, 0] - grid[li, 3]) / res - n / 2 + 0.5))
        r0 = int(math.floor((robot_pos[e, 1] - grid[li, 4]) / res - n / 2 + 0.5))
        # The window's fine cells inside the grid: rows [ra, rb), columns [ca, cb).
        ra, rb = max(r0, 0) - r0, min(r0 + n, h) - r0
        ca, cb = min(max(c0, 0) - c0, n), max(min(c0 + n, w) - c0, 0)
        pooled[:] = 0
        for rr in range(m):
            prow = pooled[rr]
            for i in range(rr * k, rr * k + k):
                if i < ra or i >= rb or ca >= cb:
                    for cc in range(m):
                        prow[cc] |= wall_bit
                    continue
                row[:ca] = wall_bit
                row[ca:cb] = bits[off + (r0 + i) * w + c0 + ca : off + (r0 + i) * w + c0 + cb]
                row[cb:] = wall_bit
                for j in range(k):  # column phase j of every block: strided, vectorises
                    prow |= row[j:n:k]
        for ch in range(n_ch):
            oc = out[e, ch]
            sh = np.uint16(ch)
            for rr in range(m):
                for cc in range(m):
                    oc[rr, cc] = np.uint8((pooled[rr, cc] >> sh) & np.uint16(1))


def layout_bits(layout: Layout) -> np.ndarray:
    """``1 << category`` per cell, uint16 (the bit grid of :mod:`heronav.layouts.views`)."""
    return (np.uint16(1) << layout.semantic.astype(np.uint16)).astype(np.uint16)


class Observer:
    """Builds batched observations of a simulator's state (one compiled call for every env).

    After :meth:`observe`, ``n_visible`` holds the ``(E,)`` visible counts of that state.
    """

    def __init__(self, sim: Simulator) -> None:
        self.sim = sim
        self.cfg = sim.cfg
        ob = self.cfg.observation
        m = ob.map_cells
        self._floor = np.zeros((NUM_CATEGORIES, m, m), dtype=np.uint8)
        self._floor[0] = 1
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
        self._bits = np.zeros(0, dtype=np.uint16)
        self._grid = np.zeros((0, 7))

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

    def _grids(self, env_layout: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The packed bit grids, covering every layout of ``env_layout`` (packed on first use)."""
        n_pool = len(self.sim.layout_names)
        if self._grid.shape[0] < n_pool:
            self._grid = np.vstack([self._grid, np.full((n_pool - self._grid.shape[0], 7), -1.0)])
        new = [int(li) for li in np.unique(env_layout) if li >= 0 and self._grid[li, 0] < 0]
        if new:
            ob = self.cfg.observation
            parts, off = [self._bits], self._bits.size
            for li in new:
                lay = self.sim.layout(li)
                n = int(round(ob.window_m / lay.resolution_m))
                if (n // ob.map_cells) * ob.map_cells != n:
                    raise ValueError(
                        f"size_m / resolution = {n} cells is not a multiple of "
                        f"out_cells = {ob.map_cells}"
                    )
                b = layout_bits(lay)
                self._grid[li] = (off, *b.shape, *lay.origin_m, lay.resolution_m, n)
                parts.append(b.reshape(-1))
                off += b.size
            self._bits = np.concatenate(parts)
        return self._bits, self._grid

    def window_maps(self, state: WorldState, window_m: float, cells: int) -> np.ndarray:
        """``(E, C, cells, cells)`` uint8 local maps over a ``window_m`` square (the local map's
        computation with another window; e.g. the lookahead's window that covers every pose one
        action can reach). ``window_m / resolution`` must be a multiple of ``cells``."""
        bits, grid = self._grids(state.layout)
        grid = grid.copy()
        for li in np.unique(state.layout):
            if li >= 0:
                n = int(round(window_m / grid[li, 5]))
                if n % cells or abs(n * grid[li, 5] - window_m) > 1e-9:
                    raise ValueError(
                        f"window_m: {window_m} m is not a multiple of {cells} cells of the "
                        f"{grid[li, 5]} m grid"
                    )
                grid[li, 6] = n
        out = np.empty((state.n_env, NUM_CATEGORIES, cells, cells), dtype=np.uint8)
        local_maps(bits, grid, state.robot_pos, state.layout, np.uint16(1 << WALL), out)
        return out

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
            maps = np.empty((ne, NUM_CATEGORIES, ob.map_cells, ob.map_cells), dtype=np.uint8)
            bits, grid = self._grids(state.layout)
            local_maps(bits, grid, state.robot_pos, state.layout, np.uint16(1 << WALL), maps)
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
