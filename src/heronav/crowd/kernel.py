"""The batched ORCA step: one compiled call computes new velocities for ``E`` envs.

Per agent (RVO2 ``computeNeighbors`` + ``computeNewVelocity``, ``notes/orca.md`` section 3):
obstacle neighbours from the agent's grid cell, sorted by distance with ties in BSP-traversal
order; the ``max_neighbors`` nearest agents within ``neighbor_dist``; obstacle lines, then agent
lines; LP2, and LP3 where LP2 fails. The step is synchronous: every agent sees the pre-step state.

Array layout (struct of arrays, leading env axis ``E``; see :class:`~heronav.crowd.orca.
PackedObstacles` for the obstacle arrays, passed as one tuple ``obs``):

* ``agent_f[e, i] = (radius, max_speed, pref_speed)``; ``flags[e, i] = (active, visible)``;
* ``params_f = (neighbor_dist, time_horizon, time_horizon_obst, time_step, contact_slack)``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from heronav.crowd._vec import dist_sq_point_segment_inv, left_of
from heronav.crowd.contact import guard_contacts
from heronav.crowd.halfplanes import agent_line, obstacle_lines
from heronav.crowd.linear_program import lp2, lp3

TIE_EPS = 1e-9
"""Relative difference below which two obstacle distances are a tie (broken in tree order).

Two edges meeting at the vertex nearest to the agent are equidistant; computed through the
endpoint or the projection branch, their float64 distances may differ in the last bits."""


@njit(cache=True, inline="always", error_model="numpy")
def _tree_meet(e1, e2, obs_i):
    """``(a, ca, cb)``: the lowest common ancestor ``a`` of edges ``e1 != e2`` in RVO2's obstacle
    tree and its children on the paths down to them (``-1`` where ``e1`` or ``e2`` is ``a``).
    ``obs_i[v, 3:7] = (tree_left, tree_right, tree_parent, tree_depth)``."""
    a = e1
    b = e2
    ca = -1
    cb = -1
    while obs_i[a, 6] > obs_i[b, 6]:
        ca = a
        a = obs_i[a, 5]
    while obs_i[b, 6] > obs_i[a, 6]:
        cb = b
        b = obs_i[b, 5]
    while a != b:
        ca = a
        a = obs_i[a, 5]
        cb = b
        b = obs_i[b, 5]
    return a, ca, cb


@njit(cache=True, inline="always", error_model="numpy")
def _visited_first(a, ca, cb, px, py, obs_f, obs_i):
    """Whether RVO2's tree query at ``(px, py)`` visits ``e1`` before ``e2``, given their meeting
    point ``(a, ca, cb)`` (:func:`_tree_meet`).

    The query visits the child on the agent's side of a node's line, then the node, then the
    other child; so the order of two edges is decided at their lowest common ancestor."""
    n2 = obs_i[a, 0]
    side = left_of(obs_f[a, 0], obs_f[a, 1], obs_f[n2, 0], obs_f[n2, 1], px, py)
    near = obs_i[a, 3] if side >= 0.0 else obs_i[a, 4]
    if ca == -1:  # e1 is the ancestor: it comes after e2 only if e2 is in the near subtree
        return cb != near
    return ca == near  # e1 below a (e2 = a, or e2 in the other subtree): first if on the near side


@njit(cache=True, inline="always", error_model="numpy")
def _tree_before(e1, e2, px, py, obs_f, obs_i):
    """True if RVO2's obstacle-tree query at ``(px, py)`` visits edge ``e1`` before ``e2``.

    Ties in the obstacle distances are nearly always two edges meeting at the vertex nearest to
    the agent, an edge and its successor; their meeting point in the tree is stored in
    ``obs_i[v, 7:10]`` (:func:`successor_meets`), so those cost one side test instead of a walk.
    """
    if obs_i[e1, 0] == e2:
        return _visited_first(obs_i[e1, 7], obs_i[e1, 8], obs_i[e1, 9], px, py, obs_f, obs_i)
    if obs_i[e2, 0] == e1:  # the order is total: e1 first iff not e2 first
        return not _visited_first(obs_i[e2, 7], obs_i[e2, 8], obs_i[e2, 9], px, py, obs_f, obs_i)
    a, ca, cb = _tree_meet(e1, e2, obs_i)
    return _visited_first(a, ca, cb, px, py, obs_f, obs_i)


@njit(cache=True, error_model="numpy")
def successor_meets(obs_i):
    """``(V, 3)``: for every edge ``v``, :func:`_tree_meet` of ``v`` and its successor
    ``obs_i[v, 0]`` (``-1`` rows for an edge that is its own successor)."""
    v = obs_i.shape[0]
    out = np.full((v, 3), -1, dtype=np.int64)
    for e in range(v):
        nx = obs_i[e, 0]
        if nx != e:
            a, ca, cb = _tree_meet(e, nx, obs_i)
            out[e, 0] = a
            out[e, 1] = ca
            out[e, 2] = cb
    return out


@njit(cache=True, error_model="numpy")
def scratch_sizes(max_cand, max_neighbors, n_agents):
    """Lengths of the float and int work buffers of :func:`_scratch`."""
    cap = max_cand + max_neighbors + 1
    nn = n_agents * n_agents
    nf = 8 * cap + (max_cand + 1) + (max_neighbors + 1) + (n_agents + 1) + nn
    ni = (max_cand + 1) + (max_neighbors + 1) + (n_agents + 1)
    return nf, ni


@njit(cache=True, inline="always", error_model="numpy")
def _scratch(max_cand, max_neighbors, n_agents, fbuf, ibuf):
    """Work arrays as views into two buffers (allocated here if too small)."""
    cap = max_cand + max_neighbors + 1
    nn = n_agents * n_agents
    nf, ni = scratch_sizes(max_cand, max_neighbors, n_agents)
    if fbuf.size < nf:
        fbuf = np.empty(nf)
    if ibuf.size < ni:
        ibuf = np.empty(ni, dtype=np.int64)
    f0 = 8 * cap
    f1 = f0 + max_cand + 1
    f2 = f1 + max_neighbors + 1
    f3 = f2 + n_agents + 1
    i1 = max_cand + 1
    i2 = i1 + max_neighbors + 1
    return (
        fbuf[:f0].reshape((8, cap)),
        fbuf[f0:f1],
        ibuf[:i1],
        fbuf[f1:f2],
        ibuf[i1:i2],
        fbuf[f2:f3],
        ibuf[i2 : i2 + n_agents + 1],
        fbuf[f3 : f3 + nn].reshape((n_agents, n_agents)),
    )


@njit(cache=True, inline="always", error_model="numpy")
def _distances(e, pos, flags, dist):
    """``dist[i, j]``: squared distance from agent i to agent j of env ``e``, ``inf`` where j
    takes no part or is invisible and on the diagonal (each pair computed once: ``p_j - p_i``
    and ``p_i - p_j`` square to the same value)."""
    n = pos.shape[1]
    for i in range(n):
        px = pos[e, i, 0]
        py = pos[e, i, 1]
        seen_i = flags[e, i, 0] and flags[e, i, 1]
        dist[i, i] = math.inf
        for j in range(i + 1, n):
            ddx = pos[e, j, 0] - px
            ddy = pos[e, j, 1] - py
            d = ddx * ddx + ddy * ddy
            dist[i, j] = d if flags[e, j, 0] and flags[e, j, 1] else math.inf
            dist[j, i] = d if seen_i else math.inf


@njit(cache=True, inline="always", error_model="numpy")
def _selected_neighbours(i, dist, nd_sq, max_neighbors, cand_d, cand_id, ag_id):
    """Agent neighbours without history: gather candidates from ``dist[i]`` (:func:`_distances`),
    then select smallest-first (the first of equals wins, as in RVO2's insertion). Returns the
    count written to ``ag_id``."""
    n_c = 0
    for j in range(dist.shape[0]):
        d = dist[i, j]
        if d < nd_sq:
            cand_d[n_c] = d
            cand_id[n_c] = j
            n_c += 1
    n_ag = min(max_neighbors, n_c)
    for t in range(n_ag):
        best = 0
        bd = math.inf
        for u in range(n_c):
            if cand_d[u] < bd:
                bd = cand_d[u]
                best = u
        ag_id[t] = cand_id[best]
        cand_d[best] = math.inf
    return n_ag


@njit(cache=True, inline="always", error_model="numpy")
def _ordered_neighbours(e, i, dist, nb_order, nd_sq, max_neighbors, cand_d, ag_id):
    """Agent neighbours with history: ``nb_order[e, i]`` lists the other agents by their
    distance at the previous step; a stable in-place insertion sort of the new distances
    (``dist[i]``, :func:`_distances`) in that order is nearly free of moves, and an element
    not below its predecessor (most) costs one comparison. The result equals RVO2's (the
    nearest within range, ascending) except for the order of exact ties."""
    m = dist.shape[0] - 1
    for t in range(m):
        cand_d[t] = dist[i, nb_order[e, i, t]]
    for t in range(1, m):
        d = cand_d[t]
        if cand_d[t - 1] > d:
            j = nb_order[e, i, t]
            k = t
            while k > 0 and cand_d[k - 1] > d:
                cand_d[k] = cand_d[k - 1]
                nb_order[e, i, k] = nb_order[e, i, k - 1]
                k -= 1
            cand_d[k] = d
            nb_order[e, i, k] = j
    n_ag = 0
    while n_ag < max_neighbors and n_ag < m and cand_d[n_ag] < nd_sq:
        ag_id[n_ag] = nb_order[e, i, n_ag]
        n_ag += 1
    return n_ag


@njit(cache=True, error_model="numpy")
def env_velocities(
    e,
    pos,
    vel,
    pref,
    agent_f,
    flags,
    alpha,
    use_alpha,
    lay,
    obs,
    params_f,
    max_neighbors,
    nb_order,
    use_order,
    scratch,
    out,
):
    """New velocities ``out[e, i]`` of env ``e`` (inactive agents get zero).

    ``obs = (obs_f, obs_i, grid_f, grid_i, cell_ptr, cell_items)`` (:class:`~heronav.crowd.
    orca.PackedObstacles`), ``lay`` the env's layout in them. With ``use_order``,
    ``nb_order[e, i, :N-1]`` holds agent i's other agents in the order of their distance at the
    previous step, and is updated (:func:`_ordered_neighbours`). Agent distances are computed
    once per pair (:func:`_distances`).
    """
    obs_f, obs_i, grid_f, grid_i, cell_ptr, cell_items = obs
    lines, ob_d, ob_id, ag_d, ag_id, cand_d, cand_id, dist = scratch
    qx = lines[0]
    qy = lines[1]
    dx = lines[2]
    dy = lines[3]
    pqx = lines[4]
    pqy = lines[5]
    pdx = lines[6]
    pdy = lines[7]
    neighbor_dist = params_f[0]
    tau = params_f[1]
    tau_o = params_f[2]
    dt = params_f[3]
    nd_sq = neighbor_dist * neighbor_dist
    n_agents = pos.shape[1]
    ox = grid_f[lay, 0]
    oy = grid_f[lay, 1]
    cell = grid_f[lay, 2]
    ncols = grid_i[lay, 0]
    nrows = grid_i[lay, 1]
    poff = grid_i[lay, 2]
    _distances(e, pos, flags, dist)
    for i in range(n_agents):
        if not flags[e, i, 0]:
            out[e, i, 0] = 0.0
            out[e, i, 1] = 0.0
            continue
        px = pos[e, i, 0]
        py = pos[e, i, 1]
        vx = vel[e, i, 0]
        vy = vel[e, i, 1]
        r = agent_f[e, i, 0]
        vm = agent_f[e, i, 1]
        # -- obstacle neighbours
        n_ob = 0
        if ncols > 0:
            col = int(math.floor((px - ox) / cell))
            row = int(math.floor((py - oy) / cell))
            if 0 <= col < ncols and 0 <= row < nrows:
                rng = tau_o * vm + r
                rng_sq = rng * rng
                k = poff + row * ncols + col
                for it in range(cell_ptr[k], cell_ptr[k + 1]):
                    ed = cell_items[it]
                    b = obs_i[ed, 0]
                    ax_ = obs_f[ed, 0]
                    ay_ = obs_f[ed, 1]
                    bx_ = obs_f[b, 0]
                    by_ = obs_f[b, 1]
                    if left_of(ax_, ay_, bx_, by_, px, py) >= 0.0:
                        continue
                    d = dist_sq_point_segment_inv(ax_, ay_, bx_, by_, obs_f[ed, 4], px, py)
                    if d >= rng_sq:
                        continue
                    m = n_ob
                    while m > 0 and (
                        d < ob_d[m - 1] - TIE_EPS * ob_d[m - 1]
                        or (
                            d <= ob_d[m - 1] + TIE_EPS * ob_d[m - 1]
                            and _tree_before(ed, ob_id[m - 1], px, py, obs_f, obs_i)
                        )
                    ):
                        ob_d[m] = ob_d[m - 1]
                        ob_id[m] = ob_id[m - 1]
                        m -= 1
                    ob_d[m] = d
                    ob_id[m] = ed
                    n_ob += 1
        # -- agent neighbours: the max_neighbors nearest, strictly within neighbor_dist
        if use_order:
            n_ag = _ordered_neighbours(e, i, dist, nb_order, nd_sq, max_neighbors, cand_d, ag_id)
        else:
            n_ag = _selected_neighbours(i, dist, nd_sq, max_neighbors, cand_d, cand_id, ag_id)
        # -- half-planes: obstacles first, then agents
        n_lines = obstacle_lines(
            px, py, vx, vy, r, tau_o, ob_id, n_ob, obs_f, obs_i, qx, qy, dx, dy
        )
        num_obst = n_lines
        for k in range(n_ag):
            j = ag_id[k]
            a = alpha[e, i, j] if use_alpha else 0.5
            ok, lqx, lqy, ldx, ldy = agent_line(
                px,
                py,
                vx,
                vy,
                r,
                pos[e, j, 0],
                pos[e, j, 1],
                vel[e, j, 0],
                vel[e, j, 1],
                agent_f[e, j, 0],
                tau,
                dt,
                a,
            )
            if ok:
                qx[n_lines] = lqx
                qy[n_lines] = lqy
                dx[n_lines] = ldx
                dy[n_lines] = ldy
                n_lines += 1
        # -- linear programs
        fail, rx, ry = lp2(qx, qy, dx, dy, n_lines, vm, pref[e, i, 0], pref[e, i, 1], False)
        if fail < n_lines:
            rx, ry = lp3(qx, qy, dx, dy, n_lines, num_obst, fail, vm, rx, ry, pqx, pqy, pdx, pdy)
        out[e, i, 0] = rx
        out[e, i, 1] = ry


@njit(cache=True, inline="always", error_model="numpy")
def _index_order(e, nb_order):
    """``nb_order[e, i]``: the agents other than i, by index."""
    n = nb_order.shape[1]
    for i in range(n):
        t = 0
        for j in range(n):
            if j != i:
                nb_order[e, i, t] = j
                t += 1


@njit(cache=True, error_model="numpy")
def index_history(n_env, n_agents):
    """A neighbour history ``nb_order`` ``(E, N, N - 1)`` that holds no history yet: every
    agent's others by index (:func:`_index_order`)."""
    nb_order = np.empty((n_env, n_agents, max(n_agents - 1, 0)), dtype=np.int64)
    for e in range(n_env):
        _index_order(e, nb_order)
    return nb_order


@njit(cache=True, inline="always", error_model="numpy")
def _ties_by_index(e, dist, flags, nb_order, nd_sq, max_neighbors):
    """Whether, for every active agent i of env ``e``, the equidistant agents among its
    selected neighbours, and those tied with them, stand in ``nb_order[e, i]`` by index.

    ``nb_order[e, i]`` is sorted by ``dist[i]`` (:func:`_ordered_neighbours`), and its first
    ``max_neighbors`` within ``nd_sq`` are i's neighbours; with ties by index they are those
    of a fresh selection (:func:`_selected_neighbours`, the first of equals first)."""
    if max_neighbors == 0:
        return True
    for i in range(dist.shape[0]):
        if not flags[e, i, 0]:
            continue
        for t in range(1, nb_order.shape[2]):
            a = nb_order[e, i, t - 1]
            d = dist[i, a]
            if not d < nd_sq:
                break
            b = nb_order[e, i, t]
            if dist[i, b] == d:
                if b < a:
                    return False
            elif t >= max_neighbors:  # the runs from t on are not selected
                break
    return True


@njit(cache=True, inline="always", error_model="numpy")
def history_velocities(
    pos,
    vel,
    pref,
    agent_f,
    flags,
    alpha,
    use_alpha,
    env_layout,
    obs,
    params_f,
    max_neighbors,
    nb_order,
    scratch,
    out,
):
    """New velocities ``out[e, i]`` of every env from the neighbour history ``nb_order``
    (:func:`env_velocities` with ``use_order``), exactly those of a fresh selection
    (:func:`orca_batch`) whatever the history holds: where the history leaves equidistant
    neighbours out of index order (:func:`_ties_by_index`), the env is computed again from
    index order.

    :func:`advance` keeps the history's order of exact ties instead, and :func:`orca_batch`
    selects anew; both loop over :func:`env_velocities` themselves (a loop shared with
    :func:`advance`, inlined or not, measured 0.3 us slower per 20-agent ``Crowd.step``, of
    about 6.5 us: numba counted references to the arrays handed to it).
    """
    dist = scratch[7]
    nd_sq = params_f[0] * params_f[0]
    for e in range(pos.shape[0]):
        for attempt in range(2):
            env_velocities(
                e,
                pos,
                vel,
                pref,
                agent_f,
                flags,
                alpha,
                use_alpha,
                env_layout[e],
                obs,
                params_f,
                max_neighbors,
                nb_order,
                True,
                scratch,
                out,
            )
            if attempt == 1 or _ties_by_index(e, dist, flags, nb_order, nd_sq, max_neighbors):
                break
            _index_order(e, nb_order)


@njit(cache=True, error_model="numpy")
def orca_batch(
    pos,
    vel,
    pref,
    agent_f,
    flags,
    alpha,
    use_alpha,
    env_layout,
    obs,
    params_f,
    max_neighbors,
    max_cand,
    out,
):
    """New velocities ``out[e, i]`` for every env, every agent's neighbours selected anew;
    ``alpha[e, i, j]`` when ``use_alpha``."""
    nb_order = np.zeros((1, 1, 1), dtype=np.int64)
    scratch = _scratch(
        max_cand, max_neighbors, pos.shape[1], np.empty(0), np.empty(0, dtype=np.int64)
    )
    for e in range(pos.shape[0]):
        env_velocities(
            e,
            pos,
            vel,
            pref,
            agent_f,
            flags,
            alpha,
            use_alpha,
            env_layout[e],
            obs,
            params_f,
            max_neighbors,
            nb_order,
            False,
            scratch,
            out,
        )


@njit(cache=True, inline="always", error_model="numpy")
def pref_toward_goals(pos, goals, agent_f, flags, pref):
    """CrowdNav's preferred velocity: ``g - p``, scaled to ``pref_speed`` when longer."""
    for e in range(pos.shape[0]):
        for i in range(pos.shape[1]):
            gx = goals[e, i, 0] - pos[e, i, 0]
            gy = goals[e, i, 1] - pos[e, i, 1]
            d = math.sqrt(gx * gx + gy * gy)
            s = agent_f[e, i, 2]
            if d > s:
                gx *= s / d
                gy *= s / d
            if not flags[e, i, 0]:
                gx = 0.0
                gy = 0.0
            pref[e, i, 0] = gx
            pref[e, i, 1] = gy


@njit(cache=True, inline="always", error_model="numpy")
def advance(
    state,
    agent_f,
    flags,
    alpha,
    use_alpha,
    env_layout,
    obs,
    params_f,
    settings,
    nb_order,
    work_f,
    work_i,
):
    """Full crowd steps in place (few arguments: the call is made once per simulator step).

    ``state[0..4] = (pos, vel, goals, pref, new_vel)``, each ``(E, N, 2)``;
    ``settings = (max_neighbors, max_cand, contact_guard, n_steps)``. Per step: preferred
    velocity toward the goal, ORCA, the contact guard (if set), then ``p <- p + v dt`` (``vel``
    gets the velocity travelled). ``nb_order`` is the history of :func:`_ordered_neighbours`
    (exact ties keep its order); ``work_f``/``work_i`` are work buffers
    (:func:`scratch_sizes`), kept between calls.
    """
    pos = state[0]
    vel = state[1]
    goals = state[2]
    pref = state[3]
    new_vel = state[4]
    max_neighbors = settings[0]
    scratch = _scratch(settings[1], max_neighbors, pos.shape[1], work_f, work_i)
    dt = params_f[3]
    for _ in range(settings[3]):
        pref_toward_goals(pos, goals, agent_f, flags, pref)
        for e in range(pos.shape[0]):
            env_velocities(
                e,
                pos,
                vel,
                pref,
                agent_f,
                flags,
                alpha,
                use_alpha,
                env_layout[e],
                obs,
                params_f,
                max_neighbors,
                nb_order,
                True,
                scratch,
                new_vel,
            )
        if settings[2]:
            guard_contacts(pos, new_vel, agent_f, flags, params_f, env_layout, obs, 6)
        for e in range(pos.shape[0]):
            for i in range(pos.shape[1]):
                vel[e, i, 0] = new_vel[e, i, 0]
                vel[e, i, 1] = new_vel[e, i, 1]
                pos[e, i, 0] += new_vel[e, i, 0] * dt
                pos[e, i, 1] += new_vel[e, i, 1] * dt


OBS_I_COLS = 10
"""Columns of ``obs_i`` (:class:`~heronav.crowd.orca.PackedObstacles`)."""

OBS_HEADER = 5
"""Length of the header of an obstacle buffer (:func:`obstacle_buffer`)."""


def obstacle_buffer(range_m: float, max_cand: int, obs: tuple) -> np.ndarray:
    """The obstacle arrays ``obs = (obs_f, obs_i, grid_f, grid_i, cell_ptr, cell_items)`` of
    :class:`~heronav.crowd.orca.PackedObstacles` in one int64 buffer, read back by
    :func:`obstacle_arrays`: ``(V, L, P, I, max_cand)``, the float64 bits of ``(range_m,
    obs_f, grid_f)``, then ``obs_i, grid_i, cell_ptr, cell_items``, each array flattened."""
    obs_f, obs_i, grid_f, grid_i, cell_ptr, cell_items = obs
    head = [obs_f.shape[0], grid_f.shape[0], cell_ptr.size, cell_items.size, max_cand]
    floats = np.concatenate([[range_m], obs_f.ravel(), grid_f.ravel()])
    ints = [obs_i.ravel(), grid_i.ravel(), cell_ptr, cell_items]
    return np.concatenate([np.array(head, dtype=np.int64), floats.view(np.int64), *ints])


@njit(cache=True, inline="always", error_model="numpy")
def obstacle_arrays(obs_buf):
    """``(range_m, max_cand, obs)`` of an :func:`obstacle_buffer`, ``obs`` as views into it."""
    v = obs_buf[0]
    n_lay = obs_buf[1]
    n_ptr = obs_buf[2]
    n_items = obs_buf[3]
    o = OBS_HEADER
    floats = obs_buf[o : o + 1 + 5 * v + 3 * n_lay].view(np.float64)
    obs_f = floats[1 : 1 + 5 * v].reshape((v, 5))
    grid_f = floats[1 + 5 * v :].reshape((n_lay, 3))
    o += 1 + 5 * v + 3 * n_lay
    obs_i = obs_buf[o : o + OBS_I_COLS * v].reshape((v, OBS_I_COLS))
    o += OBS_I_COLS * v
    grid_i = obs_buf[o : o + 3 * n_lay].reshape((n_lay, 3))
    o += 3 * n_lay
    cell_ptr = obs_buf[o : o + n_ptr]
    cell_items = obs_buf[o + n_ptr : o + n_ptr + n_items]
    return floats[0], obs_buf[4], (obs_f, obs_i, grid_f, grid_i, cell_ptr, cell_items)


@njit(cache=True, inline="always", error_model="numpy")
def cell_range(time_horizon_obst, max_speed, max_radius):
    """The obstacle range the cell lists are built for, given the largest speed and radius of
    the agents: ``time_horizon_obst * max_speed + max_radius`` (the farthest an agent looks
    for obstacle edges), rounded up to a multiple of 0.5 m so that few ranges are built."""
    return np.ceil((time_horizon_obst * max_speed + max_radius) * 2.0) / 2.0


HEADER = 17
"""Length of the header of :func:`advance_packed`'s int buffer (see :class:`~heronav.crowd.
crowd.Crowd`, which builds the buffers)."""


@njit(cache=True, error_model="numpy")
def advance_packed(state, fbuf, ibuf, flags):
    """:func:`advance` with its arrays packed into one float and one int buffer.

    A Python call costs about 0.2 us per array argument, which matters when one env of a few
    agents is stepped per call. ``ibuf[:HEADER]`` holds the dimensions and the offsets:
    ``E, N, A0, A1, use_alpha`` (``alpha`` is ``(A0, A1, A1)``), then the offsets of
    ``agent_f, alpha, params_f, work_f`` in ``fbuf`` and ``nf``, then those of ``env_layout,
    nb_order, settings``, the offset and length of the :func:`obstacle_buffer`, and the
    offset of ``work_i`` in ``ibuf`` and ``ni``.
    """
    e = ibuf[0]
    n = ibuf[1]
    a0 = ibuf[2]
    a1 = ibuf[3]
    agent_f = fbuf[ibuf[5] : ibuf[5] + e * n * 3].reshape((e, n, 3))
    alpha = fbuf[ibuf[6] : ibuf[6] + a0 * a1 * a1].reshape((a0, a1, a1))
    params_f = fbuf[ibuf[7] : ibuf[7] + 5]
    work_f = fbuf[ibuf[8] : ibuf[8] + ibuf[9]]
    env_layout = ibuf[ibuf[10] : ibuf[10] + e]
    m = max(n - 1, 0)
    nb_order = ibuf[ibuf[11] : ibuf[11] + e * n * m].reshape((e, n, m))
    settings = ibuf[ibuf[12] : ibuf[12] + 4]
    obs = obstacle_arrays(ibuf[ibuf[13] : ibuf[13] + ibuf[14]])[2]
    work_i = ibuf[ibuf[15] : ibuf[15] + ibuf[16]]
    advance(
        state,
        agent_f,
        flags,
        alpha,
        ibuf[4] != 0,
        env_layout,
        obs,
        params_f,
        settings,
        nb_order,
        work_f,
        work_i,
    )
