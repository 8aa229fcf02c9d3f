"""The batched ORCA step: one compiled call computes new velocities for ``E`` envs.

Per agent (RVO2 ``computeNeighbors`` + ``computeNewVelocity``, ``notes/orca.md`` section 3):
obstacle neighbours from the agent's grid cell, sorted by distance with ties in BSP-traversal
order; the ``max_neighbors`` nearest agents within ``neighbor_dist``; obstacle lines, then agent
lines; LP2, and LP3 where LP2 fails. The step is synchronous: every agent sees the pre-step state.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from heronav.crowd._vec import dist_sq_point_segment, left_of
from heronav.crowd.halfplanes import agent_line, obstacle_lines
from heronav.crowd.linear_program import lp2, lp3

TIE_EPS = 1e-9
"""Relative difference below which two obstacle distances are a tie (broken in tree order).

Two edges meeting at the vertex nearest to the agent are equidistant; computed through the
endpoint or the projection branch, their float64 distances may differ in the last bits."""


@njit(cache=True)
def _tree_before(e1, e2, px, py, point, nxt, tree_left, tree_right, tree_parent, tree_depth):
    """True if RVO2's obstacle-tree query at ``(px, py)`` visits edge ``e1`` before ``e2``.

    The query visits the child on the agent's side of a node's line, then the node, then the
    other child; so the order of two edges is decided at their lowest common ancestor.
    """
    a = e1
    b = e2
    ca = -1
    cb = -1
    while tree_depth[a] > tree_depth[b]:
        ca = a
        a = tree_parent[a]
    while tree_depth[b] > tree_depth[a]:
        cb = b
        b = tree_parent[b]
    while a != b:
        ca = a
        a = tree_parent[a]
        cb = b
        b = tree_parent[b]
    n2 = nxt[a]
    side = left_of(point[a, 0], point[a, 1], point[n2, 0], point[n2, 1], px, py)
    near = tree_left[a] if side >= 0.0 else tree_right[a]
    if ca == -1:  # e1 is the ancestor: it comes after e2 only if e2 is in the near subtree
        return cb != near
    if cb == -1:  # e2 is the ancestor
        return ca == near
    return ca == near


@njit(cache=True)
def orca_batch(
    pos,
    vel,
    pref,
    radii,
    vmax,
    active,
    visible,
    alpha,
    use_alpha,
    env_layout,
    point,
    nxt,
    prv,
    udir,
    convex,
    tree_left,
    tree_right,
    tree_parent,
    tree_depth,
    g_origin,
    g_cell,
    g_ncols,
    g_nrows,
    g_ptr_off,
    g_ptr,
    g_items,
    max_cand,
    neighbor_dist,
    max_neighbors,
    tau,
    tau_o,
    dt,
    out,
):
    """New velocities ``out[e, i]`` for every active agent (inactive agents get zero).

    Obstacle arrays hold every layout of the batch, concatenated (global vertex ids); layout
    ``env_layout[e]`` has its grid given by ``g_*`` (CSR ``g_ptr[g_ptr_off[l]:]`` into
    ``g_items``). ``alpha[e, i, j]`` is agent i's share toward j when ``use_alpha``, else 0.5.
    """
    n_env, n_agents = pos.shape[0], pos.shape[1]
    cap = max_cand + max_neighbors + 1
    qx = np.empty(cap)
    qy = np.empty(cap)
    dx = np.empty(cap)
    dy = np.empty(cap)
    pqx = np.empty(cap)
    pqy = np.empty(cap)
    pdx = np.empty(cap)
    pdy = np.empty(cap)
    ob_id = np.empty(max_cand + 1, dtype=np.int64)
    ob_d = np.empty(max_cand + 1)
    ag_id = np.empty(max_neighbors + 1, dtype=np.int64)
    ag_d = np.empty(max_neighbors + 1)
    nd_sq = neighbor_dist * neighbor_dist
    for e in range(n_env):
        lay = env_layout[e]
        ncols = g_ncols[lay]
        nrows = g_nrows[lay]
        cell = g_cell[lay]
        ox = g_origin[lay, 0]
        oy = g_origin[lay, 1]
        poff = g_ptr_off[lay]
        for i in range(n_agents):
            if not active[e, i]:
                out[e, i, 0] = 0.0
                out[e, i, 1] = 0.0
                continue
            px = pos[e, i, 0]
            py = pos[e, i, 1]
            vx = vel[e, i, 0]
            vy = vel[e, i, 1]
            r = radii[e, i]
            # -- obstacle neighbours
            n_ob = 0
            if ncols > 0:
                col = int(np.floor((px - ox) / cell))
                row = int(np.floor((py - oy) / cell))
                if 0 <= col < ncols and 0 <= row < nrows:
                    rng = tau_o * vmax[e, i] + r
                    rng_sq = rng * rng
                    k = poff + row * ncols + col
                    for it in range(g_ptr[k], g_ptr[k + 1]):
                        ed = g_items[it]
                        b = nxt[ed]
                        ax_ = point[ed, 0]
                        ay_ = point[ed, 1]
                        bx_ = point[b, 0]
                        by_ = point[b, 1]
                        if left_of(ax_, ay_, bx_, by_, px, py) >= 0.0:
                            continue
                        d = dist_sq_point_segment(ax_, ay_, bx_, by_, px, py)
                        if d >= rng_sq:
                            continue
                        m = n_ob
                        while m > 0 and (
                            d < ob_d[m - 1] - TIE_EPS * ob_d[m - 1]
                            or (
                                d <= ob_d[m - 1] + TIE_EPS * ob_d[m - 1]
                                and _tree_before(
                                    ed,
                                    ob_id[m - 1],
                                    px,
                                    py,
                                    point,
                                    nxt,
                                    tree_left,
                                    tree_right,
                                    tree_parent,
                                    tree_depth,
                                )
                            )
                        ):
                            ob_d[m] = ob_d[m - 1]
                            ob_id[m] = ob_id[m - 1]
                            m -= 1
                        ob_d[m] = d
                        ob_id[m] = ed
                        n_ob += 1
            # -- agent neighbours: the max_neighbors nearest, strictly within neighbor_dist
            n_ag = 0
            range_sq = nd_sq
            if max_neighbors > 0:
                for j in range(n_agents):
                    if j == i or not active[e, j] or not visible[e, j]:
                        continue
                    ddx_ = pos[e, j, 0] - px
                    ddy_ = pos[e, j, 1] - py
                    d = ddx_ * ddx_ + ddy_ * ddy_
                    if d < range_sq:
                        if n_ag < max_neighbors:
                            n_ag += 1
                        m = n_ag - 1
                        while m != 0 and d < ag_d[m - 1]:
                            ag_d[m] = ag_d[m - 1]
                            ag_id[m] = ag_id[m - 1]
                            m -= 1
                        ag_d[m] = d
                        ag_id[m] = j
                        if n_ag == max_neighbors:
                            range_sq = ag_d[n_ag - 1]
            # -- half-planes
            n_lines = obstacle_lines(
                px, py, vx, vy, r, tau_o, ob_id, n_ob, point, nxt, prv, udir, convex, qx, qy, dx, dy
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
                    radii[e, j],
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
            vm = vmax[e, i]
            fail, rx, ry = lp2(qx, qy, dx, dy, n_lines, vm, pref[e, i, 0], pref[e, i, 1], False)
            if fail < n_lines:
                rx, ry = lp3(
                    qx, qy, dx, dy, n_lines, num_obst, fail, vm, rx, ry, pqx, pqy, pdx, pdy
                )
            out[e, i, 0] = rx
            out[e, i, 1] = ry
