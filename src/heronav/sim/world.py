"""The HERO-Sim transition ``step(state, action) -> (state, events)``, batched over envs
(DESIGN.md "HERO-Sim", "Reward, outcome, metrics"; paper sections 3, 4).

A :class:`Simulator` holds what does not change within an episode (config, the layout pool, the
packed obstacles, the pedestrian personalities, the recordings of the ``dataset`` scenario); the
:class:`~heronav.sim.state.WorldState` holds everything that does. The env and the policies'
one-step lookahead use the same functions. In the ``dataset`` scenario the recorded tracks
(:mod:`heronav.sim.replay`) take the place of the ORCA crowd step; the robot's motion, the
swept collisions, the reward and the outcome are the same kernels.
"""

from __future__ import annotations

import copy
import hashlib
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from heronav.crowd import (
    Crowd,
    ObstacleBatch,
    ObstacleSet,
    OrcaParams,
    nash_responsibility,
    personalities,
)
from heronav.crowd.obstacles import CellLists
from heronav.crowd.orca import obstacle_range
from heronav.layouts import Layout, load_layout, splits
from heronav.sim.collision import pack_segments
from heronav.sim.config import EnvConfig
from heronav.sim.replay import Replay, replay_entries, replay_positions
from heronav.sim.scenarios import (
    crowdnav_humans,
    crowdnav_new_goal,
    layout_episode,
    layout_pedestrian_goal,
)
from heronav.sim.state import WorldState
from heronav.sim.transition import (
    B_COL_H,
    B_COL_O,
    B_GOAL,
    B_TERM,
    B_TRUNC,
    F_D_GOAL,
    F_D_MIN,
    F_D_OBST,
    F_PATH,
    F_REWARD,
    F_T_HIT,
    I_HIT,
    I_OUTCOME,
    P_NEW_GOALS,
    after_crowd,
    before_crowd,
    kernel_params,
)


@dataclass
class Events:
    """What happened in one step, per env (all ``(E,)`` arrays).

    Attributes:
        reward: Eq. 2.
        outcome: an ``OUTCOMES`` code (0 while running).
        terminated: goal or collision (a terminal state).
        truncated: the step limit was reached without a terminal event.
        d_min: smallest surface distance to any pedestrian during the step (inf: no pedestrian).
        d_obstacle: smallest clearance of the robot's disc to an obstacle during the step.
        d_goal: distance to the goal at the end of the step.
        collision_human, collision_obstacle, reached_goal: bool.
        hit_human: index of the pedestrian hit (-1: none); ``t_hit``: fraction of the step at
            first contact.
        path_m: distance travelled by the robot this step.
    """

    reward: np.ndarray
    outcome: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    d_min: np.ndarray
    d_obstacle: np.ndarray
    d_goal: np.ndarray
    collision_human: np.ndarray
    collision_obstacle: np.ndarray
    reached_goal: np.ndarray
    hit_human: np.ndarray
    t_hit: np.ndarray
    path_m: np.ndarray


def layout_pool(cfg: EnvConfig) -> tuple[str, ...]:
    """The layout names a config draws from (empty for the ``crowd`` and ``dataset`` settings)."""
    sc = cfg.scenario
    if sc.kind in ("crowd", "dataset"):
        return ()
    if sc.split:
        names = tuple(splits()[sc.split])
        return names[: sc.max_layouts] if sc.max_layouts else names
    return tuple(sc.layouts)


def _name_seed(name: str, seed: int) -> int:
    """The personality seed of layout ``name``; a user layout (``file:<path>[#i]``) is seeded
    by its file name, not its folder, so a copied folder gives the same episodes."""
    if name.startswith("file:"):
        name = "file:" + name[5:].replace("\\", "/").rsplit("/", 1)[-1]
    return int.from_bytes(hashlib.sha256(f"{seed}:{name}".encode()).digest()[:4], "little")


ORCA_CODE: tuple[str, ...] = ("heronav.crowd.obstacles", "heronav.crowd._cells")
"""Modules whose source enters the key of the cached ORCA obstacles."""


def _obstacle_arrays(obs: ObstacleSet) -> tuple[dict, dict[str, np.ndarray]]:
    """``(meta, arrays)`` of an ``ObstacleSet``'s attributes (its polygons left out: they are
    the layout's) and of its cell lists.

    Raises:
        TypeError: for an attribute of another kind (then the set is not cached).
    """
    meta: dict = {"scalars": {}, "cells": []}
    arrays: dict[str, np.ndarray] = {}
    for k, v in vars(obs).items():
        if k == "polygons":
            continue
        if k == "_cells":
            for i, (range_m, c) in enumerate(v.items()):
                meta["cells"].append([range_m, c.cell_size, c.ncols, c.nrows])
                arrays.update({f"cells{i}.origin": c.origin, f"cells{i}.ptr": c.ptr})
                arrays[f"cells{i}.items"] = c.items
        elif isinstance(v, np.ndarray):
            arrays[k] = v
        elif type(v) in (bool, int, float):
            meta["scalars"][k] = v
        else:
            raise TypeError(f"ObstacleSet.{k}: {type(v).__name__} is not cached")
    return meta, arrays


def _obstacle_set(polygons: tuple[np.ndarray, ...], meta: dict, arrays: dict) -> ObstacleSet:
    """The ``ObstacleSet`` of :func:`_obstacle_arrays`'s ``(meta, arrays)`` and its polygons."""
    obs = ObstacleSet.__new__(ObstacleSet)
    obs.polygons = tuple(np.asarray(p, dtype=np.float64) for p in polygons)
    cells = {}
    for i, (range_m, cell_size, ncols, nrows) in enumerate(meta["cells"]):
        cells[float(range_m)] = CellLists(
            arrays[f"cells{i}.origin"],
            float(cell_size),
            int(ncols),
            int(nrows),
            arrays[f"cells{i}.ptr"],
            arrays[f"cells{i}.items"],
        )
    for k, v in arrays.items():
        if not k.startswith("cells"):
            setattr(obs, k, v)
    for k, v in meta["scalars"].items():
        setattr(obs, k, v)
    obs._cells = cells
    return obs


def layout_obstacles(lay: Layout, range_m: float) -> ObstacleSet:
    """``ObstacleSet.from_polygons(lay.obstacle_polygons)`` with its cell lists for ``range_m``,
    read from the layout cache (:func:`heronav.layouts.cache.cached_arrays`) when an entry for
    these polygons and this code exists, else built and stored there (RVO2's obstacle tree
    takes tens to hundreds of milliseconds per layout)."""
    from heronav.layouts import cache

    def build() -> tuple[dict, dict[str, np.ndarray]]:
        obs = ObstacleSet.from_polygons(lay.obstacle_polygons)
        obs.cell_lists(range_m)
        return _obstacle_arrays(obs)

    key = cache.code_digest(ORCA_CODE) + cache.array_digest(lay.obstacle_polygons)
    try:
        meta, arrays = cache.cached_arrays(lay.name, f"orca{range_m:g}", key, build)
    except TypeError:  # an ObstacleSet this code cannot store
        obs = ObstacleSet.from_polygons(lay.obstacle_polygons)
        obs.cell_lists(range_m)
        return obs
    return _obstacle_set(lay.obstacle_polygons, meta, arrays)


class Simulator:
    """Static context of ``n_env`` HERO-Sim worlds and their batched transition.

    ``layout_names`` is the pool episodes draw from (the ``layout`` of :meth:`reset_env`): the
    layouts of ``crowd+env``, the scenes of ``dataset`` (whose episodes are in open space,
    ``state.layout`` -1), nothing for ``crowd``.

    Args:
        cfg: the env config.
        n_env: number of worlds stepped together.
        layouts: preloaded layouts overriding the config's pool (same order as names).
    """

    def __init__(self, cfg: EnvConfig, n_env: int = 1, layouts: list[Layout] | None = None) -> None:
        self.cfg = cfg
        self.n_env = int(n_env)
        self.n_max = cfg.scenario.max_humans
        self.replay: Replay | None = None
        """The recordings and episodes of the ``dataset`` scenario (None otherwise)."""
        if cfg.scenario.kind == "dataset":
            if layouts is not None:
                raise ValueError("layouts: the 'dataset' scenario has none (open space)")
            self.replay = Replay(cfg)
            self.layout_names: tuple[str, ...] = self.replay.scenes
        else:
            self.layout_names = (
                tuple(lay.name for lay in layouts) if layouts is not None else layout_pool(cfg)
            )
        n_pool = 0 if self.replay is not None else len(self.layout_names)
        self._layouts: list[Layout | None] = (
            list(layouts) if layouts is not None else [None] * n_pool
        )
        self._sets: list[ObstacleSet | None] = [None] * n_pool
        self._segs: list[np.ndarray] = [np.zeros((0, 2, 2))] * n_pool
        self._single_batches: dict[int, ObstacleBatch] = {}
        self._pool_batch: ObstacleBatch | None = None
        self.orca_params = OrcaParams(time_step=cfg.dt_s)
        crowd = cfg.crowd
        self._obstacle_range = obstacle_range(
            self.orca_params, [crowd.max_speed], [crowd.radius_m + crowd.orca_safety_m]
        )
        self.segments, self.segment_offsets = pack_segments(self._segs)
        # A single env loads its pool's layouts as it draws them, or all at its first layout
        # when the disk cache holds every one (_load); a batch or a given pool loads them now.
        self._pool_checked = self.n_env > 1 or layouts is not None
        if self._pool_checked:
            for li in range(n_pool):
                self._load(li, pack=False)
            self._pack()
        n = self.n_max
        keys = layout_pool(cfg) if self.replay is not None else self.layout_names
        keys = keys or ("open",)  # personalities per layout, persistent
        self._alpha = {
            k: nash_responsibility(
                personalities(np.arange(n), _name_seed(k, cfg.crowd.personality_seed))
            )
            for k in keys
        }
        self._crowd: Crowd | None = None
        self._crowd_key: bytes | None = None
        self._crowd_obstacles: ObstacleBatch | None = None
        self._par = kernel_params(cfg)
        self._radii_cache: tuple[np.ndarray, np.ndarray] | None = None
        self._replay_par = self._par.copy()
        self._replay_par[P_NEW_GOALS] = 0.0  # replayed pedestrians never take goals
        self._scratch: dict[str, np.ndarray] = {}

    # ------------------------------------------------------------------ layouts

    def _load(self, li: int, *, pack: bool = True) -> Layout:
        """Layout ``li`` with its segments and ORCA obstacles (from the layout cache), packed
        with the others already loaded unless ``pack`` is False.

        At the first call, when the disk cache has an entry for every layout of the pool, the
        whole pool is loaded (milliseconds a layout) and packed once; otherwise layouts load
        as they are drawn, built the first time (tens to hundreds of milliseconds each).
        """
        if not self._pool_checked:
            self._pool_checked = True
            if self._pool_on_disk():
                for k in range(len(self.layout_names)):
                    self._load(k, pack=False)
                self._pack()
        lay = self._layouts[li]
        if lay is None:
            lay = load_layout(self.layout_names[li])
            self._layouts[li] = lay
        if self._sets[li] is None:
            self._sets[li] = layout_obstacles(lay, self._obstacle_range)
            self._segs[li] = lay.obstacle_segments()
            if pack:
                self._pack()
        return lay

    def _pack(self) -> None:
        """Pack the loaded layouts' segments and, once every layout of the pool is loaded, their
        ORCA obstacles into one batch: from then on every env of every layout steps with one
        compiled crowd (before, a single env packs each layout's obstacles alone)."""
        self.segments, self.segment_offsets = pack_segments(self._segs)
        if self._sets and all(s is not None for s in self._sets):
            self._pool_batch = ObstacleBatch(self._sets, np.zeros(self.n_env, dtype=np.int64))

    def _pool_on_disk(self) -> bool:
        """Whether the disk cache has a current layout entry (its header read: after a change
        to the layout code every entry is stale, and the pool then loads as it is drawn) and
        an ORCA obstacle entry (present) for every layout of the pool."""
        from heronav.layouts import cache
        from heronav.layouts.registry import source_files

        kind = f"orca{self._obstacle_range:g}"
        for name in self.layout_names:
            key = cache.layout_key(name, source_files(name))
            if not cache.is_current(cache.entry_path(name), key):
                return False
            if not cache.entry_path(name, kind).is_file():
                return False
        return True

    def layout(self, li: int) -> Layout:
        """Layout ``li`` of the pool (loaded on first use)."""
        if self.replay is not None:
            raise ValueError("layout: the 'dataset' scenario is open space (its pool is scenes)")
        return self._load(int(li))

    def obstacles_for(self, state: WorldState) -> ObstacleBatch | None:
        """The ORCA obstacles of every env of ``state`` (None in open space)."""
        if not self.layout_names or self.replay is not None:
            return None
        lay = np.maximum(state.layout, 0)
        if self._pool_batch is not None:
            if not np.array_equal(self._pool_batch.env_layout, lay):
                self._pool_batch.env_layout[:] = lay
            return self._pool_batch
        li = int(lay[0])
        if li not in self._single_batches:
            self._load(li)
            self._single_batches[li] = ObstacleBatch([self._sets[li]], np.zeros(1, np.int64))
        return self._single_batches[li]

    # ------------------------------------------------------------------ episodes

    def new_state(self) -> WorldState:
        """An all-empty state of the simulator's shape (reset each env before stepping)."""
        return WorldState.empty(self.n_env, self.n_max, self.cfg.observation.history)

    def reset_env(
        self,
        state: WorldState,
        e: int,
        rng: np.random.Generator,
        *,
        layout: int | str | None = None,
        n_humans: int | None = None,
    ) -> None:
        """Start a new episode in env ``e`` of ``state`` (in place), drawing only from ``rng``.

        Args:
            state: the batch state.
            e: env index.
            rng: the env's generator.
            layout: pool index or name: a layout (``crowd+env``) or a scene (``dataset``);
                default drawn uniformly from the pool.
            n_humans: crowd size (default: the config's ``n_humans``, in a layout capped by
                ``humans_per_m2`` or a density of ``humans_per_m2_mix``; an explicit size is not
                capped); ``dataset``: the most pedestrians replayed (:mod:`heronav.sim.replay`).
        """
        cfg = self.cfg
        n = cfg.scenario.n_humans if n_humans is None else int(n_humans)
        if not 0 <= n <= self.n_max:
            raise ValueError(f"n_humans: {n} outside [0, max_humans={self.n_max}]")
        state.t[e] = 0
        state.ped_active[e] = False
        state.ped_pos[e] = 0.0
        state.ped_vel[e] = 0.0
        state.ped_goal[e] = 0.0
        state.ped_dwell[e] = 0.0
        state.ped_wp[e] = 0.0
        state.ped_wp_n[e] = 1
        state.ped_wp_i[e] = 0
        state.robot_vel[e] = 0.0
        state.ped_speed[e] = cfg.crowd.v_pref
        if self.replay is not None:
            state.ped_hist[e] = 0.0
            self.replay.reset_env(state, e, rng, scene=layout, n_humans=n)
            return
        if cfg.scenario.kind == "crowd":
            r = cfg.scenario.circle_radius_m
            if cfg.scenario.crowd_rule == "square_crossing":
                r = max(r, 0.0)
            start, goal = np.array([0.0, -r]), np.array([0.0, r])
            pos, goals = crowdnav_humans(
                cfg.scenario.crowd_rule,
                n,
                rng,
                robot_start=start,
                robot_goal=goal,
                radius_m=cfg.crowd.radius_m,
                robot_radius_m=cfg.robot.radius_m,
                circle_radius_m=cfg.scenario.circle_radius_m,
                square_width_m=cfg.scenario.square_width_m,
                separation_m=cfg.scenario.spawn_separation_m,
                v_pref=cfg.crowd.v_pref,
            )
            state.layout[e] = -1
            routes = None  # each pedestrian walks straight to its goal (set below at once)
            theta = np.pi / 2
        else:
            if layout is None:
                li = int(rng.integers(len(self.layout_names)))
            elif isinstance(layout, str):
                if layout not in self.layout_names:
                    raise ValueError(f"layout: {layout!r} is not in the pool {self.layout_names}")
                li = self.layout_names.index(layout)
            else:
                li = int(layout)
                if not 0 <= li < len(self.layout_names):
                    raise ValueError(
                        f"layout: index {li} outside the pool of {len(self.layout_names)}"
                    )
            state.layout[e] = li
            lay = self.layout(li)
            if n_humans is None:
                density, mix = cfg.scenario.humans_per_m2, cfg.scenario.humans_per_m2_mix
                if mix:
                    density = mix[int(rng.integers(len(mix)))]
                if density > 0:
                    n = min(n, round(density * lay.free_area_m2))
            start, goal, pos, routes = layout_episode(lay, rng, cfg, n)
            n = len(pos)
            d = goal - start
            theta = float(np.arctan2(d[1], d[0]))
        state.robot_pos[e] = start
        state.robot_goal[e] = goal
        state.robot_theta[e] = theta
        state.ped_active[e, :n] = True
        state.ped_pos[e, :n] = pos
        if routes is None:
            state.set_goals(e, goals)
        else:
            for i, (wp, dwell) in enumerate(routes):
                state.set_route(e, i, wp, dwell)
        state.ped_hist[e] = state.ped_pos[e][:, None, :]
        if cfg.crowd.v_pref_range is not None:  # drawn last: the other draws stay as they were
            lo, hi = cfg.crowd.v_pref_range
            state.ped_speed[e] = rng.uniform(lo, hi, self.n_max)

    # ------------------------------------------------------------------ transition

    def _crowd_for(self, state: WorldState) -> Crowd:
        """The compiled crowd of ``state``'s envs. It is built once per obstacle batch; new
        crowd sizes, layouts of the pool and personalities are written into its live arrays."""
        lay = np.maximum(state.layout, 0)
        key = state.ped_active.tobytes() + lay.tobytes()
        if self._crowd is not None and key == self._crowd_key:
            return self._crowd
        cfg = self.cfg
        resp = None
        if cfg.crowd.nash:
            names = self.layout_names or ("open",)
            resp = np.stack([self._alpha[names[int(k)]] for k in lay])
        obstacles = self.obstacles_for(state)
        if self._crowd is not None and obstacles is self._crowd_obstacles:
            crowd = self._crowd
            crowd.active[...] = state.ped_active
            if obstacles is not None:
                crowd.env_layout[...] = obstacles.env_layout
            if resp is not None:
                crowd.responsibility[...] = resp
        else:
            crowd = Crowd(
                state.ped_pos,
                state.ped_pos,
                radii=cfg.crowd.radius_m + cfg.crowd.orca_safety_m,
                max_speeds=cfg.crowd.max_speed,
                obstacles=obstacles,
                params=self.orca_params,
                responsibility=resp,
                active=state.ped_active,
                contact_guard=cfg.crowd.contact_guard,
            )
            self._crowd = crowd
            self._crowd_obstacles = obstacles
        self._crowd_key = key
        return crowd

    def step(
        self,
        state: WorldState,
        action_params: np.ndarray,
        rngs: list[np.random.Generator] | None = None,
        *,
        inplace: bool = False,
    ) -> tuple[WorldState, Events]:
        """One step of every env: robot, pedestrians, swept collisions, reward (Eq. 2).

        Two compiled kernels around the crowd core's compiled step
        (:mod:`heronav.sim.transition`); only pedestrians taking a new goal (rare) go back to
        Python for routing.

        Args:
            state: the state (unchanged unless ``inplace``).
            action_params: ``(E, 2)`` robot action parameters (velocity for holonomic,
                ``(speed, rotation)`` for unicycle; :mod:`heronav.sim.actions`).
            rngs: one generator per env, drawn from only when a pedestrian takes a new goal.
            inplace: update ``state`` itself (the env's fast path).

        Returns:
            ``(next_state, events)``.
        """
        if self.replay is not None:
            return self._replay_step(state, action_params, inplace=inplace)
        s = state if inplace else state.copy()
        ne, n = s.ped_pos.shape[:2]
        params = np.ascontiguousarray(action_params, dtype=np.float64).reshape(ne, 2)
        vel = np.empty((ne, 2))
        theta = np.empty(ne)
        p1 = np.empty((ne, 2))
        crowd = self._crowd_for(s)
        cpos, cvel = crowd.positions, crowd.velocities
        before_crowd(
            self._par,
            params,
            s.robot_pos,
            s.robot_theta,
            vel,
            theta,
            p1,
            s.ped_pos,
            s.ped_vel,
            s.ped_wp,
            s.ped_wp_n,
            s.ped_wp_i,
            cpos,
            cvel,
            crowd.goals,
        )
        if self.cfg.crowd.v_pref_range is not None:  # each pedestrian's own speed
            crowd.max_speeds[...] = s.ped_speed
            crowd.pref_speeds[...] = s.ped_speed
        crowd.step()
        todo = np.empty((ne, n), dtype=bool)
        n_todo, events = self._after_crowd(
            self._par, s, vel, theta, p1, cpos, cvel, s.ped_dwell, s.ped_wp_n, s.ped_wp_i, todo
        )
        if n_todo:
            self._new_goals(s, todo, rngs)
        return s, events

    def _after_crowd(self, par, s, vel, theta, p1, cpos, cvel, dwell, wp_n, wp_i, todo):
        """The step after the pedestrians moved (:func:`after_crowd`: the robot's move, swept
        collisions, reward and outcome, the pedestrians' state), in place on ``s``; returns the
        number of pedestrians to give new goals (``todo``) and the step's events."""
        ne, n = s.ped_pos.shape[:2]
        robot_r, ped_r = self._radii(ne, n)
        ev_f = np.empty((7, ne))
        ev_i = np.empty((2, ne), dtype=np.int64)
        ev_b = np.empty((5, ne), dtype=bool)
        n_todo = after_crowd(
            par, robot_r, ped_r, s.t, s.layout, s.robot_pos, s.robot_vel, s.robot_theta,
            s.robot_goal, vel, theta, p1, s.ped_pos, s.ped_vel, s.ped_active, s.ped_goal, dwell,
            wp_n, wp_i, s.ped_hist, cpos, cvel, self.segments, self.segment_offsets, ev_f, ev_i,
            ev_b, todo,
        )  # fmt: skip
        return n_todo, _events(ev_f, ev_i, ev_b)

    def _replay_step(
        self, state: WorldState, action_params: np.ndarray, *, inplace: bool
    ) -> tuple[WorldState, Events]:
        """:meth:`step` of the ``dataset`` scenario: the robot's motion, collisions, reward and
        outcome by the same kernels, the pedestrians from their recorded tracks
        (:func:`heronav.sim.replay.replay_positions`) instead of the ORCA step. The state's
        waypoint arrays hold the tracks, so the kernels get neutral ones (one waypoint, no
        dwell, no new goals)."""
        s = state if inplace else state.copy()
        ne, n = s.ped_pos.shape[:2]
        params = np.ascontiguousarray(action_params, dtype=np.float64).reshape(ne, 2)
        vel = np.empty((ne, 2))
        theta = np.empty(ne)
        p1 = np.empty((ne, 2))
        sc = self._replay_scratch(ne, n)
        cpos, cvel = sc["pos"], sc["vel"]
        wp_n, wp_i = sc["wp_n"], sc["wp_i"]
        before_crowd(
            self._replay_par,
            params,
            s.robot_pos,
            s.robot_theta,
            vel,
            theta,
            p1,
            s.ped_pos,
            s.ped_vel,
            s.ped_wp,
            wp_n,
            wp_i,
            cpos,
            cvel,
            sc["goal"],
        )
        replay_positions(
            self.cfg.dt_s,
            s.t,
            s.ped_wp,
            s.ped_wp_n,
            s.ped_active,
            s.ped_pos,
            cpos,
            cvel,
            sc["entered"],
        )
        _, events = self._after_crowd(
            self._replay_par, s, vel, theta, p1, cpos, cvel, sc["dwell"], wp_n, wp_i, sc["todo"]
        )
        replay_entries(sc["entered"], s.ped_pos, s.ped_hist)
        return s, events

    def _replay_scratch(self, ne: int, n: int) -> dict[str, np.ndarray]:
        """Work arrays of :meth:`_replay_step` for ``ne`` envs of ``n`` slots."""
        sc = self._scratch
        if sc.get("pos") is None or sc["pos"].shape != (ne, n, 2):
            sc.update(
                pos=np.zeros((ne, n, 2)),
                vel=np.zeros((ne, n, 2)),
                goal=np.zeros((ne, n, 2)),
                wp_n=np.ones((ne, n), dtype=np.int64),
                wp_i=np.zeros((ne, n), dtype=np.int64),
                dwell=np.zeros((ne, n)),
                entered=np.zeros((ne, n), dtype=bool),
                todo=np.zeros((ne, n), dtype=bool),
            )
        sc["dwell"][:] = 0.0
        return sc

    def _radii(self, ne: int, n: int) -> tuple[np.ndarray, np.ndarray]:
        if self._radii_cache is None or self._radii_cache[1].shape != (ne, n):
            self._radii_cache = (
                np.full(ne, self.cfg.robot.radius_m),
                np.full((ne, n), self.cfg.crowd.radius_m),
            )
        return self._radii_cache

    def _new_goals(
        self, s: WorldState, todo: np.ndarray, rngs: list[np.random.Generator] | None
    ) -> None:
        """New goals (and routes) for the pedestrians done lingering at theirs (``todo``)."""
        if rngs is None:
            raise ValueError("rngs: a generator per env is needed when pedestrians take new goals")
        for e, i in np.argwhere(todo):  # goal changes only (rare): routing is not per step
            rng = rngs[e]
            if s.layout[e] < 0:
                s.set_route(e, i, crowdnav_new_goal(self.cfg, rng)[None], 0.0)
            else:
                wp, dwell = layout_pedestrian_goal(
                    self.layout(s.layout[e]), rng, s.ped_pos[e, i], self.cfg
                )
                s.set_route(e, i, wp, dwell)


def _events(ev_f: np.ndarray, ev_i: np.ndarray, ev_b: np.ndarray) -> Events:
    """The :class:`Events` of :func:`~heronav.sim.transition.after_crowd`'s event rows."""
    return Events(
        reward=ev_f[F_REWARD],
        outcome=ev_i[I_OUTCOME],
        terminated=ev_b[B_TERM],
        truncated=ev_b[B_TRUNC],
        d_min=ev_f[F_D_MIN],
        d_obstacle=ev_f[F_D_OBST],
        d_goal=ev_f[F_D_GOAL],
        collision_human=ev_b[B_COL_H],
        collision_obstacle=ev_b[B_COL_O],
        reached_goal=ev_b[B_GOAL],
        hit_human=ev_i[I_HIT],
        t_hit=ev_f[F_T_HIT],
        path_m=ev_f[F_PATH],
    )


def pedestrian_futures(
    sim: Simulator, state: WorldState, rngs: Sequence[np.random.Generator], steps: int
) -> tuple[np.ndarray, np.ndarray]:
    """``(E, steps + 1, N, 2)`` positions of every env's pedestrians from now on and their
    ``(E, steps + 1, N)`` active masks (constant in the generated crowds; in the ``dataset``
    replay pedestrians enter and leave), from one rollout of copies of the state and of the
    envs' generators (``rngs``, one per env) with the robot standing still: the pedestrians do
    not see the robot, so its motion does not change theirs."""
    st = state.copy()
    gens = [copy.deepcopy(g) for g in rngs]
    out = [st.ped_pos.copy()]
    act = [st.ped_active.copy()]
    still = np.zeros((st.n_env, 2))
    for _ in range(steps):
        sim.step(st, still, gens, inplace=True)
        out.append(st.ped_pos.copy())
        act.append(st.ped_active.copy())
    return np.stack(out, axis=1), np.stack(act, axis=1)
