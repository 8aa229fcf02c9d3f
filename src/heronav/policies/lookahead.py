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

HERO+ (``search_depth > 1``, a labelled variant beside the paper's one-step rule) searches
deeper before it decides: the ``search_width`` actions of highest one-step value are each
expanded over all 126 actions one step further (the same transition, against the pedestrians
the STGCN predicts for that step, and the same value network, its GRU entered from the
candidate's state), and so on to ``search_depth`` steps with the width halved per level, as
SG-D3QN's planner halves it. An expanded action scores ``R + gamma^(dt v_p) max_a' Q'``, the
best score one level down (no bootstrap after a terminal step); the others are left out
(``-inf``). Every level reads the map features of the decision's own window (border-padded
beyond it, as the -l window is all the robot knows) and nothing else the one-step rule does
not read (docs/decisions.md "HERO+").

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
from heronav.policies.graph_policy import top_actions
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
        search_depth: int = 1,
        search_width: int = 4,
    ) -> None:
        super().__init__(env_cfg)
        self.model = model.eval()
        self.true_futures = bool(true_futures)
        if int(search_depth) != search_depth or search_depth < 1:
            raise ValueError(f"search_depth: {search_depth!r}, expected an integer >= 1")
        if int(search_width) != search_width or search_width < 1:
            raise ValueError(f"search_width: {search_width!r}, expected an integer >= 1")
        self.search_depth, self.search_width = int(search_depth), int(search_width)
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
        if self._future_steps > self.predictor.pred_len:
            raise ValueError(
                f"search_depth: {self.search_depth} needs {self._future_steps} predicted steps, "
                f"the predictor has {self.predictor.pred_len}"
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
        display_name`); ``HERO+-l``... with a deeper search."""
        name = display_name(self.cfg, layouts=self._in_layouts)
        return name.replace("HERO", "HERO+", 1) if self.search_depth > 1 else name

    @property
    def _future_steps(self) -> int:
        """Predicted positions per pedestrian a decision reads: the node's ``horizon`` ahead
        of every step the search looks into."""
        return self.cfg.net.horizon + self.search_depth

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
        steps = self._future_steps
        if self.true_futures:
            fut = self._true_futures(sim, state, order, steps)
        else:
            fut = predict_futures(self.predictor, obs["humans"], obs["humans_mask"], steps)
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
    def lookahead(
        self,
        sim: Simulator,
        state: WorldState,
        o: Observed,
        nodes: np.ndarray | None = None,
        level: int = 0,
        pos: np.ndarray | None = None,
        theta: np.ndarray | None = None,
    ) -> Lookahead:
        """Every action of every env one step ahead, through the env's transition
        (:func:`heronav.sim.evaluate_actions`) against the predicted pedestrians (visible ones,
        the first two positions of ``o.futures``) and the layout's obstacle segments.

        A search's nodes (:meth:`q_values`): ``nodes (B,)`` the env of each, at the robot poses
        ``pos (B, 2)``, ``theta (B,)``, ``level`` steps after the observed state (the
        pedestrians move from their predicted positions ``level`` to ``level + 1``)."""
        fut = o.futures.numpy()
        mask = o.current.mask.numpy()
        if nodes is None:
            nodes = slice(None)
            pos, theta = state.robot_pos, state.robot_theta
        out, terminal = self.transition(
            sim, pos, theta, state.robot_goal[nodes], state.t[nodes] + level,
            fut[nodes, :, level], fut[nodes, :, level + 1], mask[nodes], state.layout[nodes],
            timeout_terminal=self.cfg.timeout_terminal,
        )  # fmt: skip
        return Lookahead(
            out.p1, out.vel, out.theta, out.reward, out.outcome, terminal, out.d_obst < 0
        )

    def candidates(
        self,
        state: WorldState,
        o: Observed,
        step: Lookahead,
        nodes: np.ndarray | None = None,
        level: int = 0,
    ) -> Candidates:
        """The 126 candidate next states of every env (network inputs) after ``step``; of a
        search's nodes ``nodes`` at ``level`` (:meth:`lookahead`) without the map window (the
        network is given the decision's map features)."""
        e, a = step.reward.shape
        f32 = torch.float32
        k = self.cfg.net.horizon
        traj, mask, maps = o.futures[:, :, level + 1 : level + k + 2], o.current.mask, o.net_maps
        rows: Any = slice(None)
        if nodes is not None:
            idx = torch.from_numpy(nodes)
            traj, mask, maps, rows = (
                traj.index_select(0, idx),
                mask.index_select(0, idx),
                None,
                nodes,
            )
        t1 = np.repeat(((state.t[rows] + level + 1) / self.env_cfg.max_steps)[:, None], a, 1)
        return make_candidates(
            torch.as_tensor(step.p1, dtype=f32),
            torch.as_tensor(step.vel, dtype=f32),
            torch.as_tensor(step.theta, dtype=f32),
            torch.as_tensor(t1, dtype=f32),
            torch.as_tensor(state.robot_goal[rows], dtype=f32),
            traj,
            mask,
            torch.as_tensor(state.robot_pos[rows], dtype=f32),
            maps,
            goal_dist=self._node_goal_distances(state, nodes, step.p1),
            frame=self.frame[rows],
            **self._radii(),
        )

    def _node_goal_distances(
        self, state: WorldState, nodes: np.ndarray | None, pos: np.ndarray
    ) -> np.ndarray | None:
        """:meth:`goal_distances` of the poses ``pos (B, A, 2)`` of nodes ``nodes`` (None: one
        per env); a search's nodes come env by env, as many per env."""
        if nodes is None:
            return self.goal_distances(self._sim, state, pos)
        e = state.n_env
        per = len(nodes) // e
        if per * e != len(nodes) or not np.array_equal(nodes, np.repeat(np.arange(e), per)):
            raise ValueError("nodes: expected the same number of nodes per env, env by env")
        d = self.goal_distances(self._sim, state, pos.reshape(e, per * pos.shape[1], 2))
        return None if d is None else d.reshape(pos.shape[:2])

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
        deeper = self.search_depth > 1
        args = (o.current, cand, h_in, feats)
        out = net.lookahead(*args, states=True) if deeper else net.lookahead(*args)
        self.hidden, v = out[0], out[1]
        q = self._action_values(step, v)
        self.last_obstacle_hit = step.obstacle_hit
        if deeper:
            nodes = np.arange(state.n_env)
            q = self._search(sim, state, o, feats, nodes, 0, step, q, out[2], self.search_depth)
        return q

    def _action_values(self, step: Lookahead, v: torch.Tensor) -> np.ndarray:
        """``R + gamma^(dt v_p) V(S')`` of every action, no bootstrap after a terminal step;
        ``-inf`` on a known obstacle with ``avoid_known_obstacles``."""
        q = step.reward + self.gamma_step * np.where(
            step.terminal, 0.0, v.numpy().astype(np.float64)
        )
        if self.cfg.avoid_known_obstacles:
            q[step.obstacle_hit] = -np.inf
        return q

    def _search(
        self,
        sim: Simulator,
        state: WorldState,
        o: Observed,
        feats: list[torch.Tensor] | None,
        nodes: np.ndarray,
        level: int,
        step: Lookahead,
        q: np.ndarray,
        h: torch.Tensor,
        depth: int,
    ) -> np.ndarray:
        """HERO+ below ``B`` nodes (``nodes``: their envs) ``level`` steps ahead, whose actions
        ``step`` scored ``q (B, A)`` with the candidates' GRU states ``h [B, A, H]``: the
        ``width`` best actions (``search_width``, halved per level below the first) each
        expanded to ``depth - 1`` more steps, scored ``R + gamma max_a' (score one level
        down)``; ``-inf`` for the others, and the one-step ``q`` of a node none of whose
        expanded actions leads anywhere (every action after them meets a known obstacle)."""
        width = max(1, self.search_width >> level)
        pick = top_actions(q, width)
        b, w = pick.shape
        rows, cols = np.repeat(np.arange(b), w), pick.reshape(-1)
        child = nodes[rows]
        nxt = self.lookahead(
            sim, state, o, child, level + 1, step.p1[rows, cols], step.theta[rows, cols]
        )
        cand = self.candidates(state, o, nxt, child, level + 1)
        sub = None if feats is None else [f.index_select(0, torch.from_numpy(child)) for f in feats]
        v, h_next = self.model.value(cand, h[torch.from_numpy(rows), torch.from_numpy(cols)], sub)
        q_next = self._action_values(nxt, v)
        if depth > 2:
            q_next = self._search(sim, state, o, feats, child, level + 1, nxt, q_next, h_next,
                                  depth - 1)  # fmt: skip
        best = q_next.max(axis=1)
        ret = step.reward[rows, cols] + self.gamma_step * np.where(
            step.terminal[rows, cols], 0.0, best
        )
        score = np.full_like(q, -np.inf)
        score[rows, cols] = np.where(np.isfinite(q[rows, cols]), ret, -np.inf)
        stuck = ~np.isfinite(score).any(axis=1)
        score[stuck] = q[stuck]
        return score

    def explore_mask(self, q: np.ndarray) -> np.ndarray | None:
        """With ``avoid_known_obstacles``, exploration draws from the actions left in (those
        not meeting a known obstacle; with a deeper search also the ones it left out)."""
        if not self.cfg.avoid_known_obstacles:
            return None
        return ~self.last_obstacle_hit if self.last_obstacle_hit is not None else np.isfinite(q)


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
