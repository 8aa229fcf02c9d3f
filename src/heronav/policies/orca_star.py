"""Classical baselines: ORCA* (paper section 6.1, Table 1-2) and geodesic waypoints + ORCA.

Both run the crowd core's ORCA for the robot among the pedestrians and the layout's obstacle
constraints, with the pedestrians' current (ground-truth) positions and velocities, as CrowdNav's
ORCA robot does. Pedestrians ignore the robot (it is invisible to them), so by default the robot
takes full responsibility (``alpha = 1``) for avoiding them; ``responsibility=0.5`` is CrowdNav's
ORCA robot, which wrongly assumes they reciprocate.

Both read the whole layout (ORCA's obstacle constraints from every polygon in range, the planner's
path on the whole grid): their information set is ``k`` (DESIGN.md "Benchmark protocol (v2)").
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from heronav.crowd import orca_velocities
from heronav.layouts import UnreachableError, geodesic_path
from heronav.sim import Simulator, WorldState


def _pref(target: np.ndarray, pos: np.ndarray, speed: float, push: np.ndarray) -> np.ndarray:
    d = target - pos
    dist = np.linalg.norm(d, axis=-1, keepdims=True)
    scale = np.where(dist > speed, speed / np.maximum(dist, 1e-12), 1.0)
    # Toward an intermediate waypoint keep full speed (do not slow down at corners).
    scale = np.where(push[:, None], speed / np.maximum(dist, 1e-12), scale)
    return d * scale


PLANNER_HORIZON_OBST_S = 0.5
"""The planner's obstacle horizon (s), chosen on validation episodes (docs/env.md "An honest
planner")."""


class OrcaStar:
    """ORCA* : the robot runs ORCA with the obstacle constraints straight toward its goal.

    Args:
        responsibility: the robot's share of each pair's avoidance (1.0: full, ORCA*; 0.5:
            classic reciprocal ORCA as CrowdNav's robot).
        safety_m: extra radius for every agent in the robot's solve (CrowdNav's
            ``safety_space``).
        visible_only: consider only the pedestrians inside the observation window.
        time_horizon_obst: the robot's obstacle horizon (s) in its own solve; None: the
            pedestrians' (``EnvConfig.crowd``'s ORCA parameters, CrowdNav's 5 s).
    """

    name = "orca"
    information = "k"
    """The information set: the whole layout (its obstacle polygons) and the pedestrians'
    true velocities."""

    @property
    def display_name(self) -> str:
        """``ORCA*-k`` (``ORCA-k`` for a responsibility other than 1, CrowdNav's robot)."""
        return "ORCA*-k" if self.responsibility == 1.0 else "ORCA-k"

    def __init__(
        self,
        *,
        responsibility: float = 1.0,
        safety_m: float = 0.0,
        visible_only: bool = False,
        time_horizon_obst: float | None = None,
    ) -> None:
        if not 0.0 <= responsibility <= 1.0:
            raise ValueError(f"responsibility: {responsibility} outside [0, 1]")
        self.responsibility = float(responsibility)
        self.safety_m = float(safety_m)
        self.visible_only = bool(visible_only)
        if time_horizon_obst is not None and not 0 < time_horizon_obst < math.inf:
            raise ValueError(
                f"time_horizon_obst: {time_horizon_obst} must be a finite number > 0 (s) or None"
            )
        self.time_horizon_obst = None if time_horizon_obst is None else float(time_horizon_obst)

    def targets(self, sim: Simulator, state: WorldState) -> tuple[np.ndarray, np.ndarray]:
        """Steering targets ``(E, 2)`` and whether each is an intermediate waypoint."""
        return state.robot_goal, np.zeros(state.n_env, dtype=bool)

    def velocities(self, sim: Simulator, state: WorldState) -> np.ndarray:
        """New robot velocities ``(E, 2)`` (world frame, m/s)."""
        cfg = sim.cfg
        ne, n = state.n_env, state.n_max
        target, inter = self.targets(sim, state)
        pos = np.concatenate([state.robot_pos[:, None], state.ped_pos], axis=1)
        vel = np.concatenate([state.robot_vel[:, None], state.ped_vel], axis=1)
        pref = np.zeros_like(pos)
        pref[:, 0] = _pref(target, state.robot_pos, cfg.robot.v_pref, inter)
        radii = np.empty((ne, n + 1))
        radii[:, 0] = cfg.robot.radius_m
        radii[:, 1:] = cfg.crowd.radius_m
        radii += cfg.crowd.orca_safety_m + self.safety_m
        vmax = np.full((ne, n + 1), cfg.crowd.v_pref)
        vmax[:, 0] = cfg.robot.v_pref
        active = np.ones((ne, n + 1), dtype=bool)
        peds = state.ped_active.copy()
        if self.visible_only:
            half = cfg.observation.window_m / 2
            d = np.abs(state.ped_pos - state.robot_pos[:, None])
            peds &= (d[..., 0] <= half) & (d[..., 1] <= half)
        active[:, 1:] = peds
        params = sim.orca_params
        if self.time_horizon_obst is not None:
            params = replace(params, time_horizon_obst=self.time_horizon_obst)
        resp = None
        if self.responsibility != 0.5:
            resp = np.full((ne, n + 1, n + 1), 0.5)
            resp[:, 0, :] = self.responsibility
        out = orca_velocities(
            pos,
            vel,
            pref,
            radii,
            vmax,
            sim.obstacles_for(state),
            params,
            resp,
            active=active,
        )
        return out[:, 0]

    def actions(self, sim: Simulator, state: WorldState) -> np.ndarray:
        """Continuous env actions ``(E, 2)`` in ``[-1, 1]`` (holonomic: velocity / v_p;
        unicycle: speed and rotation toward the ORCA velocity)."""
        v = self.velocities(sim, state)
        r = sim.cfg.robot
        if r.kinematics == "holonomic":
            return np.clip(v / r.v_pref, -1.0, 1.0)
        speed = np.linalg.norm(v, axis=1)
        dth = np.arctan2(v[:, 1], v[:, 0]) - state.robot_theta
        dth = np.mod(dth + np.pi, 2 * np.pi) - np.pi
        a = np.empty((state.n_env, 2))
        a[:, 0] = np.clip(2 * speed / r.v_pref - 1.0, -1.0, 1.0)
        a[:, 1] = np.clip(dth / r.rotation_max_rad, -1.0, 1.0)
        return a


class GeodesicOrca(OrcaStar):
    """Geodesic waypoints + ORCA: the honest classical planner.

    At each episode start the robot plans a shortest path on the layout's grid inflated by its
    radius plus ``margin_m`` (``heronav.layouts.geodesic_path``) and steers by ORCA (full
    responsibility, obstacle constraints) toward the next waypoint, passing it within
    ``reach_m``. Its obstacle horizon is :data:`PLANNER_HORIZON_OBST_S` (``None``: the
    pedestrians' 5 s, as ORCA*): with 5 s ORCA lets the robot approach a wall ahead at only
    about (distance - radius) / 5 s, and in empty flats the planner timed out in 0.30 of the
    episodes (docs/env.md "An honest planner"). In open space it is :class:`OrcaStar`.
    """

    name = "planner"
    information = "k"
    """The information set: the whole layout (the path is planned on its grid)."""

    @property
    def display_name(self) -> str:
        """``planner-k``."""
        return "planner-k"

    def __init__(
        self,
        *,
        margin_m: float = 0.05,
        reach_m: float = 0.4,
        time_horizon_obst: float | None = PLANNER_HORIZON_OBST_S,
        **kw,
    ) -> None:
        super().__init__(time_horizon_obst=time_horizon_obst, **kw)
        self.margin_m = float(margin_m)
        self.reach_m = float(reach_m)
        self._paths: dict[int, tuple[tuple, np.ndarray]] = {}
        self._index: dict[int, int] = {}

    def _path(self, sim: Simulator, state: WorldState, e: int) -> np.ndarray:
        key = (int(state.layout[e]), *np.round(state.robot_goal[e], 6))
        cached = self._paths.get(e)
        if cached is None or cached[0] != key or state.t[e] == 0:
            start, goal = state.robot_pos[e], state.robot_goal[e]
            path = goal[None].copy()
            if state.layout[e] >= 0:
                try:
                    lay = sim.layout(int(state.layout[e]))
                    path = geodesic_path(lay, start, goal, sim.cfg.robot.radius_m + self.margin_m)
                    path = path[1:]
                except UnreachableError:
                    pass
            self._paths[e] = (key, path)
            self._index[e] = 0
        return self._paths[e][1]

    def targets(self, sim: Simulator, state: WorldState) -> tuple[np.ndarray, np.ndarray]:
        tg = np.empty((state.n_env, 2))
        inter = np.zeros(state.n_env, dtype=bool)
        for e in range(state.n_env):  # per env, not per agent: a few waypoints each
            path = self._path(sim, state, e)
            i = self._index[e]
            while i < len(path) - 1 and np.linalg.norm(path[i] - state.robot_pos[e]) < self.reach_m:
                i += 1
            self._index[e] = i
            tg[e] = path[i]
            inter[e] = i < len(path) - 1
        return tg, inter


def make_policy(name: str, **kw) -> OrcaStar:
    """``"orca"`` (ORCA*) or ``"planner"`` (geodesic waypoints + ORCA)."""
    if name == "orca":
        return OrcaStar(**kw)
    if name == "planner":
        return GeodesicOrca(**kw)
    raise ValueError(f"policy: {name!r} is not one of ['orca', 'planner']")
