"""Public ORCA entry points: validated arrays in, new velocities out (one env or a batch).

:func:`orca_velocities` is one compiled call (:func:`_kernel`) per call from Python: the
call checks the shapes and values of the agent arrays it is handed as they are, fills work
buffers kept per shape of ``positions`` (:class:`_CallPlan`) and runs the ORCA kernel of
:mod:`heronav.crowd.kernel`; Python only picks the buffers, and copies arguments that are not
C-contiguous float64 (bool for the masks) arrays. Calls without masks and responsibilities, on
open space or one ``ObstacleSet``, take a kernel of nine arguments (the plan's ``plain``; each
array argument costs the call time to type and unbox), the others one of fourteen. Bad input
is named in Python, by the checks that :func:`prepare_agents` (used by :func:`step` and
:class:`~heronav.crowd.crowd.Crowd`) runs too.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from numbers import Real

import numpy as np
from numba import njit, types

from heronav.crowd.contact import guard_contacts
from heronav.crowd.kernel import (
    OBS_HEADER,
    _scratch,
    cell_range,
    history_velocities,
    index_history,
    obstacle_arrays,
    obstacle_buffer,
    orca_batch,
    scratch_sizes,
    successor_meets,
)
from heronav.crowd.obstacles import ObstacleSet
from heronav.crowd.params import OrcaParams

PLAN_HEADER = 5
"""Length of the header of a :class:`_CallPlan`'s buffer."""

_UNPACKED = np.concatenate([np.zeros(OBS_HEADER), [math.nan]]).view(np.int64)
"""A call buffer for no obstacle range (no range equals NaN): the first call packs."""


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
      cell_ptr[off + k + 1]]``; ``max_cand`` is the longest list; the cells list every edge
      within ``range_m`` of any of their points.
    """

    obs_f: np.ndarray
    obs_i: np.ndarray
    grid_f: np.ndarray
    grid_i: np.ndarray
    cell_ptr: np.ndarray
    cell_items: np.ndarray
    max_cand: int
    range_m: float = math.nan

    @property
    def kernel_args(self) -> tuple:
        """The kernels' ``obs``: ``(obs_f, obs_i, grid_f, grid_i, cell_ptr, cell_items)``."""
        return (self.obs_f, self.obs_i, self.grid_f, self.grid_i, self.cell_ptr, self.cell_items)

    @cached_property
    def call_buffer(self) -> np.ndarray:
        """The arrays, ``range_m`` and ``max_cand`` in one int64 buffer for
        :func:`_velocities_core` (:func:`heronav.crowd.kernel.obstacle_buffer`)."""
        return obstacle_buffer(self.range_m, self.max_cand, self.kernel_args)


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
        float(range_m),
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
        # the call buffer orca_velocities tries first: that of the range it used last
        self._call_buffer = _UNPACKED

    def packed(self, range_m: float) -> PackedObstacles:
        key = float(range_m)
        if key not in self._packed:
            self._packed[key] = pack_obstacles(self.sets, key)
        return self._packed[key]


_EMPTY = ObstacleSet([])
_OPEN = ObstacleBatch([_EMPTY], np.zeros(1, dtype=np.int64))
"""The batch of open space (no obstacles) for every env."""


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

    C-contiguous, writeable float64 arrays (bool for the masks) go to the compiled call as
    they are, and it checks their shapes and values; other arguments are copied into such
    arrays first. Work buffers are kept per shape of ``positions``, the packed obstacles of an
    ``ObstacleSet`` or an ``ObstacleBatch`` per obstacle range; a sequence of sets is packed
    on every call.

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
        New velocities, a new array of the shape of ``positions``.

    Raises:
        ValueError: wrong shapes, non-finite values, non-positive radii, negative speeds,
            responsibilities outside [0, 1], or an ``env_layout`` that does not fit the
            obstacles; the message names the argument, what was found and what was expected.
    """
    if responsibility is None and active is None and visible is None:
        # the common call (no masks, no responsibilities) of a shape seen before, on open space
        # or one ObstacleSet: the plan's plain kernel, for arguments of its types
        try:
            kernel, buf, shape = _plain_calls[positions.shape]
            obs_buf = (_OPEN if obstacles is None else obstacles._shared_batch)._call_buffer
        except (AttributeError, KeyError, TypeError):
            pass
        else:
            if params is None:
                params_f = _DEFAULT_PARAMS_F
            else:
                last = _last_params
                params_f = last[1] if last[0] is params else _call_params(params)
            out = _empty(shape)
            try:
                status = kernel(
                    positions, velocities, pref_velocities, radii, max_speeds, params_f, obs_buf,
                    buf, out,
                )  # fmt: skip
            except (TypeError, ValueError):  # not all of the kernel's array types: copies
                return _general_velocities(
                    positions, velocities, pref_velocities, radii, max_speeds, obstacles,
                    params, None, None, None, convert=True,
                )  # fmt: skip
            if status == 0.0:  # _DONE
                return out
    return _general_velocities(
        positions, velocities, pref_velocities, radii, max_speeds, obstacles, params,
        responsibility, active, visible,
    )  # fmt: skip


def _general_velocities(
    positions, velocities, pref_velocities, radii, max_speeds, obstacles, params, responsibility,
    active, visible, convert=False,
) -> np.ndarray:  # fmt: skip
    """:func:`orca_velocities` for every call that its plain call (:attr:`_CallPlan.plain`)
    does not finish: masks, responsibilities, obstacle batches, arrays to convert (``convert``:
    known to be, the plain kernel turned their types down), the first call of a shape or an
    obstacle range, bad input."""
    params_f = _DEFAULT_PARAMS_F if params is None else _call_params(params)
    plan = _plans.get(getattr(positions, "shape", None))
    if plan is None:
        try:
            shape = np.shape(positions)
        except ValueError:  # a ragged sequence: the error names the argument
            shape = real_array("positions", positions).shape
        plan = _new_plan(shape)
    if obstacles is None:
        batch_obs = _OPEN
        env_layout = plan.zero_layout
    elif type(obstacles) is ObstacleSet:
        batch_obs = getattr(obstacles, "_shared_batch", None) or _shared_batch(obstacles)
        env_layout = plan.zero_layout
    else:
        batch_obs = _resolve_obstacles(obstacles, plan.n_env)
        env_layout = _env_layout(batch_obs, plan.n_env)
    use_alpha = responsibility is not None
    plain_call = not use_alpha and active is None and visible is None
    alpha = responsibility if use_alpha else plan.no_alpha
    act = plan.all_true if active is None else active
    vis = plan.all_true if visible is None else visible
    out = np.empty(plan.shape)
    status = None
    if not convert:
        try:
            status = plan.kernel(
                positions, velocities, pref_velocities, radii, max_speeds, alpha, act, vis,
                use_alpha, env_layout, params_f, batch_obs._call_buffer, plan.buf, out,
            )  # fmt: skip
        except (TypeError, ValueError):  # not all of the kernel's array types
            pass
        else:
            if status == _DONE and (plan.plain is not None or not plain_call):
                return out
    agents = (positions, velocities, pref_velocities, radii, max_speeds, alpha, act, vis)
    if status is None:  # copies that are
        agents = _converted(agents, use_alpha)
        env_layout = np.array(env_layout, dtype=np.int64, order="C")
        status = plan.kernel(
            *agents, use_alpha, env_layout, params_f, batch_obs._call_buffer, plan.buf, out
        )
    if status != _DONE:
        _settle(status, plan, agents, use_alpha, env_layout, params_f, batch_obs, out)
    if plan.plain is None and plain_call:
        plan.set_plain()  # the next calls like this one take it
    return out


_empty = np.empty
_F64 = np.dtype(np.float64)
_BOOL = np.dtype(np.bool_)
_DONE = 0.0
_BAD_VALUES = -1.0
_BAD_LAYOUT = -2.0
_SMALL_WORK = -3.0
_BAD_SHAPES = -4.0
_MAX_PLANS = 16


def _settle(status, plan, agents, use_alpha, env_layout, params_f, batch_obs, out) -> None:
    """Act on a kernel status other than ``_DONE`` (pack the obstacles for the range the
    agents need, grow the work buffers, or raise for bad input) and call again until done."""
    for _ in range(8):
        if status > 0.0:  # the obstacle range of these agents: its cell lists
            batch_obs._call_buffer = batch_obs.packed(status).call_buffer
        elif status == _SMALL_WORK:
            max_cand = int(batch_obs._call_buffer[4])
            plan.resize(*scratch_sizes(max_cand, int(params_f[5]), plan.n_agents))
        elif status == _BAD_LAYOUT:
            raise ValueError(
                f"obstacles: env_layout {env_layout.tolist()} does not give every one of the "
                f"{plan.n_env} envs a layout index in [0, {len(batch_obs.sets)}) (the "
                "ObstacleBatch's sets)"
            )
        else:
            _raise_bad_agents(agents, use_alpha, status)
        status = plan.kernel(
            *agents, use_alpha, env_layout, params_f, batch_obs._call_buffer, plan.buf, out
        )
        if status == _DONE:
            return
    raise RuntimeError("orca_velocities: the obstacle and work buffers did not settle")


_AGENT_ARGS = (
    "positions", "velocities", "pref_velocities", "radii", "max_speeds", "responsibility",
    "active", "visible",
)  # fmt: skip
"""The names of :func:`orca_velocities`' agent arrays, in the order of its kernel."""


def _converted(agents: tuple, use_alpha: bool) -> tuple:
    """:func:`orca_velocities`'s agent arrays copied into the kernel's array types, their
    types (:func:`real_array`) and shapes checked (ValueError naming the first that does not
    fit)."""
    converted = tuple(
        real_array(name, a, _F64 if k < 6 else _BOOL)
        for k, (name, a) in enumerate(zip(_AGENT_ARGS, agents, strict=True))
    )
    _raise_bad_agents(converted, use_alpha, _BAD_SHAPES)
    return converted


def _raise_bad_agents(agents: tuple, use_alpha: bool, status: float) -> None:
    """Raise the ValueError for agent arrays that the kernel turned down; return if it was
    for their shapes (``_BAD_SHAPES``) and these fit."""
    shapes = [np.shape(a) for a in agents]
    if not use_alpha:
        shapes[5] = None
    _agent_shapes(*shapes)
    if status == _BAD_SHAPES:
        return
    pos, vel, pref, rad, vmax, alpha = (np.asarray(a) for a in agents[:6])
    _check_values(pos, vel, pref, rad, vmax, alpha if use_alpha else None)
    raise ValueError("orca_velocities: a value is not finite or out of range")


class _CallPlan:
    """:func:`orca_velocities`'s work buffers for one shape of ``positions``.

    ``buf`` (int64) holds ``(E, N, nf, ni, nb)``, ``nb_order`` (``nb_order[e, i]`` lists
    agent i's others, last sorted by their distance, :func:`_velocities_core`), ``ni`` ints of
    work, then the float64 bits of ``agent_f`` and of ``nf`` floats of work, ``nb`` words of
    the bool ``flags`` ``(E, N, 2)``, and the arguments that :attr:`plain` leaves out
    (:func:`_plain_arguments`): ``E`` zeros (the env layouts), one zero (``alpha``) and the
    words of ``E * N`` bools True (the masks). Its contents are written by the compiled call
    alone, which holds the GIL (:meth:`resize` makes a new buffer): concurrent calls cannot
    interleave on them.

    ``kernel`` is the compiled call on all the arguments of :func:`_velocities_core`,
    ``plain`` (set by the first call without masks and responsibilities) the one for calls
    without them: fewer arguments to type and unbox, less time per call.
    """

    def __init__(self, shape: tuple[int, ...]):
        single, n_env, n_agents = _agent_shapes(shape, *(None,) * 7)
        self.shape = shape
        self.single = single
        self.n_env = n_env
        self.n_agents = n_agents
        self.kernel = _kernel(single)
        self.plain = None
        lead = shape[:-1]
        self.all_true = np.ones(lead, dtype=np.bool_)
        self.no_alpha = np.zeros((1,) * (len(lead) + 1))
        self.zero_layout = np.zeros(n_env, dtype=np.int64)
        self._nb_order = index_history(n_env, n_agents).ravel()
        self.resize(0, 0)

    def resize(self, nf: int, ni: int) -> None:
        """A new buffer with ``nf`` floats and ``ni`` ints of work (neighbour orders kept)."""
        e, n = self.n_env, self.n_agents
        k = self._nb_order.size
        nb = -(-2 * e * n // 8)
        nt = -(-e * n // 8)
        buf = np.zeros(PLAN_HEADER + k + ni + 3 * e * n + nf + nb + e + 1 + nt, dtype=np.int64)
        buf[:PLAN_HEADER] = (e, n, nf, ni, nb)
        buf[PLAN_HEADER : PLAN_HEADER + k] = self._nb_order
        buf[buf.size - nt :].view(np.bool_)[:] = True
        self._nb_order = buf[PLAN_HEADER : PLAN_HEADER + k]
        self.buf = buf
        if self.plain is not None:
            _plain_calls[self.shape] = (self.plain, buf, self.shape)

    def set_plain(self) -> None:
        """Compile (or load) :attr:`plain` and list it for :func:`orca_velocities`' common
        call (``_plain_calls``)."""
        self.plain = _kernel(self.single, plain=True)
        _plain_calls[self.shape] = (self.plain, self.buf, self.shape)


_plans: dict[tuple, _CallPlan] = {}
_plain_calls: dict[tuple, tuple] = {}
"""``(plain, buf, shape)`` of the plans in ``_plans`` that have a plain kernel, by shape."""


def _new_plan(shape: tuple) -> _CallPlan:
    """A plan for ``positions`` of this shape (ValueError if it is not ``(N, 2)`` or
    ``(E, N, 2)``), kept for the next calls."""
    shape = tuple(int(d) for d in shape)
    plan = _plans.get(shape)
    if plan is None:
        plan = _CallPlan(shape)
        if len(_plans) >= _MAX_PLANS:
            _plain_calls.pop(_plans.pop(next(iter(_plans))).shape, None)
        _plans[shape] = plan
    return plan


def _call_params(params) -> np.ndarray:
    """:func:`params_array` and ``max_neighbors`` for :func:`_velocities_core` (the last
    object's are kept)."""
    global _last_params
    last = _last_params
    if last[0] is params:
        return last[1]
    params = _check_params(params)
    arr = np.append(params_array(params), float(params.max_neighbors))
    _last_params = (params, arr)
    return arr


@njit(cache=True, inline="always", error_model="numpy")
def _velocities_core(
    pos,
    vel,
    pref,
    radii,
    speeds,
    alpha,
    active,
    visible,
    use_alpha,
    env_layout,
    params_f,
    obs_buf,
    buf,
    out,
):
    """:func:`orca_velocities`'s compiled part on ``(E, N, ...)`` agent arrays: check the
    shapes and values, fill the buffers, run ORCA.

    ``buf`` is a :class:`_CallPlan`'s, ``obs_buf`` a :attr:`PackedObstacles.call_buffer`;
    ``params_f`` is :func:`params_array` followed by ``max_neighbors``. Returns ``_DONE`` once
    ``out`` holds the new velocities, else, having computed nothing: ``_BAD_SHAPES``,
    ``_BAD_VALUES`` (a non-finite value, a radius <= 0, a speed < 0, a responsibility outside
    [0, 1]), the obstacle range these agents need (> 0, as radii are) when ``obs_buf`` is for
    another, ``_BAD_LAYOUT`` (an env's layout index outside ``obs_buf``), or ``_SMALL_WORK``
    when the work buffers are shorter than :func:`heronav.crowd.kernel.scratch_sizes`.

    Neighbour selection uses the history in ``nb_order`` (the insertion sort of
    :func:`heronav.crowd.kernel._ordered_neighbours`, nearly free when agents moved little
    since the last call) with exact ties in index order (:func:`heronav.crowd.kernel.
    history_velocities`): the result is exactly that of a fresh selection
    (:func:`heronav.crowd.kernel.orca_batch`), whatever the history holds.

    Compiled as it is for batches, inside :func:`_velocities_single` for one env
    (:func:`_kernel`).
    """
    e = buf[0]
    n = buf[1]
    nf = buf[2]
    ni = buf[3]
    nb = buf[4]
    m = max(n - 1, 0)
    lead = (e, n)
    if (
        pos.shape != (e, n, 2)
        or vel.shape != pos.shape
        or pref.shape != pos.shape
        or out.shape != pos.shape
        or radii.shape != lead
        or speeds.shape != lead
        or active.shape != lead
        or visible.shape != lead
        or (use_alpha and alpha.shape != (e, n, n))
    ):
        return _BAD_SHAPES
    if env_layout.shape[0] != e:
        return _BAD_LAYOUT
    if e * n == 0:
        return _DONE
    # -- values (orca_velocities finds and names a bad one)
    max_r = 0.0
    max_s = 0.0
    for k in range(e):
        for i in range(n):
            r = radii[k, i]
            s = speeds[k, i]
            if not (
                _valid(_FINITE, pos[k, i, 0])
                and _valid(_FINITE, pos[k, i, 1])
                and _valid(_FINITE, vel[k, i, 0])
                and _valid(_FINITE, vel[k, i, 1])
                and _valid(_FINITE, pref[k, i, 0])
                and _valid(_FINITE, pref[k, i, 1])
                and _valid(_RADIUS, r)
                and _valid(_SPEED, s)
            ):
                return _BAD_VALUES
            max_r = max(max_r, r)
            max_s = max(max_s, s)
    if use_alpha:
        for k in range(e):
            for i in range(n):
                for j in range(n):
                    if not _valid(_SHARE, alpha[k, i, j]):
                        return _BAD_VALUES
    # -- obstacles: the cell lists for the range of these agents (obstacle_range)
    range_m, max_cand, obs = obstacle_arrays(obs_buf)
    need_range = cell_range(params_f[2], max_s, max_r)
    if need_range != range_m:
        return need_range
    n_lay = obs[2].shape[0]
    for k in range(e):
        if env_layout[k] < 0 or env_layout[k] >= n_lay:
            return _BAD_LAYOUT
    max_neighbors = int(params_f[5])
    need_f, need_i = scratch_sizes(max_cand, max_neighbors, n)
    if need_f > nf or need_i > ni:
        return _SMALL_WORK
    # -- agents
    o = PLAN_HEADER
    nb_order = buf[o : o + e * n * m].reshape((e, n, m))
    o += e * n * m
    work_i = buf[o : o + ni]
    o += ni
    floats = buf[o : o + 3 * e * n + nf].view(np.float64)
    agent_f = floats[: 3 * e * n].reshape((e, n, 3))
    work_f = floats[3 * e * n :]
    o += 3 * e * n + nf
    flags = buf[o : o + nb].view(np.bool_)[: 2 * e * n].reshape((e, n, 2))
    for k in range(e):
        for i in range(n):
            agent_f[k, i, 0] = radii[k, i]
            agent_f[k, i, 1] = speeds[k, i]
            agent_f[k, i, 2] = speeds[k, i]
            flags[k, i, 0] = active[k, i]
            flags[k, i, 1] = visible[k, i]
    scratch = _scratch(max_cand, max_neighbors, n, work_f, work_i)
    history_velocities(
        pos, vel, pref, agent_f, flags, alpha, use_alpha, env_layout, obs, params_f,
        max_neighbors, nb_order, scratch, out,
    )  # fmt: skip
    return _DONE


def _velocities_single(
    pos, vel, pref, radii, speeds, alpha, active, visible, use_alpha, env_layout, params_f,
    obs_buf, buf, out,
):  # fmt: skip
    """:func:`_velocities_core` for one env: ``(N, ...)`` agent arrays (compiled by
    :func:`_kernel`)."""
    return _velocities_core(
        pos[None], vel[None], pref[None], radii[None], speeds[None], alpha[None], active[None],
        visible[None], use_alpha, env_layout, params_f, obs_buf, buf, out[None],
    )  # fmt: skip


@njit(cache=True, inline="always", error_model="numpy")
def _plain_arguments(buf):
    """``(env_layout, alpha, mask)`` for a call without masks and responsibilities: views of
    the last words of a :class:`_CallPlan`'s ``buf`` (``E`` zeros, one zero ``(1, 1, 1)``,
    ``(E, N)`` bools True)."""
    e = buf[0]
    n = buf[1]
    nt = -(-e * n // 8)
    o = buf.size - nt - 1 - e
    env_layout = buf[o : o + e]
    alpha = buf[o + e : o + e + 1].view(np.float64).reshape((1, 1, 1))
    mask = buf[o + e + 1 :].view(np.bool_)[: e * n].reshape((e, n))
    return env_layout, alpha, mask


def _velocities_plain(pos, vel, pref, radii, speeds, params_f, obs_buf, buf, out):
    """:func:`_velocities_core` on ``(E, N, ...)`` agent arrays without masks and
    responsibilities (:func:`_plain_arguments`; compiled by :func:`_kernel`)."""
    env_layout, alpha, mask = _plain_arguments(buf)
    return _velocities_core(
        pos, vel, pref, radii, speeds, alpha, mask, mask, False, env_layout, params_f, obs_buf,
        buf, out,
    )  # fmt: skip


def _velocities_plain_single(pos, vel, pref, radii, speeds, params_f, obs_buf, buf, out):
    """:func:`_velocities_plain` for one env: ``(N, ...)`` agent arrays."""
    env_layout, alpha, mask = _plain_arguments(buf)
    return _velocities_core(
        pos[None], vel[None], pref[None], radii[None], speeds[None], alpha, mask, mask, False,
        env_layout, params_f, obs_buf, buf, out[None],
    )  # fmt: skip


def _signature(single: bool, plain: bool = False):
    """The one signature :func:`_kernel` compiles: C-contiguous writeable arrays."""
    f1, f2, f3 = types.float64[::1], types.float64[:, ::1], types.float64[:, :, ::1]
    b1, b2 = types.boolean[::1], types.boolean[:, ::1]
    i1 = types.int64[::1]
    vec, per_agent, pair, mask = (f2, f1, f2, b1) if single else (f3, f2, f3, b2)
    if plain:
        return types.float64(vec, vec, vec, per_agent, per_agent, f1, i1, i1, vec)
    return types.float64(
        vec, vec, vec, per_agent, per_agent, pair, mask, mask, types.boolean, i1, f1, i1, i1, vec
    )


_PY_FUNCS = {
    (True, False): _velocities_single,
    (False, False): _velocities_core.py_func,
    (True, True): _velocities_plain_single,
    (False, True): _velocities_plain,
}
_kernels: dict[tuple[bool, bool], object] = {}


def _kernel(single: bool, plain: bool = False):
    """The compiled entry for one env (:func:`_velocities_single`) or for a batch
    (:func:`_velocities_core`), or, ``plain``, for calls without masks and responsibilities
    (:func:`_velocities_plain_single`, :func:`_velocities_plain`), compiled for
    :func:`_signature` alone on first use: arguments of other types raise TypeError instead
    of compiling anew."""
    key = (single, plain)
    kernel = _kernels.get(key)
    if kernel is None:
        sig = _signature(single, plain)
        kernel = njit([sig], cache=True, error_model="numpy")(_PY_FUNCS[key])
        _kernels[key] = kernel
    return kernel


def _velocities(ag: Agents, obstacles, params: OrcaParams) -> np.ndarray:
    batch_obs = _resolve_obstacles(obstacles, ag.n_env)
    packed = batch_obs.packed(obstacle_range(params, ag.agent_f[..., 1], ag.agent_f[..., 0]))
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
        packed.kernel_args,
        params_array(params),
        int(params.max_neighbors),
        packed.max_cand,
        out,
    )
    return out


def _resolve_obstacles(obstacles, n_env: int) -> ObstacleBatch:
    if obstacles is None:
        return _OPEN
    if isinstance(obstacles, ObstacleBatch):
        return obstacles
    if isinstance(obstacles, ObstacleSet):
        return _shared_batch(obstacles)
    return ObstacleBatch(list(obstacles))


_ZERO_LAYOUTS: dict[int, np.ndarray] = {}


def _env_layout(batch_obs: ObstacleBatch, n_env: int) -> np.ndarray:
    """The batch's layout index of every env, read-only for the caller (all zeros, shared,
    where one layout serves every env)."""
    env_layout = batch_obs.env_layout
    if env_layout.shape[0] == 1 and n_env != 1:
        env_layout = _ZERO_LAYOUTS.get(n_env)
        if env_layout is None:
            env_layout = _ZERO_LAYOUTS.setdefault(n_env, np.zeros(n_env, dtype=np.int64))
    if env_layout.shape[0] != n_env:
        raise ValueError(
            f"obstacles: {env_layout.shape[0]} layouts given for {n_env} envs (expected one "
            "ObstacleSet for all envs, or one per env)"
        )
    return env_layout


def obstacle_range(params: OrcaParams, max_speeds, radii) -> float:
    """The obstacle range (m) of the cell lists that agents of these speeds and radii need.

    An agent looks for obstacle edges within ``time_horizon_obst * max_speed + radius``; the
    cell lists of an :class:`ObstacleBatch` (:meth:`ObstacleBatch.packed`) are built for the
    largest of a crowd, rounded up to a multiple of 0.5 m so that few ranges are built
    (:func:`heronav.crowd.kernel.cell_range`, which :func:`orca_velocities`' compiled call
    uses too).

    Args:
        params: the crowd's ORCA parameters (``time_horizon_obst`` is read).
        max_speeds, radii: array-likes of the agents' maximum speeds and radii, any shape
            (empty ones count as 0).
    """
    max_speed = float(np.max(max_speeds, initial=0.0))
    return float(cell_range(params.time_horizon_obst, max_speed, float(np.max(radii, initial=0.0))))


def params_array(params: OrcaParams, contact_slack_m: float = 1e-3) -> np.ndarray:
    """``params_f`` of the kernels: neighbor_dist, tau, tau_o, dt, contact slack (ValueError
    unless a finite number >= 0)."""
    if (
        isinstance(contact_slack_m, bool)
        or not isinstance(contact_slack_m, Real)
        or not 0.0 <= contact_slack_m < math.inf
    ):
        raise ValueError(
            f"contact_slack_m: got {contact_slack_m!r}, expected a finite number of metres >= 0"
        )
    return np.array(
        [
            params.neighbor_dist,
            params.time_horizon,
            params.time_horizon_obst,
            params.time_step,
            contact_slack_m,
        ]
    )


_DEFAULT_PARAMS = OrcaParams()
_DEFAULT_PARAMS_F = np.append(params_array(_DEFAULT_PARAMS), float(_DEFAULT_PARAMS.max_neighbors))
_last_params: tuple = (_DEFAULT_PARAMS, _DEFAULT_PARAMS_F)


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
    pos, vel, pref, rad, vmax = (
        real_array(name, a)
        for name, a in zip(
            _AGENT_ARGS[:5],
            (positions, velocities, pref_velocities, radii, max_speeds),
            strict=True,
        )
    )
    alpha = None if responsibility is None else real_array("responsibility", responsibility)
    act = None if active is None else real_array("active", active, _BOOL)
    vis = None if visible is None else real_array("visible", visible, _BOOL)
    single, n_env, n_agents = _agent_shapes(
        *(None if a is None else a.shape for a in (pos, vel, pref, rad, vmax, alpha, act, vis))
    )
    _check_values(pos, vel, pref, rad, vmax, alpha)
    pspeed = vmax
    if pref_speeds is not None:
        pspeed = real_array("pref_speeds", pref_speeds)
        if pspeed.shape != rad.shape:
            raise ValueError(
                f"pref_speeds: expected shape {rad.shape} (one per agent of positions "
                f"{pos.shape}), got {pspeed.shape}"
            )
        _require("pref_speeds", pspeed, _SPEED)
    lead = (n_env, n_agents)

    def batch(arr, tail=()):
        return np.ascontiguousarray(arr.reshape(lead + tail))

    def mask(arr):
        return np.ones(lead, dtype=np.bool_) if arr is None else batch(arr.astype(np.bool_))

    return Agents(
        single,
        batch(pos, (2,)),
        batch(vel, (2,)),
        batch(pref, (2,)),
        np.ascontiguousarray(np.stack([batch(rad), batch(vmax), batch(pspeed)], axis=-1)),
        np.ascontiguousarray(np.stack([mask(act), mask(vis)], axis=-1)),
        np.zeros((1, 1, 1)) if alpha is None else batch(alpha, (n_agents,)),
        alpha is not None,
    )


def real_array(name: str, value, dtype=_F64) -> np.ndarray:
    """``value`` as a new C-contiguous array of ``dtype`` (float64, or bool for the masks).

    Raises:
        ValueError: naming ``name``, for a ragged sequence or an array of strings, complex
            numbers (which numpy would cut to their real part, with a warning only) or other
            values that are not real numbers.
    """
    try:
        arr = np.asarray(value)
    except ValueError:
        raise ValueError(
            f"{name}: expected an array of real numbers, got a ragged sequence (rows of "
            "different lengths)"
        ) from None
    if arr.dtype.kind in "biuf":
        return np.array(arr, dtype=dtype, order="C")
    if arr.dtype.kind == "O":  # Python numbers (None is NaN, as numpy has it)
        try:
            return np.array(arr, dtype=dtype, order="C")
        except (TypeError, ValueError):
            pass
    raise ValueError(f"{name}: expected real numbers, got an array of dtype {arr.dtype}")


def _agent_shapes(
    positions, velocities, pref_velocities, radii, max_speeds, responsibility, active, visible
) -> tuple[bool, int, int]:
    """``(single, E, N)`` of agent arrays of these shapes (None: an optional one not given).

    Raises:
        ValueError: naming the first argument whose shape does not fit, the shape found and
            the one expected.
    """
    if len(positions) not in (2, 3) or positions[-1] != 2:
        raise ValueError(f"positions: expected shape (N, 2) or (E, N, 2), got {positions}")
    lead = tuple(positions[:-1])
    single = len(lead) == 1
    n_env, n_agents = (1, lead[0]) if single else lead
    per_agent = f"one per agent of positions {tuple(positions)}"
    expected = [
        ("velocities", velocities, tuple(positions), "like positions"),
        ("pref_velocities", pref_velocities, tuple(positions), "like positions"),
        ("radii", radii, lead, per_agent),
        ("max_speeds", max_speeds, lead, per_agent),
        ("responsibility", responsibility, lead + (n_agents,), f"a row and column {per_agent}"),
        ("active", active, lead, per_agent),
        ("visible", visible, lead, per_agent),
    ]
    for name, got, want, what in expected:
        if got is not None and tuple(got) != want:
            raise ValueError(f"{name}: expected shape {want} ({what}), got {tuple(got)}")
    return single, int(n_env), int(n_agents)


_FINITE = 0
_RADIUS = 1
_SPEED = 2
_SHARE = 3
_EXPECTED = ("finite values", "finite radii > 0", "finite speeds >= 0", "values in [0, 1]")
"""What the arguments of each kind of :func:`_valid` must hold, for the error messages."""


@njit(cache=True, inline="always", error_model="numpy")
def _valid(kind, x):
    """Whether ORCA takes ``x`` as a value of this kind: ``_FINITE`` (positions and
    velocities), ``_RADIUS`` (finite, > 0), ``_SPEED`` (finite, >= 0) or ``_SHARE`` (a
    responsibility, in [0, 1]); the rules of :func:`_velocities_core` and
    :func:`_check_values` alike."""
    if kind == _RADIUS:
        return 0.0 < x < math.inf
    if kind == _SPEED:
        return 0.0 <= x < math.inf
    if kind == _SHARE:
        return 0.0 <= x <= 1.0
    return math.isfinite(x)


@njit(cache=True, error_model="numpy")
def _valid_values(kind, values):
    """:func:`_valid` of every value of a flat array."""
    ok = np.empty(values.size, dtype=np.bool_)
    for t in range(values.size):
        ok[t] = _valid(kind, values[t])
    return ok


def _check_values(pos, vel, pref, radii, max_speeds, alpha) -> None:
    """Raise ValueError naming the first argument holding a value ORCA cannot take."""
    _require("positions", pos, _FINITE)
    _require("velocities", vel, _FINITE)
    _require("pref_velocities", pref, _FINITE)
    _require("radii", radii, _RADIUS)
    _require("max_speeds", max_speeds, _SPEED)
    if alpha is not None:
        _require("responsibility", alpha, _SHARE)


def _require(name: str, arr: np.ndarray, kind: int) -> None:
    """Raise ValueError naming ``name`` where ``arr`` holds a value not :func:`_valid` of
    this kind: the first such value, its index and how many there are."""
    arr = np.asarray(arr, dtype=np.float64)
    ok = _valid_values(kind, np.ascontiguousarray(arr).ravel()).reshape(arr.shape)
    if not np.all(ok):
        bad = np.argwhere(~ok)
        where = tuple(int(i) for i in bad[0])
        raise ValueError(
            f"{name}: expected {_EXPECTED[kind]}, found {float(arr[where])!r} at index {where} "
            f"({len(bad)} of {arr.size} values)"
        )


def _check_params(params) -> OrcaParams:
    params = _DEFAULT_PARAMS if params is None else params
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
        packed = batch_obs.packed(obstacle_range(params, ag.agent_f[..., 1], ag.agent_f[..., 0]))
        guard_contacts(
            ag.pos,
            v_new,
            ag.agent_f,
            ag.flags,
            params_array(params, contact_slack_m),
            _env_layout(batch_obs, ag.n_env),
            packed.kernel_args,
            6,
        )
    new_pos = ag.pos + v_new * params.time_step
    return (new_pos[0], v_new[0]) if ag.single else (new_pos, v_new)
