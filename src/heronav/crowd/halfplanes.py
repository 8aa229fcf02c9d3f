"""ORCA half-planes: obstacle lines (full responsibility) and agent lines (the Nash split).

Follows RVO2's ``Agent::computeNewVelocity`` branch for branch (``notes/orca.md`` sections 3.5
and 3.6). The only responsibility is the factor on ``u`` in :func:`agent_line`: RVO2 uses 0.5;
HERO-Sim uses ``alpha(i, j)`` with ``alpha(i, j) + alpha(j, i) = 1`` (paper section 4.3, Eq. 3-4).
"""

from __future__ import annotations

import math

from numba import njit

from heronav.crowd._vec import det

RVO_EPSILON = 1e-5


@njit(cache=True, inline="always", error_model="numpy")
def _left_tangent(rx, ry, dist_sq, radius):
    """Unit direction of the left tangent from the origin to the circle of ``radius`` at
    ``(rx, ry)`` (``dist_sq = rx^2 + ry^2 > radius^2``): a leg of the velocity obstacle."""
    leg = math.sqrt(dist_sq - radius * radius)
    return (rx * leg - ry * radius) / dist_sq, (rx * radius + ry * leg) / dist_sq


@njit(cache=True, inline="always", error_model="numpy")
def _right_tangent(rx, ry, dist_sq, radius):
    """Unit direction of the right tangent (see :func:`_left_tangent`)."""
    leg = math.sqrt(dist_sq - radius * radius)
    return (rx * leg + ry * radius) / dist_sq, (-rx * radius + ry * leg) / dist_sq


@njit(cache=True, inline="always", error_model="numpy")
def _cutoff_circle_line(vx, vy, cx, cy, r_scaled):
    """The line projecting ``v`` on the cut-off circle of centre ``c`` and radius ``r_scaled``,
    ``(ok, qx, qy, dx, dy)``; ``ok`` is False when ``v`` is the centre (no direction: RVO2
    gives NaN). Scalars only: an inlined helper taking the line arrays costs NRT reference
    counting of each array at every call (measured)."""
    wx = vx - cx
    wy = vy - cy
    wl = math.sqrt(wx * wx + wy * wy)
    if wl == 0.0:
        return False, 0.0, 0.0, 0.0, 0.0
    wx /= wl
    wy /= wl
    return True, cx + r_scaled * wx, cy + r_scaled * wy, wy, -wx


@njit(cache=True, inline="always", error_model="numpy")
def obstacle_lines(px, py, vx, vy, radius, tau_o, neigh, n_neigh, obs_f, obs_i, qx, qy, dx, dy):
    """Append the obstacle half-planes of one agent to ``q*``/``d*``; returns the line count.

    ``neigh[:n_neigh]`` are the agent's obstacle neighbours (edge start vertices) sorted by
    distance. ``obs_f[v] = (x, y, ux, uy)`` (vertex and unit edge direction) and
    ``obs_i[v] = (next, prev, convex, ...)`` (:class:`heronav.crowd.orca.PackedObstacles`).
    ``t = 0.5`` for an obstacle seen end-on is RVO2's placeholder, not a responsibility: static
    obstacles are entirely the agent's to avoid.
    """
    inv = 1.0 / tau_o
    rsq = radius * radius
    n = 0
    for k in range(n_neigh):
        o1 = neigh[k]
        o2 = obs_i[o1, 0]
        r1x = obs_f[o1, 0] - px
        r1y = obs_f[o1, 1] - py
        r2x = obs_f[o2, 0] - px
        r2y = obs_f[o2, 1] - py
        # already covered by an earlier obstacle line?
        covered = False
        for j in range(n):
            if (
                det(inv * r1x - qx[j], inv * r1y - qy[j], dx[j], dy[j]) - inv * radius
                >= -RVO_EPSILON
                and det(inv * r2x - qx[j], inv * r2y - qy[j], dx[j], dy[j]) - inv * radius
                >= -RVO_EPSILON
            ):
                covered = True
                break
        if covered:
            continue
        dist_sq1 = r1x * r1x + r1y * r1y
        dist_sq2 = r2x * r2x + r2y * r2y
        ovx = obs_f[o2, 0] - obs_f[o1, 0]
        ovy = obs_f[o2, 1] - obs_f[o1, 1]
        s = (-r1x * ovx - r1y * ovy) / (ovx * ovx + ovy * ovy)
        lx = -r1x - s * ovx
        ly = -r1y - s * ovy
        dist_sq_line = lx * lx + ly * ly
        # collisions
        if s < 0.0 and dist_sq1 <= rsq:
            if obs_i[o1, 2] != 0:
                inv_l = 1.0 / math.sqrt(dist_sq1)
                qx[n] = 0.0
                qy[n] = 0.0
                dx[n] = -r1y * inv_l
                dy[n] = r1x * inv_l
                n += 1
            continue
        elif s > 1.0 and dist_sq2 <= rsq:
            if obs_i[o2, 2] != 0 and det(r2x, r2y, obs_f[o2, 2], obs_f[o2, 3]) >= 0.0:
                inv_l = 1.0 / math.sqrt(dist_sq2)
                qx[n] = 0.0
                qy[n] = 0.0
                dx[n] = -r2y * inv_l
                dy[n] = r2x * inv_l
                n += 1
            continue
        elif s >= 0.0 and s <= 1.0 and dist_sq_line <= rsq:
            qx[n] = 0.0
            qy[n] = 0.0
            dx[n] = -obs_f[o1, 2]
            dy[n] = -obs_f[o1, 3]
            n += 1
            continue
        # no collision: legs of the velocity obstacle
        if s < 0.0 and dist_sq_line <= rsq:
            # seen obliquely from the left: collapses to the vertex o1
            if obs_i[o1, 2] == 0:
                continue
            o2 = o1
            llx, lly = _left_tangent(r1x, r1y, dist_sq1, radius)
            rlx, rly = _right_tangent(r1x, r1y, dist_sq1, radius)
        elif s > 1.0 and dist_sq_line <= rsq:
            # seen obliquely from the right: collapses to the vertex o2
            if obs_i[o2, 2] == 0:
                continue
            o1 = o2
            llx, lly = _left_tangent(r2x, r2y, dist_sq2, radius)
            rlx, rly = _right_tangent(r2x, r2y, dist_sq2, radius)
        else:
            if obs_i[o1, 2] != 0:
                llx, lly = _left_tangent(r1x, r1y, dist_sq1, radius)
            else:
                llx = -obs_f[o1, 2]
                lly = -obs_f[o1, 3]
            if obs_i[o2, 2] != 0:
                rlx, rly = _right_tangent(r2x, r2y, dist_sq2, radius)
            else:
                rlx = obs_f[o1, 2]
                rly = obs_f[o1, 3]
        # legs pointing into a neighbouring edge are "foreign"
        left_nb = obs_i[o1, 1]
        left_foreign = False
        right_foreign = False
        if obs_i[o1, 2] != 0 and det(llx, lly, -obs_f[left_nb, 2], -obs_f[left_nb, 3]) >= 0.0:
            llx = -obs_f[left_nb, 2]
            lly = -obs_f[left_nb, 3]
            left_foreign = True
        if obs_i[o2, 2] != 0 and det(rlx, rly, obs_f[o2, 2], obs_f[o2, 3]) <= 0.0:
            rlx = obs_f[o2, 2]
            rly = obs_f[o2, 3]
            right_foreign = True
        # cut-off centres and where the current velocity projects
        clx = inv * (obs_f[o1, 0] - px)
        cly = inv * (obs_f[o1, 1] - py)
        crx = inv * (obs_f[o2, 0] - px)
        cry = inv * (obs_f[o2, 1] - py)
        cvx = crx - clx
        cvy = cry - cly
        same = o1 == o2
        if same:
            t = 0.5
        else:
            t = ((vx - clx) * cvx + (vy - cly) * cvy) / (cvx * cvx + cvy * cvy)
        t_left = (vx - clx) * llx + (vy - cly) * lly
        t_right = (vx - crx) * rlx + (vy - cry) * rly
        # the velocity projects on the left cut-off circle, else on the right one
        on_left = (t < 0.0 and t_left < 0.0) or (same and t_left < 0.0 and t_right < 0.0)
        if on_left or (t > 1.0 and t_right < 0.0):
            ccx, ccy = (clx, cly) if on_left else (crx, cry)
            ok, lqx, lqy, ldx, ldy = _cutoff_circle_line(vx, vy, ccx, ccy, radius * inv)
            if ok:
                qx[n] = lqx
                qy[n] = lqy
                dx[n] = ldx
                dy[n] = ldy
                n += 1
            continue
        inf = math.inf
        if t < 0.0 or t > 1.0 or same:
            d_cut = inf
        else:
            d_cut = (vx - (clx + t * cvx)) ** 2 + (vy - (cly + t * cvy)) ** 2
        if t_left < 0.0:
            d_left = inf
        else:
            d_left = (vx - (clx + t_left * llx)) ** 2 + (vy - (cly + t_left * lly)) ** 2
        if t_right < 0.0:
            d_right = inf
        else:
            d_right = (vx - (crx + t_right * rlx)) ** 2 + (vy - (cry + t_right * rly)) ** 2
        if d_cut <= d_left and d_cut <= d_right:
            ddx = -obs_f[o1, 2]
            ddy = -obs_f[o1, 3]
            dx[n] = ddx
            dy[n] = ddy
            qx[n] = clx + radius * inv * -ddy
            qy[n] = cly + radius * inv * ddx
            n += 1
        elif d_left <= d_right:
            if left_foreign:
                continue
            dx[n] = llx
            dy[n] = lly
            qx[n] = clx + radius * inv * -lly
            qy[n] = cly + radius * inv * llx
            n += 1
        else:
            if right_foreign:
                continue
            ddx = -rlx
            ddy = -rly
            dx[n] = ddx
            dy[n] = ddy
            qx[n] = crx + radius * inv * -ddy
            qy[n] = cry + radius * inv * ddx
            n += 1
    return n


@njit(cache=True, inline="always", error_model="numpy")
def agent_line(px, py, vx, vy, r, ox, oy, ovx, ovy, orad, tau, dt, alpha):
    """The half-plane of one agent toward one neighbour, ``(ok, qx, qy, dx, dy)``.

    ``u`` is the smallest change of relative velocity that avoids collision within ``tau`` (with
    ``dt`` in place of ``tau`` when the two already overlap); the line passes through
    ``v + alpha * u`` with normal along ``u``. RVO2: ``alpha = 0.5``. Nash split (Eq. 3-4):
    ``alpha = alpha(i, j)``, and ``alpha(i, j) + alpha(j, i) = 1`` gives ``dv_i + dv_j = u``.
    ``ok`` is False only for coincident agents with equal velocities (RVO2 divides by zero).
    """
    rpx = ox - px
    rpy = oy - py
    rvx = vx - ovx
    rvy = vy - ovy
    dist_sq = rpx * rpx + rpy * rpy
    cr = r + orad
    cr_sq = cr * cr
    if dist_sq > cr_sq:
        inv_tau = 1.0 / tau
        wx = rvx - inv_tau * rpx
        wy = rvy - inv_tau * rpy
        w_len_sq = wx * wx + wy * wy
        dot1 = wx * rpx + wy * rpy
        if dot1 < 0.0 and dot1 * dot1 > cr_sq * w_len_sq:
            # project on the cut-off circle
            w_len = math.sqrt(w_len_sq)
            uwx = wx / w_len
            uwy = wy / w_len
            ldx = uwy
            ldy = -uwx
            ux = (cr * inv_tau - w_len) * uwx
            uy = (cr * inv_tau - w_len) * uwy
        else:
            # project on a leg
            if det(rpx, rpy, wx, wy) > 0.0:
                ldx, ldy = _left_tangent(rpx, rpy, dist_sq, cr)
            else:
                ldx, ldy = _right_tangent(rpx, rpy, dist_sq, cr)
                ldx = -ldx
                ldy = -ldy
            dot2 = rvx * ldx + rvy * ldy
            ux = dot2 * ldx - rvx
            uy = dot2 * ldy - rvy
    else:
        # collision: separate within one time step
        inv_dt = 1.0 / dt
        wx = rvx - inv_dt * rpx
        wy = rvy - inv_dt * rpy
        w_len = math.sqrt(wx * wx + wy * wy)
        if w_len == 0.0:
            return False, 0.0, 0.0, 0.0, 0.0
        uwx = wx / w_len
        uwy = wy / w_len
        ldx = uwy
        ldy = -uwx
        ux = (cr * inv_dt - w_len) * uwx
        uy = (cr * inv_dt - w_len) * uwy
    return True, vx + alpha * ux, vy + alpha * uy, ldx, ldy
