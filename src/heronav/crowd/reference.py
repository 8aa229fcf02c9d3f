"""RVO2 itself, through the PyPI wheel ``pyrvo`` (a test and benchmark reference only).

``pyrvo`` is pybind11 over ``snape/RVO2`` 2.0.3, in float32. Install with
``pip install --no-deps pyrvo==0.4.3``. A fresh simulator is built per call because pyrvo's
``clear_agents`` leaves dangling pointers in its k-d tree.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from heronav.crowd.params import OrcaParams


def have_pyrvo() -> bool:
    """Whether the ``pyrvo`` wheel is importable."""
    try:
        import pyrvo  # noqa: F401
    except ImportError:
        return False
    return True


def _pyrvo():
    try:
        import pyrvo
    except ImportError as exc:  # pragma: no cover - exercised only without the wheel
        raise ImportError(
            "the RVO2 reference needs pyrvo: pip install --no-deps pyrvo==0.4.3"
        ) from exc
    return pyrvo


def rvo2_simulator(
    positions: np.ndarray,
    velocities: np.ndarray,
    radii: np.ndarray,
    max_speeds: np.ndarray,
    polygons: Sequence[np.ndarray],
    params: OrcaParams,
):
    """A fresh ``pyrvo.RVOSimulator`` holding these agents and obstacles (processed)."""
    pyrvo = _pyrvo()
    sim = pyrvo.RVOSimulator()
    sim.set_time_step(params.time_step)
    for poly in polygons:
        sim.add_obstacle([(float(x), float(y)) for x, y in np.asarray(poly)])
    sim.process_obstacles()
    for p, v, r, s in zip(positions, velocities, radii, max_speeds, strict=True):
        sim.add_agent(
            (float(p[0]), float(p[1])),
            params.neighbor_dist,
            params.max_neighbors,
            params.time_horizon,
            params.time_horizon_obst,
            float(r),
            float(s),
            (float(v[0]), float(v[1])),
        )
    return sim


def rvo2_velocities(
    positions,
    velocities,
    pref_velocities,
    radii,
    max_speeds,
    polygons,
    params: OrcaParams,
    *,
    with_lines: bool = False,
):
    """RVO2's new velocities for one env (one ``doStep``), ``(N, 2)`` float64 of float32 values.

    With ``with_lines``, also each agent's ORCA lines as a ``(L_i, 4)`` array ``qx, qy, dx, dy``.
    """
    sim = rvo2_simulator(positions, velocities, radii, max_speeds, polygons, params)
    for i, pv in enumerate(pref_velocities):
        sim.set_agent_pref_velocity(i, (float(pv[0]), float(pv[1])))
    sim.do_step()
    n = len(positions)
    v_new = np.array([sim.get_agent_velocity(i).to_tuple() for i in range(n)]).reshape(n, 2)
    if not with_lines:
        return v_new
    lines = []
    for i in range(n):
        rows = [sim.get_agent_orca_line(i, k) for k in range(sim.get_agent_num_orca_lines(i))]
        lines.append(np.array([(q[0], q[1], d[0], d[1]) for d, q in rows]).reshape(-1, 4))
    return v_new, lines
