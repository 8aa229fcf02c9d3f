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
def local_maps(blocks, grid, robot_pos, env_layout, wall_bit, out):
    """World-aligned local maps of every env into ``out`` ``(E, C, M, M)`` uint8.

    As :func:`heronav.layouts.local_map`: the ``N x N`` fine cells whose centres lie in the
    window (outside the grid: wall), OR-pooled over ``k = N / M`` blocks, bit ``c`` to channel
    ``c``. ``blocks``: the pool's block grids (:func:`block_bits`), flattened and concatenated,
    so that a pooled cell is one read; ``grid`` ``(L, 8)`` float rows ``(offset, H, W, origin x,
    origin y, resolution, N, k)`` with ``H x W`` the layout's grid and ``k`` the block side of
    its block grid; env layout -1: open floor (channel 0).
    """
    n_env, n_ch, m = out.shape[0], out.shape[1], out.shape[2]
    pooled = np.empty(m * m, dtype=np.uint16)
    for e in range(n_env):
        li = env_layout[e]
        if li < 0:
            out[e] = 0
            out[e, 0] = 1
            continue
        off, h, w = int(grid[li, 0]), int(grid[li, 1]), int(grid[li, 2])
        res, n, k = grid[li, 5], int(grid[li, 6]), int(grid[li, 7])
        if n != k * m:
            raise ValueError("local_maps: the block grid's k is not the window's N / M")
        c0 = int(math.floor((robot_pos[e, 0] - grid[li, 3]) / res - n / 2 + 0.5))
        r0 = int(math.floor((robot_pos[e, 1] - grid[li, 4]) / res - n / 2 + 0.5))
        # Block (rr, cc) starts at fine cell (r0 + k rr, c0 + k cc); a start s in [1 - k, H)
        # is row s + k - 1 of the block grid, any other block lies wholly outside: wall.
        wq = w + k - 1
        lo = min(max(-((c0 + k - 1) // k), 0), m)  # first cc with c0 + k cc >= 1 - k
        hi = max(min((w - 1 - c0) // k + 1, m), lo)  # past the last cc with c0 + k cc < W
        for rr in range(m):
            s = r0 + k * rr
            q = rr * m
            if s < 1 - k or s >= h:
                for cc in range(m):
                    pooled[q + cc] = wall_bit
                continue
            b = off + (s + k - 1) * wq + c0 + k - 1
            for cc in range(lo):
                pooled[q + cc] = wall_bit
            for cc in range(lo, hi):
                pooled[q + cc] = blocks[b + k * cc]
            for cc in range(hi, m):
                pooled[q + cc] = wall_bit
        oe = out[e]
        for ch in range(n_ch):
            oc = oe[ch]
            sh = np.uint16(ch)
            for rr in range(m):
                q = rr * m
                for cc in range(m):
                    oc[rr, cc] = np.uint8((pooled[q + cc] >> sh) & np.uint16(1))


def block_bits(bits: np.ndarray, k: int, wall_bit: int) -> np.ndarray:
    """``(H + k - 1, W + k - 1)`` uint16: row ``s + k - 1``, column ``t + k - 1`` is the OR of
    the ``k x k`` fine cells from ``(s, t)``, cells outside the ``H x W`` grid ``bits`` counted
    as wall (``s, t >= 1 - k``); :func:`local_maps` reads one per pooled cell."""
    h, w = bits.shape
    pad = np.pad(bits, k - 1, constant_values=np.uint16(wall_bit))
    out = np.zeros((h + k - 1, w + k - 1), dtype=np.uint16)
    for i in range(k):
        for j in range(k):
            out |= pad[i : i + h + k - 1, j : j + w + k - 1]
    return out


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
        self._blocks: dict[int, tuple[np.ndarray, dict[int, tuple]]] = {}
        self._rows: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}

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

    def _grids(
        self, env_layout: np.ndarray, window_m: float, cells: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """The packed block grids (:func:`block_bits`) of every layout of ``env_layout`` for a
        ``window_m`` window pooled to ``cells`` cells, and their ``(L, 8)`` rows for
        :func:`local_maps` (built on first use, per block side ``k``). ``window_m /
        resolution`` must be ``k * cells`` cells."""
        rows = np.full((len(self.sim.layout_names), 8), -1.0)
        ks = set()
        for li in np.unique(env_layout):
            li = int(li)
            if li < 0:
                continue
            lay = self.sim.layout(li)
            n = int(round(window_m / lay.resolution_m))
            if n % cells or abs(n * lay.resolution_m - window_m) > 1e-9:
                raise ValueError(
                    f"window_m: {window_m} m is not a multiple of {cells} cells of the "
                    f"{lay.resolution_m} m grid of {lay.name}"
                )
            k = n // cells
            blocks, table = self._blocks.setdefault(k, (np.zeros(0, np.uint16), {}))
            if li not in table:
                b = block_bits(layout_bits(lay), k, 1 << WALL)
                table[li] = (blocks.size, *lay.semantic.shape, *lay.origin_m, lay.resolution_m)
                self._blocks[k] = (np.concatenate([blocks, b.reshape(-1)]), table)
            rows[li] = (*table[li], n, k)
            ks.add(k)
        if len(ks) > 1:
            raise ValueError(f"layouts of one batch pool the window by different factors {ks}")
        blocks = self._blocks[ks.pop()][0] if ks else np.zeros(1, np.uint16)
        return blocks, rows

    def window_maps(self, state: WorldState, window_m: float, cells: int) -> np.ndarray:
        """``(E, C, cells, cells)`` uint8 local maps over a ``window_m`` square (the local map's
        computation with another window; e.g. the lookahead's window that covers every pose one
        action can reach). ``window_m / resolution`` must be a multiple of ``cells``."""
        key = (float(window_m), int(cells), state.layout.tobytes())
        hit = self._rows.get(key)
        if hit is None:
            if len(self._rows) > 64:  # the batch's layouts change with every reset
                self._rows.clear()
            hit = self._rows[key] = self._grids(state.layout, window_m, cells)
        blocks, grid = hit
        out = np.empty((state.n_env, NUM_CATEGORIES, cells, cells), dtype=np.uint8)
        local_maps(blocks, grid, state.robot_pos, state.layout, np.uint16(1 << WALL), out)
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
