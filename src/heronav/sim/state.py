"""World state of HERO-Sim: struct-of-arrays with a leading env axis ``E`` (DESIGN.md,
"Data model"). Pure data; :mod:`heronav.sim.world` transforms it.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

OUTCOME_RUNNING: int = 0
OUTCOME_SUCCESS: int = 1
OUTCOME_COLLISION_HUMAN: int = 2
OUTCOME_COLLISION_OBSTACLE: int = 3
OUTCOME_TIMEOUT: int = 4
OUTCOMES: tuple[str, ...] = (
    "running",
    "success",
    "collision_human",
    "collision_obstacle",
    "timeout",
)
"""Outcome names by code (the ``info["outcome"]`` int indexes this tuple)."""


@dataclass
class WorldState:
    """The state of ``E`` worlds (robot, crowd, layout). All arrays have the env axis first.

    Attributes:
        t: ``(E,)`` steps elapsed in the episode.
        layout: ``(E,)`` index into the simulator's layout pool, -1 for open space.
        robot_pos, robot_vel, robot_goal: ``(E, 2)``.
        robot_theta: ``(E,)`` heading (rad).
        ped_pos, ped_vel, ped_goal: ``(E, N, 2)`` positions, velocities, final goals.
        ped_active: ``(E, N)`` bool, the padded slots are False.
        ped_dwell: ``(E, N)`` seconds left to linger once at the goal.
        ped_wp: ``(E, N, K, 2)`` geodesic waypoints toward the goal (the goal last).
        ped_wp_n: ``(E, N)`` number of waypoints; ``ped_wp_i``: ``(E, N)`` the current one.
        ped_hist: ``(E, N, H + 1, 2)`` past positions, oldest first, current last.
        ped_speed: ``(E, N)`` each pedestrian's preferred and maximum speed (m/s).
    """

    t: np.ndarray
    layout: np.ndarray
    robot_pos: np.ndarray
    robot_vel: np.ndarray
    robot_goal: np.ndarray
    robot_theta: np.ndarray
    ped_pos: np.ndarray
    ped_vel: np.ndarray
    ped_goal: np.ndarray
    ped_active: np.ndarray
    ped_dwell: np.ndarray
    ped_wp: np.ndarray
    ped_wp_n: np.ndarray
    ped_wp_i: np.ndarray
    ped_hist: np.ndarray
    ped_speed: np.ndarray

    @classmethod
    def empty(cls, n_env: int, n_max: int, history: int = 8, n_wp: int = 8) -> WorldState:
        """All-zero state of ``n_env`` worlds with ``n_max`` pedestrian slots."""
        e, n = int(n_env), int(n_max)
        return cls(
            t=np.zeros(e, dtype=np.int64),
            layout=np.full(e, -1, dtype=np.int64),
            robot_pos=np.zeros((e, 2)),
            robot_vel=np.zeros((e, 2)),
            robot_goal=np.zeros((e, 2)),
            robot_theta=np.zeros(e),
            ped_pos=np.zeros((e, n, 2)),
            ped_vel=np.zeros((e, n, 2)),
            ped_goal=np.zeros((e, n, 2)),
            ped_active=np.zeros((e, n), dtype=bool),
            ped_dwell=np.zeros((e, n)),
            ped_wp=np.zeros((e, n, n_wp, 2)),
            ped_wp_n=np.ones((e, n), dtype=np.int64),
            ped_wp_i=np.zeros((e, n), dtype=np.int64),
            ped_hist=np.zeros((e, n, history + 1, 2)),
            ped_speed=np.zeros((e, n)),
        )

    @property
    def n_env(self) -> int:
        return int(self.t.shape[0])

    @property
    def n_max(self) -> int:
        return int(self.ped_pos.shape[1])

    def copy(self) -> WorldState:
        """A deep copy (the transition is pure on copies)."""
        return WorldState(
            **{f.name: getattr(self, f.name).copy() for f in dataclasses.fields(self)}
        )

    def take(self, idx: int) -> WorldState:
        """The single-env state ``idx`` (a copy with ``E = 1``)."""
        return WorldState(
            **{
                f.name: getattr(self, f.name)[idx : idx + 1].copy()
                for f in dataclasses.fields(self)
            }
        )

    def put(self, idx: int, other: WorldState) -> None:
        """Write the single-env state ``other`` into env ``idx`` (waypoint slots may grow)."""
        if other.ped_wp.shape[2] > self.ped_wp.shape[2]:
            self.grow_waypoints(other.ped_wp.shape[2])
        for f in dataclasses.fields(self):
            dst = getattr(self, f.name)
            src = getattr(other, f.name)[0]
            if f.name == "ped_wp":
                dst[idx] = 0.0
                dst[idx, :, : src.shape[1]] = src
            else:
                dst[idx] = src

    def grow_waypoints(self, k: int) -> None:
        """Enlarge the waypoint axis to at least ``k`` slots."""
        cur = self.ped_wp.shape[2]
        if k > cur:
            new = np.zeros(self.ped_wp.shape[:2] + (max(k, 2 * cur), 2))
            new[:, :, :cur] = self.ped_wp
            self.ped_wp = new

    def set_route(self, e: int, i: int, waypoints: np.ndarray, dwell_s: float) -> None:
        """Route pedestrian ``i`` of env ``e`` along ``waypoints`` ``(K, 2)`` (goal last)."""
        wp = np.asarray(waypoints, dtype=np.float64).reshape(-1, 2)
        self.grow_waypoints(len(wp))
        self.ped_wp[e, i, : len(wp)] = wp
        self.ped_wp_n[e, i] = len(wp)
        self.ped_wp_i[e, i] = 0
        self.ped_goal[e, i] = wp[-1]
        self.ped_dwell[e, i] = dwell_s

    def set_goals(self, e: int, goals: np.ndarray) -> None:
        """:meth:`set_route` of pedestrians ``0 .. K - 1`` of env ``e`` straight to ``goals``
        ``(K, 2)``, without a dwell, in one go."""
        k = len(goals)
        self.ped_wp[e, :k, 0] = goals
        self.ped_wp_n[e, :k] = 1
        self.ped_wp_i[e, :k] = 0
        self.ped_goal[e, :k] = goals
        self.ped_dwell[e, :k] = 0.0
