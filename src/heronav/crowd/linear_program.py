"""ORCA's 2-D linear programs with the 3-D fallback (RVO2 ``linearProgram1/2/3``).

A half-plane ("ORCA line") is a point ``q`` and a unit direction ``d``; a velocity ``x`` satisfies
it iff ``det(d, q - x) <= 0`` (``x`` on or left of the directed line). Lines are passed as four
flat arrays ``qx, qy, dx, dy`` and a count. ``notes/orca.md`` section 3.7 describes the programs.
"""

from __future__ import annotations

import math

from numba import njit

from heronav.crowd._vec import det

RVO_EPSILON = 1e-5


@njit(cache=True, inline="always", error_model="numpy")
def lp2(qx, qy, dx, dy, n, radius, optx, opty, direction_opt):
    """Incremental LP over lines ``0..n-1``.

    Returns ``(fail, x, y)``: ``fail == n`` on success, else the index of the first line that
    could not be satisfied, with ``(x, y)`` the point reached before it.

    A violated line ``i`` is handled by RVO2's ``linearProgram1``, written out in the loop:
    optimise on line ``i`` subject to lines ``0..i-1`` and the speed disc. No early
    ``return`` in the loops (flags skip the rest) and no inlined call there: with them (RVO2's
    form), numba kept the reference counting of the line arrays in the kernel, 8 NRT calls per
    agent (``docs/decisions.md``, "Compiled kernel").
    """
    if direction_opt:
        rx = optx * radius
        ry = opty * radius
    elif optx * optx + opty * opty > radius * radius:
        inv = 1.0 / math.sqrt(optx * optx + opty * opty)
        rx = optx * inv * radius
        ry = opty * inv * radius
    else:
        rx = optx
        ry = opty
    fail = n
    for line_no in range(n):
        if fail == n and det(dx[line_no], dy[line_no], qx[line_no] - rx, qy[line_no] - ry) > 0.0:
            # linearProgram1 on line_no
            qlx = qx[line_no]
            qly = qy[line_no]
            dlx = dx[line_no]
            dly = dy[line_no]
            dot = qlx * dlx + qly * dly
            disc = dot * dot + radius * radius - (qlx * qlx + qly * qly)
            ok = disc >= 0.0
            sq = math.sqrt(disc) if ok else 0.0
            t_left = -dot - sq
            t_right = -dot + sq
            for i in range(line_no):
                if ok:
                    den = det(dlx, dly, dx[i], dy[i])
                    num = det(dx[i], dy[i], qlx - qx[i], qly - qy[i])
                    if abs(den) <= RVO_EPSILON:
                        if num < 0.0:
                            ok = False
                    else:
                        t = num / den
                        if den >= 0.0:
                            t_right = min(t_right, t)
                        else:
                            t_left = max(t_left, t)
                        if t_left > t_right:
                            ok = False
            if ok:
                if direction_opt:
                    t = t_right if optx * dlx + opty * dly > 0.0 else t_left
                else:
                    t = dlx * (optx - qlx) + dly * (opty - qly)
                    if t < t_left:
                        t = t_left
                    elif t > t_right:
                        t = t_right
                rx = qlx + t * dlx
                ry = qly + t * dly
            else:
                fail = line_no
    return fail, rx, ry


@njit(cache=True, inline="always", error_model="numpy")
def lp3(qx, qy, dx, dy, n, num_obst, begin, radius, rx, ry, pqx, pqy, pdx, pdy):
    """Fallback when LP2 fails at line ``begin``: minimise the largest violation of the agent
    lines, the ``num_obst`` obstacle lines staying hard. ``pq*``/``pd*`` are scratch arrays."""
    distance = 0.0
    for i in range(begin, n):
        if det(dx[i], dy[i], qx[i] - rx, qy[i] - ry) > distance:
            m = 0
            for j in range(num_obst):
                pqx[m] = qx[j]
                pqy[m] = qy[j]
                pdx[m] = dx[j]
                pdy[m] = dy[j]
                m += 1
            for j in range(num_obst, i):
                determinant = det(dx[i], dy[i], dx[j], dy[j])
                parallel = abs(determinant) <= RVO_EPSILON
                if not parallel or dx[i] * dx[j] + dy[i] * dy[j] <= 0.0:
                    if parallel:
                        px = 0.5 * (qx[i] + qx[j])
                        py = 0.5 * (qy[i] + qy[j])
                    else:
                        s = det(dx[j], dy[j], qx[i] - qx[j], qy[i] - qy[j]) / determinant
                        px = qx[i] + s * dx[i]
                        py = qy[i] + s * dy[i]
                    ddx = dx[j] - dx[i]
                    ddy = dy[j] - dy[i]
                    inv = 1.0 / math.sqrt(ddx * ddx + ddy * ddy)
                    pqx[m] = px
                    pqy[m] = py
                    pdx[m] = ddx * inv
                    pdy[m] = ddy * inv
                    m += 1
            fail, nx, ny = lp2(pqx, pqy, pdx, pdy, m, radius, -dy[i], dx[i], True)
            if fail >= m:
                rx = nx
                ry = ny
            distance = det(dx[i], dy[i], qx[i] - rx, qy[i] - ry)
    return rx, ry
