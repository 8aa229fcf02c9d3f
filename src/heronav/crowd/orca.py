"""Public ORCA entry points: validated arrays in, new velocities out (one env or a batch)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from heronav.crowd.kernel import orca_batch
from heronav.crowd.obstacles import ObstacleSet
from heronav.crowd.params import OrcaParams


@dataclass(frozen=True)
class PackedObstacles:
    """Several layouts' obstacles concatenated for the kernel (global vertex ids)."""

    arrays: tuple
    grid: tuple
    max_cand: int


def pack_obstacles(sets: Sequence[ObstacleSet], range_m: float) -> PackedObstacles:
    """Concatenate obstacle sets (one per layout) with their cell lists for ``range_m``."""
    pts, nxt, prv, udir, cvx, tl, tr, tp, td = [], [], [], [], [], [], [], [], []
    origin, cell, ncols, nrows, ptr_off, ptrs, items = [], [], [], [], [], [], []
    v_off = 0
    p_off = 0
    i_off = 0
    max_cand = 0
    for s in sets:
        c = s.cell_lists(range_m)

        def shift(a, off=v_off):
            return np.where(a >= 0, a + off, -1)

        pts.append(s.point)
        nxt.append(s.next + v_off)
        prv.append(s.prev + v_off)
        udir.append(s.unit_dir)
        cvx.append(s.convex)
        tl.append(shift(s.tree_left))
        tr.append(shift(s.tree_right))
        tp.append(shift(s.tree_parent))
        td.append(s.tree_depth)
        origin.append(c.origin)
        cell.append(c.cell_size)
        ncols.append(c.ncols)
        nrows.append(c.nrows)
        ptr_off.append(p_off)
        ptrs.append(c.ptr + i_off)
        items.append(c.items + v_off)
        if c.ptr.size > 1:
            max_cand = max(max_cand, int(np.max(np.diff(c.ptr))))
        v_off += s.num_vertices
        p_off += c.ptr.size
        i_off += c.items.size

    def cat(parts, dtype, shape=(0,)):
        return (
            np.ascontiguousarray(np.concatenate(parts).astype(dtype)) if parts else np.zeros(shape)
        )

    arrays = (
        cat(pts, np.float64).reshape(-1, 2),
        cat(nxt, np.int64),
        cat(prv, np.int64),
        cat(udir, np.float64).reshape(-1, 2),
        cat(cvx, np.bool_),
        cat(tl, np.int64),
        cat(tr, np.int64),
        cat(tp, np.int64),
        cat(td, np.int64),
    )
    grid = (
        np.asarray(origin, dtype=np.float64).reshape(-1, 2),
        np.asarray(cell, dtype=np.float64),
        np.asarray(ncols, dtype=np.int64),
        np.asarray(nrows, dtype=np.int64),
        np.asarray(ptr_off, dtype=np.int64),
        cat(ptrs, np.int64),
        cat(items, np.int64),
    )
    return PackedObstacles(arrays, grid, max_cand)


class ObstacleBatch:
    """Obstacle sets of several layouts, packed once, and the layout index of every env."""

    def __init__(self, sets: Sequence[ObstacleSet], env_layout: np.ndarray | None = None):
        self.sets = tuple(sets)
        if not self.sets:
            raise ValueError("ObstacleBatch needs at least one ObstacleSet")
        for k, s in enumerate(self.sets):
            if not isinstance(s, ObstacleSet):
                raise ValueError(f"obstacles[{k}] must be an ObstacleSet, got {type(s).__name__}")
        if env_layout is None:
            env_layout = np.arange(len(self.sets))
        self.env_layout = np.asarray(env_layout, dtype=np.int64)
        if self.env_layout.ndim != 1 or np.any(self.env_layout < 0):
            raise ValueError("env_layout must be a 1-D array of non-negative layout indices")
        if np.any(self.env_layout >= len(self.sets)):
            raise ValueError(f"env_layout refers to a layout >= {len(self.sets)}")
        self._packed: dict[float, PackedObstacles] = {}

    def packed(self, range_m: float) -> PackedObstacles:
        key = float(range_m)
        if key not in self._packed:
            self._packed[key] = pack_obstacles(self.sets, key)
        return self._packed[key]


_EMPTY = ObstacleSet([])


def _as_array(name: str, value, shape_tail: tuple[int, ...], lead: tuple[int, ...]) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    want = lead + shape_tail
    if arr.shape != want:
        raise ValueError(f"{name}: expected shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: values must be finite (found NaN or inf)")
    return np.ascontiguousarray(arr)


def orca_velocities(
    positions,
    velocities,
    pref_velocities,
    radii,
    max_speeds,
    obstacles: ObstacleSet | ObstacleBatch | Sequence[ObstacleSet] | None,
    params: OrcaParams | None = None,
    responsibility=None,
    *,
    active=None,
    visible=None,
) -> np.ndarray:
    """New ORCA velocities for one env ``(N, 2)`` or a batch of envs ``(E, N, 2)``.

    Implements RVO2's ``doStep`` velocity computation (``notes/orca.md``) with the paper's
    Nash-equilibrium split (section 4.3, Eq. 3-4) when ``responsibility`` is given.

    Args:
        positions, velocities, pref_velocities: ``(N, 2)`` or ``(E, N, 2)``.
        radii, max_speeds: ``(N,)`` or ``(E, N)``, radii > 0, speeds >= 0.
        obstacles: one ``ObstacleSet`` shared by every env, one per env (a sequence of ``E``),
            an ``ObstacleBatch``, or None for open space.
        params: neighbour and horizon settings (default :class:`OrcaParams`).
        responsibility: None for classic ORCA (0.5), else ``alpha`` of shape ``(N, N)`` or
            ``(E, N, N)`` in ``[0, 1]``: ``alpha[i, j]`` is i's share of the avoidance toward j.
        active: bool ``(N,)``/``(E, N)``; inactive agents are ignored and get zero velocity.
        visible: bool ``(N,)``/``(E, N)``; invisible agents (the robot, to pedestrians) never
            enter anyone's neighbour set but still compute their own velocity.

    Returns:
        New velocities, the shape of ``positions``.

    Raises:
        ValueError: wrong shapes, non-finite values, non-positive radii, negative speeds, or
            responsibilities outside [0, 1]; the message names the argument.
    """
    params = OrcaParams() if params is None else params
    if not isinstance(params, OrcaParams):
        raise ValueError(f"params must be an OrcaParams, got {type(params).__name__}")
    pos0 = np.asarray(positions)
    if pos0.ndim == 2:
        single = True
        lead = (1, pos0.shape[0])
    elif pos0.ndim == 3:
        single = False
        lead = pos0.shape[:2]
    else:
        raise ValueError(f"positions: expected shape (N, 2) or (E, N, 2), got {pos0.shape}")
    if pos0.shape[-1] != 2:
        raise ValueError(f"positions: expected a last axis of size 2, got shape {pos0.shape}")

    def batch(name, value, tail):
        arr = np.asarray(value)
        if single:
            arr = arr[None]
        return _as_array(name, arr, tail, lead)

    pos = batch("positions", positions, (2,))
    vel = batch("velocities", velocities, (2,))
    pref = batch("pref_velocities", pref_velocities, (2,))
    rad = batch("radii", radii, ())
    vmax = batch("max_speeds", max_speeds, ())
    if np.any(rad <= 0):
        raise ValueError("radii: every radius must be > 0")
    if np.any(vmax < 0):
        raise ValueError("max_speeds: every max speed must be >= 0")

    def mask(name, value):
        if value is None:
            return np.ones(lead, dtype=np.bool_)
        arr = np.asarray(value)
        if single:
            arr = arr[None]
        if arr.shape != lead:
            raise ValueError(f"{name}: expected shape {lead if not single else lead[1:]}")
        return np.ascontiguousarray(arr.astype(np.bool_))

    act = mask("active", active)
    vis = mask("visible", visible)

    if responsibility is None:
        alpha = np.zeros((1, 1, 1))
        use_alpha = False
    else:
        alpha = np.asarray(responsibility, dtype=np.float64)
        if single:
            alpha = alpha[None]
        want = lead + (lead[1],)
        if alpha.shape != want:
            raise ValueError(f"responsibility: expected shape {want[1:] if single else want}")
        if not np.all(np.isfinite(alpha)) or np.any(alpha < 0) or np.any(alpha > 1):
            raise ValueError("responsibility: values must lie in [0, 1]")
        alpha = np.ascontiguousarray(alpha)
        use_alpha = True

    if obstacles is None:
        batch_obs = ObstacleBatch([_EMPTY], np.zeros(lead[0], dtype=np.int64))
    elif isinstance(obstacles, ObstacleBatch):
        batch_obs = obstacles
    elif isinstance(obstacles, ObstacleSet):
        batch_obs = _shared_batch(obstacles)
    else:
        batch_obs = ObstacleBatch(list(obstacles))
    env_layout = batch_obs.env_layout
    if batch_obs.env_layout.shape[0] == 1 and lead[0] != 1:
        env_layout = np.zeros(lead[0], dtype=np.int64)
    if env_layout.shape[0] != lead[0]:
        raise ValueError(
            f"obstacles: {env_layout.shape[0]} layouts given for {lead[0]} envs (expected one "
            "ObstacleSet for all envs, or one per env)"
        )
    # cell lists cover the largest obstacle range of the call, rounded up to limit rebuilds
    max_range = params.time_horizon_obst * float(vmax.max(initial=0.0)) + float(rad.max())
    packed = batch_obs.packed(math.ceil(max_range * 2.0) / 2.0)
    out = np.empty_like(pos)
    orca_batch(
        pos,
        vel,
        pref,
        rad,
        vmax,
        act,
        vis,
        alpha,
        use_alpha,
        env_layout,
        *packed.arrays,
        *packed.grid,
        packed.max_cand,
        float(params.neighbor_dist),
        int(params.max_neighbors),
        float(params.time_horizon),
        float(params.time_horizon_obst),
        float(params.time_step),
        out,
    )
    return out[0] if single else out


def _shared_batch(obstacles: ObstacleSet) -> ObstacleBatch:
    cached = getattr(obstacles, "_shared_batch", None)
    if cached is None:
        cached = ObstacleBatch([obstacles], np.zeros(1, dtype=np.int64))
        obstacles._shared_batch = cached
    return cached


def step(
    positions,
    velocities,
    pref_velocities,
    radii,
    max_speeds,
    obstacles,
    params: OrcaParams | None = None,
    responsibility=None,
    *,
    active=None,
    visible=None,
) -> tuple[np.ndarray, np.ndarray]:
    """One RVO2 ``doStep``: new velocities, then ``p <- p + v dt``. Returns ``(pos, vel)``."""
    params = OrcaParams() if params is None else params
    v_new = orca_velocities(
        positions,
        velocities,
        pref_velocities,
        radii,
        max_speeds,
        obstacles,
        params,
        responsibility,
        active=active,
        visible=visible,
    )
    return np.asarray(positions, dtype=np.float64) + v_new * params.time_step, v_new
