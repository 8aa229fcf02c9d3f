"""Public ORCA entry points: validated arrays in, new velocities out (one env or a batch)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from heronav.crowd.contact import guard_contacts
from heronav.crowd.kernel import orca_batch, successor_meets
from heronav.crowd.obstacles import ObstacleSet
from heronav.crowd.params import OrcaParams


@dataclass(frozen=True)
class PackedObstacles:
    """Several layouts' obstacles concatenated for the kernels (global vertex ids).

    * ``obs_f[v] = (x, y, ux, uy, inv_len_sq)``: vertex, unit direction of the edge leaving
      it and ``1 / |edge|^2``;
    * ``obs_i[v] = (next, prev, convex, tree_left, tree_right, tree_parent, tree_depth,
      meet, meet_self, meet_next)``: the last three are where edge ``v`` and its successor
      meet in the tree (:func:`heronav.crowd.kernel.successor_meets`);
    * ``grid_f[l] = (origin_x, origin_y, cell)``, ``grid_i[l] = (ncols, nrows, ptr_offset)``:
      layout ``l``'s cell grid, whose cell ``k`` lists ``cell_items[cell_ptr[off + k]:
      cell_ptr[off + k + 1]]``; ``max_cand`` is the longest list.
    """

    obs_f: np.ndarray
    obs_i: np.ndarray
    grid_f: np.ndarray
    grid_i: np.ndarray
    cell_ptr: np.ndarray
    cell_items: np.ndarray
    max_cand: int

    @property
    def kernel_args(self) -> tuple:
        return (self.obs_f, self.obs_i, self.grid_f, self.grid_i, self.cell_ptr, self.cell_items)


def pack_obstacles(sets: Sequence[ObstacleSet], range_m: float) -> PackedObstacles:
    """Concatenate obstacle sets (one per layout) with their cell lists for ``range_m``."""
    obs_f, obs_i, grid_f, grid_i, ptrs, items = [], [], [], [], [], []
    v_off = p_off = i_off = 0
    max_cand = 0
    for s in sets:
        c = s.cell_lists(range_m)

        def shift(a, off=v_off):
            return np.where(a >= 0, a + off, -1)

        edge = s.point[s.next] - s.point
        inv_len_sq = 1.0 / np.maximum(np.einsum("ij,ij->i", edge, edge), 1e-300)
        obs_f.append(np.column_stack([s.point, s.unit_dir, inv_len_sq]).reshape(-1, 5))
        obs_i.append(
            np.column_stack(
                [
                    s.next + v_off,
                    s.prev + v_off,
                    s.convex.astype(np.int64),
                    shift(s.tree_left),
                    shift(s.tree_right),
                    shift(s.tree_parent),
                    s.tree_depth,
                ]
            ).reshape(-1, 7)
        )
        grid_f.append((c.origin[0], c.origin[1], c.cell_size))
        grid_i.append((c.ncols, c.nrows, p_off))
        ptrs.append(c.ptr + i_off)
        items.append(c.items + v_off)
        if c.ptr.size > 1:
            max_cand = max(max_cand, int(np.max(np.diff(c.ptr))))
        v_off += s.num_vertices
        p_off += c.ptr.size
        i_off += c.items.size
    obs_i = np.ascontiguousarray(np.concatenate(obs_i), dtype=np.int64)
    return PackedObstacles(
        np.ascontiguousarray(np.concatenate(obs_f), dtype=np.float64),
        np.hstack([obs_i, successor_meets(obs_i)]),
        np.asarray(grid_f, dtype=np.float64).reshape(-1, 3),
        np.asarray(grid_i, dtype=np.int64).reshape(-1, 3),
        np.ascontiguousarray(np.concatenate(ptrs), dtype=np.int64),
        np.ascontiguousarray(np.concatenate(items), dtype=np.int64),
        max_cand,
    )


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
    params = _check_params(params)
    ag = prepare_agents(
        positions, velocities, pref_velocities, radii, max_speeds, responsibility, active, visible
    )
    out = _velocities(ag, obstacles, params)
    return out[0] if ag.single else out


def _velocities(ag: Agents, obstacles, params: OrcaParams) -> np.ndarray:
    batch_obs = _resolve_obstacles(obstacles, ag.n_env)
    packed = batch_obs.packed(_range_key(params, ag.agent_f[..., 1], ag.agent_f[..., 0]))
    out = np.empty_like(ag.pos)
    orca_batch(
        ag.pos,
        ag.vel,
        ag.pref,
        ag.agent_f,
        ag.flags,
        ag.alpha,
        ag.use_alpha,
        _env_layout(batch_obs, ag.n_env),
        *packed.kernel_args,
        params_array(params),
        int(params.max_neighbors),
        packed.max_cand,
        out,
    )
    return out


def _resolve_obstacles(obstacles, n_env: int) -> ObstacleBatch:
    if obstacles is None:
        return _shared_batch(_EMPTY)
    if isinstance(obstacles, ObstacleBatch):
        return obstacles
    if isinstance(obstacles, ObstacleSet):
        return _shared_batch(obstacles)
    return ObstacleBatch(list(obstacles))


def _env_layout(batch_obs: ObstacleBatch, n_env: int) -> np.ndarray:
    env_layout = batch_obs.env_layout
    if env_layout.shape[0] == 1 and n_env != 1:
        env_layout = np.zeros(n_env, dtype=np.int64)
    if env_layout.shape[0] != n_env:
        raise ValueError(
            f"obstacles: {env_layout.shape[0]} layouts given for {n_env} envs (expected one "
            "ObstacleSet for all envs, or one per env)"
        )
    return env_layout


def _range_key(params: OrcaParams, max_speeds, radii) -> float:
    """Cell lists cover the largest obstacle range of a call, rounded up to limit rebuilds."""
    reach = params.time_horizon_obst * float(np.max(max_speeds, initial=0.0))
    reach += float(np.max(radii, initial=0.0))
    return math.ceil(reach * 2.0) / 2.0


def params_array(params: OrcaParams, contact_slack_m: float = 1e-3) -> np.ndarray:
    """``params_f`` of the kernels: neighbor_dist, tau, tau_o, dt, contact slack."""
    return np.array(
        [
            params.neighbor_dist,
            params.time_horizon,
            params.time_horizon_obst,
            params.time_step,
            contact_slack_m,
        ]
    )


def _shared_batch(obstacles: ObstacleSet) -> ObstacleBatch:
    cached = getattr(obstacles, "_shared_batch", None)
    if cached is None:
        cached = ObstacleBatch([obstacles], np.zeros(1, dtype=np.int64))
        obstacles._shared_batch = cached
    return cached


@dataclass(frozen=True)
class Agents:
    """Validated agent arrays with a leading env axis (``single``: the caller gave one env)."""

    single: bool
    pos: np.ndarray
    vel: np.ndarray
    pref: np.ndarray
    agent_f: np.ndarray  # (E, N, 3): radius, max speed, preferred speed
    flags: np.ndarray  # (E, N, 2): active, visible
    alpha: np.ndarray
    use_alpha: bool

    @property
    def n_env(self) -> int:
        return int(self.pos.shape[0])


def prepare_agents(
    positions,
    velocities,
    pref_velocities,
    radii,
    max_speeds,
    responsibility,
    active,
    visible,
    pref_speeds=None,
) -> Agents:
    """Validate and batch agent arrays; ``ValueError`` names the offending argument."""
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

    pspeed = vmax if pref_speeds is None else batch("pref_speeds", pref_speeds, ())
    if np.any(pspeed < 0):
        raise ValueError("pref_speeds: every preferred speed must be >= 0")
    return Agents(
        single,
        pos,
        vel,
        pref,
        np.ascontiguousarray(np.stack([rad, vmax, pspeed], axis=-1)),
        np.ascontiguousarray(np.stack([act, vis], axis=-1)),
        alpha,
        use_alpha,
    )


def _check_params(params) -> OrcaParams:
    params = OrcaParams() if params is None else params
    if not isinstance(params, OrcaParams):
        raise ValueError(f"params must be an OrcaParams, got {type(params).__name__}")
    return params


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
    contact_guard: bool = True,
    contact_slack_m: float = 1e-3,
) -> tuple[np.ndarray, np.ndarray]:
    """One ORCA step: new velocities, then ``p <- p + v dt``. Returns ``(pos, vel)``.

    With ``contact_guard=False`` this is exactly RVO2's ``doStep``. With the guard (default),
    agents whose move would end it interpenetrating another body (by more than
    ``contact_slack_m``) or an obstacle edge have their step shortened
    (:mod:`heronav.crowd.contact`); the returned velocity is the one actually travelled.
    """
    params = _check_params(params)
    ag = prepare_agents(
        positions, velocities, pref_velocities, radii, max_speeds, responsibility, active, visible
    )
    v_new = _velocities(ag, obstacles, params)
    if contact_guard:
        batch_obs = _resolve_obstacles(obstacles, ag.n_env)
        packed = batch_obs.packed(_range_key(params, ag.agent_f[..., 1], ag.agent_f[..., 0]))
        guard_contacts(
            ag.pos,
            v_new,
            ag.agent_f,
            ag.flags,
            params_array(params, contact_slack_m),
            _env_layout(batch_obs, ag.n_env),
            *packed.kernel_args,
            6,
        )
    new_pos = ag.pos + v_new * params.time_step
    return (new_pos[0], v_new[0]) if ag.single else (new_pos, v_new)
