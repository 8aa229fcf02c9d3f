"""Contact guard: shorten the step of agents whose move would make bodies interpenetrate.

ORCA guarantees collision-free motion only while each agent's linear program is feasible. In
dense jams RVO2's fallback (LP3) minimises the largest violation of the agent constraints and
agents overlap, by up to about 6 cm for 20 agents crossing a 4 m circle, identically in RVO2
(``docs/decisions.md``). HERO-Sim's pedestrians are bodies, so :func:`heronav.crowd.step`
follows ORCA with this guard: a pair that would end the step closer than the sum of radii minus
``slack``, and closer than it started, has both steps halved, and likewise an agent moving
into an obstacle edge; after a few halvings the offenders stop. Agents at rest never create an
overlap, so no new overlap survives the guard. It changes nothing where ORCA is feasible.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from heronav.crowd._vec import dist_sq_point_segment


@njit(cache=True, error_model="numpy")
def _edge_clearance(x, y, lay, obs):
    """Distance from ``(x, y)`` to the nearest edge listed in its cell of layout ``lay`` of the
    obstacle arrays ``obs`` (inf if none)."""
    obs_f, obs_i, grid_f, grid_i, cell_ptr, cell_items = obs
    ncols = grid_i[lay, 0]
    if ncols == 0:
        return math.inf
    col = int(math.floor((x - grid_f[lay, 0]) / grid_f[lay, 2]))
    row = int(math.floor((y - grid_f[lay, 1]) / grid_f[lay, 2]))
    if not (0 <= col < ncols and 0 <= row < grid_i[lay, 1]):
        return math.inf
    k = grid_i[lay, 2] + row * ncols + col
    best = math.inf
    for it in range(cell_ptr[k], cell_ptr[k + 1]):
        e = cell_items[it]
        b = obs_i[e, 0]
        d = dist_sq_point_segment(obs_f[e, 0], obs_f[e, 1], obs_f[b, 0], obs_f[b, 1], x, y)
        best = min(best, d)
    return math.sqrt(best)


@njit(cache=True, error_model="numpy")
def guard_env(
    e,
    pos,
    vel,
    agent_f,
    flags,
    params_f,
    lay,
    obs,
    halvings,
):
    """Scale the new velocities ``vel[e]`` in place so that no new contact arises (module doc).

    ``agent_f[e, i, 0]`` is the radius, ``params_f[3]`` the time step, ``params_f[4]`` the slack;
    ``obs = (obs_f, obs_i, grid_f, grid_i, cell_ptr, cell_items)`` are the obstacle arrays
    (:class:`~heronav.crowd.orca.PackedObstacles`), ``lay`` the env's layout in them.
    Returns the number of agents whose step was shortened.
    """
    n = pos.shape[1]
    dt = params_f[3]
    slack = params_f[4]
    scale = np.ones(n)
    for it in range(halvings + n + 1):
        final = it >= halvings  # past the halvings, offenders stop outright
        changed = False
        for i in range(n):
            if not flags[e, i, 0] or scale[i] == 0.0:
                continue
            xi = pos[e, i, 0] + scale[i] * vel[e, i, 0] * dt
            yi = pos[e, i, 1] + scale[i] * vel[e, i, 1] * dt
            clear = _edge_clearance(xi, yi, lay, obs)
            if clear < agent_f[e, i, 0] - slack:
                now = _edge_clearance(pos[e, i, 0], pos[e, i, 1], lay, obs)
                if clear < now:
                    scale[i] = 0.0 if final else 0.5 * scale[i]
                    changed = True
        for i in range(n):
            if not flags[e, i, 0] or not flags[e, i, 1]:
                continue
            for j in range(i + 1, n):
                if not flags[e, j, 0] or not flags[e, j, 1]:
                    continue
                if scale[i] == 0.0 and scale[j] == 0.0:
                    continue
                dx = (pos[e, j, 0] + scale[j] * vel[e, j, 0] * dt) - (
                    pos[e, i, 0] + scale[i] * vel[e, i, 0] * dt
                )
                dy = (pos[e, j, 1] + scale[j] * vel[e, j, 1] * dt) - (
                    pos[e, i, 1] + scale[i] * vel[e, i, 1] * dt
                )
                need = agent_f[e, i, 0] + agent_f[e, j, 0] - slack
                d_new = dx * dx + dy * dy
                if d_new >= need * need:
                    continue
                cx = pos[e, j, 0] - pos[e, i, 0]
                cy = pos[e, j, 1] - pos[e, i, 1]
                if d_new >= cx * cx + cy * cy:
                    continue  # already overlapping but separating: let them
                if final:
                    scale[i] = 0.0
                    scale[j] = 0.0
                else:
                    scale[i] *= 0.5
                    scale[j] *= 0.5
                changed = True
        if not changed:
            break
    shortened = 0
    for i in range(n):
        if scale[i] < 1.0:
            shortened += 1
            vel[e, i, 0] *= scale[i]
            vel[e, i, 1] *= scale[i]
    return shortened


@njit(cache=True, error_model="numpy")
def guard_contacts(pos, vel, agent_f, flags, params_f, env_layout, obs, halvings):
    """:func:`guard_env` for every env (env ``e`` in layout ``env_layout[e]`` of ``obs``);
    returns the number of shortened steps."""
    total = 0
    for e in range(pos.shape[0]):
        total += guard_env(e, pos, vel, agent_f, flags, params_f, env_layout[e], obs, halvings)
    return total
