"""The HERO policy: one-step lookahead over the 126 actions with the value network (Eq. 1).

For every action the lookahead takes the env's own transition one step ahead
(:func:`heronav.sim.evaluate_actions`: the robot's motion, the swept collisions against the
predicted pedestrians and the known obstacle segments, the outcome and the reward of Eq. 2),
builds the candidate next states with the predicted pedestrians (STGCN,
:mod:`heronav.policies.hero_features`) and the next map (a crop of the shared map window: the
known map, "exact", the learned predictor of Eq. 8, "learned", or the observed window with the
ring beyond it unknown, "observed"), and picks
``argmax_a R + gamma^(dt v_p) V(S'_a)``, a terminal candidate (collision or goal) taking no
bootstrap. All actions and envs go through the network in one batched pass.

What the policy reads of the layout is its information set (:attr:`HeroPolicy.information`,
:func:`heronav.policies.hero_config.information_set`): -l the 6.4 m window, -g the cumulative
map, -k the whole layout.

The configuration (:mod:`heronav.policies.hero_config`), the model
(:mod:`heronav.policies.hero_model`) and the checkpoints
(:mod:`heronav.policies.hero_checkpoint`) have modules of their own; their names are also
importable from here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from heronav.geometry import world_to_cell
from heronav.layouts import goal_distance_field
from heronav.policies.discrete import ActionSetPolicy, visible_order
from heronav.policies.hero_checkpoint import load_checkpoint, save_checkpoint, shipped_checkpoint
from heronav.policies.hero_config import (
    INFORMATION_SETS,
    MAP_SOURCES,
    HeroConfig,
    display_name,
    information_set,
)
from heronav.policies.hero_features import make_candidates, predict_futures
from heronav.policies.hero_model import HeroModel
from heronav.policies.hero_net import Candidates
from heronav.predict import Predictor
from heronav.sim import (
    EnvConfig,
    Simulator,
    WorldState,
    pedestrian_futures,
)


@dataclass
class Lookahead:
    """Every action of ``E`` envs one step ahead (:meth:`HeroPolicy.lookahead`), ``A = 126``.

    Attributes:
        p1: ``(E, A, 2)`` end positions; ``vel``: ``(E, A, 2)`` velocities; ``theta``:
            ``(E, A)`` headings.
        reward: ``(E, A)`` Eq. 2 reward; ``outcome``: ``(E, A)`` outcome codes
            (:data:`heronav.sim.OUTCOMES`).
        terminal: ``(E, A)`` no bootstrap: a collision or the goal, and the step limit with
            ``timeout_terminal``.
        obstacle_hit: ``(E, A)`` the swept disc meets a known obstacle segment (also where a
            pedestrian collision takes precedence in the outcome).
    """

    p1: np.ndarray
    vel: np.ndarray
    theta: np.ndarray
    reward: np.ndarray
    outcome: np.ndarray
    terminal: np.ndarray
    obstacle_hit: np.ndarray


@dataclass
class Observed:
    """What one decision needs, for ``E`` envs (also what the replay buffer stores).

    Attributes:
        current: :class:`Candidates` of the observed state (``A = 1``).
        futures: ``[E, N, K+2, 2]`` pedestrian positions now and predicted ahead.
        window: ``[E, C, S, S]`` uint8 map window (for -l the known one, also with "learned",
            whose predictor it trains; with "observed" the ring beyond the 6.4 m window zero),
            or None without a map.
        net_maps: the window given to the network (the learned prediction with "learned").
    """

    current: Candidates
    futures: torch.Tensor
    window: np.ndarray | None
    net_maps: torch.Tensor | None


class HeroPolicy(ActionSetPolicy):
    """One-step lookahead with a :class:`HeroModel` (Eq. 1), for ``E`` envs at once.

    Call :meth:`act` (action indices) or :meth:`actions` (continuous env actions, the
    evaluation runner's protocol); the GRU state of each env restarts when its episode does
    (``state.t == 0``).

    ``true_futures`` (a diagnostic, not a method: the robot cannot see the future) replaces
    the STGCN's predictions by the positions the visible pedestrians will take, read from a
    rollout of copies of the state and of the env's generators (:func:`heronav.sim.
    pedestrian_futures`; the pedestrians do not see the robot). It needs the env's generators:
    the evaluation runner hands them over through :meth:`bind_env`.

    :attr:`information` is the policy's information set and :attr:`display_name` the name
    benchmark tables give it (``HERO-l``, ``HERO-g``, ``HERO-k``).
    """

    name = "hero"

    def __init__(
        self,
        model: HeroModel,
        env_cfg: EnvConfig,
        *,
        predictor: Predictor | None = None,
        true_futures: bool = False,
    ) -> None:
        super().__init__(env_cfg)
        self.model = model.eval()
        self.true_futures = bool(true_futures)
        if self.true_futures and env_cfg.observation.relative:
            raise ValueError("true_futures: needs world-frame observations (observation.relative)")
        self._venv: Any = None
        self.cfg = model.cfg
        if self.cfg.goal_distance == "observed_geodesic" and not env_cfg.observation.cumulative_map:
            raise ValueError(
                "goal_distance 'observed_geodesic' needs observation.cumulative_map = true"
            )
        self.predictor = predictor or Predictor.load(self.cfg.predictor)
        if abs(self.predictor.dt_s - env_cfg.dt_s) > 1e-9:
            raise ValueError(
                f"predictor: trained at {self.predictor.dt_s} s, the env steps {env_cfg.dt_s} s"
            )
        self.hidden = torch.zeros(0, model.value.hidden_size)
        self.h_in = torch.zeros(0, model.value.hidden_size)
        self._goal_fields: dict[int, tuple[tuple[Any, ...], np.ndarray]] = {}
        self.last_obstacle_hit: np.ndarray | None = None

    @property
    def information(self) -> str:
        """The information set, ``"l"``, ``"g"`` or ``"k"``
        (:func:`~heronav.policies.hero_config.information_set` of the config, in layouts
        when the env config's scenario is ``crowd+env``)."""
        return information_set(self.cfg, layouts=self._in_layouts)

    @property
    def display_name(self) -> str:
        """``HERO-l``, ``HERO-g`` or ``HERO-k`` (:func:`~heronav.policies.hero_config.
        display_name`)."""
        return display_name(self.cfg, layouts=self._in_layouts)

    @property
    def _in_layouts(self) -> bool:
        return self.env_cfg.scenario.kind == "crowd+env"

    def bind_env(self, venv: Any) -> None:
        """Read the vector env's generators (``np_random_list``) for ``true_futures``."""
        self._venv = venv

    # ---------------------------------------------------------------- observation
    def observe(self, sim: Simulator, state: WorldState) -> Observed:
        """Inputs of the current state of every env (A = 1) and the predicted futures."""
        obs = self._observation(sim, state)
        order = _visible_first(obs)
        k = self.cfg.net.horizon
        mask = torch.from_numpy(obs["humans_mask"].astype(bool))
        if self.true_futures:
            fut = self._true_futures(sim, state, order, k + 1)
        else:
            fut = predict_futures(self.predictor, obs["humans"], obs["humans_mask"], k + 1)
        now = torch.from_numpy(obs["humans"][:, :, -1]).unsqueeze(2)
        futures = torch.cat((now, fut), dim=2)
        window, net_maps = self._maps(sim, state, obs)
        frame = self.episode_frames(state)
        f32 = torch.float32
        pos = torch.as_tensor(state.robot_pos, dtype=f32)
        cur = make_candidates(
            pos[:, None],
            torch.as_tensor(state.robot_vel, dtype=f32)[:, None],
            torch.as_tensor(state.robot_theta, dtype=f32)[:, None],
            torch.as_tensor(state.t / self.env_cfg.max_steps, dtype=f32)[:, None],
            torch.as_tensor(state.robot_goal, dtype=f32),
            futures[:, :, : k + 1],
            mask,
            pos,
            net_maps,
            goal_dist=self.goal_distances(sim, state, state.robot_pos[:, None]),
            frame=frame,
            **self._radii(),
        )
        return Observed(cur, futures, window, net_maps)

    def _true_futures(
        self, sim: Simulator, state: WorldState, order: np.ndarray, steps: int
    ) -> torch.Tensor:
        """``[E, n, steps, 2]`` positions the pedestrians of ``order`` (the observation's slots)
        will take in the next ``steps`` steps (``true_futures``)."""
        rngs = None if self._venv is None else self._venv.np_random_list
        if rngs is None or len(rngs) != state.n_env:
            raise ValueError("true_futures: bind_env(venv) first (the env's generators)")
        pos, _ = pedestrian_futures(sim, state, rngs, steps)
        fut = np.take_along_axis(pos[:, 1:].transpose(0, 2, 1, 3), order[:, :, None, None], 1)
        return torch.from_numpy(fut.astype(np.float32))

    def goal_distances(
        self, sim: Simulator | None, state: WorldState, pos: np.ndarray
    ) -> np.ndarray | None:
        """``(E, A)`` geodesic distances from the poses ``pos (E, A, 2)`` to each env's goal
        (-1, the straight line, in open space and where the field has no value), or None for
        the straight line everywhere (``goal_distance: euclidean``). The field is on the grid
        inflated by the robot radius less one cell, so that every pose the robot can stand on
        has a value: with ``geodesic`` the whole layout's, computed once per goal; with
        ``observed_geodesic`` that of the layout as observed (env ``e``'s cumulative map,
        never-seen cells free, :meth:`heronav.layouts.CumulativeMap.observed_layout`),
        computed again only when the observed cells change, so it reads nothing the robot has
        not seen."""
        mode = self.cfg.goal_distance
        if mode == "euclidean":
            return None
        if sim is None:
            raise ValueError(f"goal_distance {mode!r}: observe the state before its candidates")
        if sim.cfg.scenario.kind != "crowd+env":
            return None
        out = np.full(pos.shape[:2], -1.0)
        for e in range(state.n_env):
            li = int(state.layout[e])
            if li < 0:
                continue
            if mode == "geodesic":
                lay = sim.layout(li)
                key: tuple[Any, ...] = (lay.name, state.robot_goal[e].tobytes())
            else:
                cm = self.observer(sim).cumulative(e)
                if cm is None:
                    raise ValueError(
                        f"goal_distance 'observed_geodesic': env {e} has no cumulative map"
                    )
                lay = cm.layout
                key = (cm, cm.revision, state.robot_goal[e].tobytes())  # cm: by identity
            cached = self._goal_fields.get(e)
            if cached is None or cached[0] != key:
                src = lay if mode == "geodesic" else cm.observed_layout()
                field = goal_distance_field(src, state.robot_goal[e], self.env_cfg.robot.radius_m)
                self._goal_fields[e] = (key, field)
            field = self._goal_fields[e][1]
            rc = world_to_cell(pos[e], lay.origin_m, lay.resolution_m)
            h, w = field.shape
            ok = (rc[:, 0] >= 0) & (rc[:, 0] < h) & (rc[:, 1] >= 0) & (rc[:, 1] < w)
            d = np.full(len(rc), np.inf)
            d[ok] = field[rc[ok, 0], rc[ok, 1]]
            out[e] = np.where(np.isfinite(d), d, -1.0)
        return out

    def _radii(self) -> dict[str, Any]:
        c = self.env_cfg
        return {
            "robot_radius": c.robot.radius_m,
            "v_pref": c.robot.v_pref,
            "human_radius": c.crowd.radius_m,
            "motion": c.robot.kinematics == "unicycle",
        }

    def _maps(
        self, sim: Simulator, state: WorldState, obs: dict[str, np.ndarray]
    ) -> tuple[np.ndarray | None, torch.Tensor | None]:
        src = self.cfg.map_source
        if src == "none":
            return None, None
        if src == "cumulative":
            if "cumulative_map" not in obs:
                raise ValueError("map_source 'cumulative' needs observation.cumulative_map = true")
            full = obs["cumulative_map"]
            a = (full.shape[-1] - self.cfg.cumulative_cells) // 2
            if a < 0:
                raise ValueError(
                    f"cumulative_cells: {self.cfg.cumulative_cells} exceeds the cumulative map's "
                    f"{full.shape[-1]} cells"
                )
            w = np.ascontiguousarray(
                full[..., a : a + self.cfg.cumulative_cells, a : a + self.cfg.cumulative_cells]
            )
            return w, torch.from_numpy(w)
        ob = self.env_cfg.observation
        p, cell = self.cfg.pad_cells, self.cfg.map_cell_m
        cells = int(round(ob.window_m / cell)) + 2 * p
        window = self.observer(sim).window_maps(state, cells * cell, cells)
        if self.cfg.next_map == "observed":  # the ring beyond the 6.4 m window: unknown
            window[..., :p, :] = 0
            window[..., -p:, :] = 0
            window[..., :p] = 0
            window[..., -p:] = 0
        if self.model.map_predictor is None:
            return window, torch.from_numpy(window)
        inner = torch.from_numpy(np.ascontiguousarray(window[..., p:-p, p:-p]))
        with torch.inference_mode():
            return window, self.model.map_predictor(inner)

    # ---------------------------------------------------------------- lookahead
    def lookahead(self, sim: Simulator, state: WorldState, o: Observed) -> Lookahead:
        """Every action of every env one step ahead, through the env's transition
        (:func:`heronav.sim.evaluate_actions`) against the predicted pedestrians (visible ones,
        the first two positions of ``o.futures``) and the layout's obstacle segments."""
        fut = o.futures.numpy()
        out, terminal = self.transition(
            sim, state.robot_pos, state.robot_theta, state.robot_goal, state.t, fut[:, :, 0],
            fut[:, :, 1], o.current.mask.numpy(), state.layout,
            timeout_terminal=self.cfg.timeout_terminal,
        )  # fmt: skip
        return Lookahead(
            out.p1, out.vel, out.theta, out.reward, out.outcome, terminal, out.d_obst < 0
        )

    def candidates(self, state: WorldState, o: Observed, step: Lookahead) -> Candidates:
        """The 126 candidate next states of every env (network inputs) after ``step``."""
        e, a = step.reward.shape
        f32 = torch.float32
        t1 = np.repeat(((state.t + 1) / self.env_cfg.max_steps)[:, None], a, 1)
        k = self.cfg.net.horizon
        return make_candidates(
            torch.as_tensor(step.p1, dtype=f32),
            torch.as_tensor(step.vel, dtype=f32),
            torch.as_tensor(step.theta, dtype=f32),
            torch.as_tensor(t1, dtype=f32),
            torch.as_tensor(state.robot_goal, dtype=f32),
            o.futures[:, :, 1 : k + 2],
            o.current.mask,
            torch.as_tensor(state.robot_pos, dtype=f32),
            o.net_maps,
            goal_dist=self.goal_distances(self._sim, state, step.p1),
            frame=self.frame,
            **self._radii(),
        )

    @torch.inference_mode()
    def advance(self, state: WorldState, o: Observed) -> tuple[torch.Tensor, list | None]:
        """Feed the observed states to the GRU: returns the state entering them ``h_in [E, H]``
        (zeros where an episode starts) and the map features; :attr:`hidden` becomes the
        state after them."""
        h_in = self._entering(state)
        net = self.model.value
        feats = net.encode(o.current)
        _, h_now = net(o.current, h_in, feats)
        self.hidden = h_now[:, 0]
        return h_in, feats

    def _entering(self, state: WorldState) -> torch.Tensor:
        """The GRU state entering the observed states (zeros where an episode starts); also
        kept as :attr:`h_in`."""
        e = state.n_env
        if self.hidden.shape[0] != e:
            self.hidden = torch.zeros(e, self.model.value.hidden_size)
        self.h_in = torch.where(torch.as_tensor(state.t == 0)[:, None], 0.0, self.hidden)
        return self.h_in

    @torch.inference_mode()
    def q_values(self, sim: Simulator, state: WorldState, o: Observed) -> np.ndarray:
        """``(E, 126)`` ``R + gamma^(dt v_p) V(S')`` of every env; feeds the observed state to
        the GRU first (as :meth:`advance`), in the same pass as the candidates."""
        h_in = self._entering(state)
        net = self.model.value
        feats = net.encode(o.current)
        step = self.lookahead(sim, state, o)
        cand = self.candidates(state, o, step)
        self.hidden, v = net.lookahead(o.current, cand, h_in, feats)
        q = step.reward + self.gamma_step * np.where(
            step.terminal, 0.0, v.numpy().astype(np.float64)
        )
        self.last_obstacle_hit = step.obstacle_hit
        if self.cfg.avoid_known_obstacles:
            q[self.last_obstacle_hit] = -np.inf
        return q

    def explore_mask(self, q: np.ndarray) -> np.ndarray | None:
        """With ``avoid_known_obstacles``, exploration draws from the actions left in."""
        return np.isfinite(q) if self.cfg.avoid_known_obstacles else None


def _visible_first(obs: dict[str, np.ndarray]) -> np.ndarray:
    """Sort each env's visible pedestrians first and drop the slots no env uses (in place):
    the graph then has as many nodes as the most crowded view, not ``max_humans``. Returns
    the ``(E, n)`` pedestrian index of each kept slot."""
    mask = obs["humans_mask"].astype(bool)
    order = visible_order(mask)
    obs["humans_mask"] = np.take_along_axis(mask, order, 1).astype(np.uint8)
    obs["humans"] = np.take_along_axis(obs["humans"], order[:, :, None, None], 1)
    return order


__all__ = [
    "INFORMATION_SETS",
    "MAP_SOURCES",
    "HeroConfig",
    "HeroModel",
    "HeroPolicy",
    "Lookahead",
    "Observed",
    "load_checkpoint",
    "save_checkpoint",
    "shipped_checkpoint",
]
