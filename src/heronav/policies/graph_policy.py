"""What the graph baselines (RGL, SG-D3QN, IR-RE3) share: their state, map encoder, model and
the expansion of a search node by the env's own transition (paper section 6.1).

The three baselines of the paper's Table 1 come from the CrowdNav family: a graph network over
the robot and the pedestrians' *states* (position, velocity, radius), a learned state
predictor for the pedestrians' next states, and a planning rule over the action set that
scores actions with the analytic reward of a predicted step (``../notes/baselines.md`` 3.2-3.4).
Here they run on the same inputs and rules as HERO (the paper's setting):

* **State**: the robot's own state and the visible pedestrians (inside the 6.4 m window), whose
  velocities come from their observed positions (the last step's displacement over ``dt``; zero
  on an episode's first step), never from the simulator. Positions are relative to the robot in
  world axes (RGL's frame, translated; docs/decisions.md "Baseline state");
  :func:`goal_frame` turns it to the goal-aligned frame of SG-D3QN.
* **Actions, transition and reward**: the 126 actions, and every action scored through
  :func:`heronav.sim.evaluate_actions` (the env's motion, swept collisions and Eq. 2 reward)
  against the pedestrians the method's state predictor predicts: the analytic reward estimator
  of RGL and SG-D3QN is the env's own reward here (STYLE.md 13).
* **Map** (-l / -g): one small CNN, :class:`MapEncoder`, over the map that HERO's variant of the
  same suffix sees (the 6.4 m local window, or the cumulative map's central 12.8 m) with the goal
  field, fused with the graph's robot-node embedding before the value or Q head
  (docs/decisions.md "Baseline maps"). The map embedding is computed once per decision.

The methods' networks, planning rules and training specifics live in
:mod:`heronav.policies.rgl`, :mod:`heronav.policies.sg_d3qn` and
:mod:`heronav.policies.ir_re3`; :class:`GraphPolicy` runs any of them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import torch
from torch import nn

from heronav.common.config import ConfigBase, bounded
from heronav.layouts import NUM_CATEGORIES
from heronav.policies.discrete import ActionSetPolicy, turn_actions, turn_state, visible_order
from heronav.sim import (
    EnvConfig,
    Simulator,
    WorldState,
    action_table,
)

METHODS: tuple[str, ...] = ("rgl", "sg-d3qn", "ir-re3")
"""The graph baselines."""

DISPLAY: dict[str, str] = {"rgl": "RGL", "sg-d3qn": "SG-D3QN", "ir-re3": "IR-RE3"}

ROBOT_DIM: int = 9
"""Robot state: ``(px, py, vx, vy, radius, gx, gy, v_pref, theta)`` (RGL's 9-d state)."""
HUMAN_DIM: int = 5
"""Pedestrian state: ``(px, py, vx, vy, radius)``."""

_PLANNING_DEFAULTS = {"rgl": (2, 2), "sg-d3qn": (1, 10), "ir-re3": (1, 10)}


@dataclass(frozen=True)
class GraphConfig(ConfigBase):
    """A graph baseline: which method, its map variant and its planning (section 6.1)."""

    method: Literal["rgl", "sg-d3qn", "ir-re3"] = "rgl"
    """RGL (value network + d-step planning), SG-D3QN (dueling double DQN + tree search) or
    IR-RE3 (SG-D3QN with the RE3 intrinsic reward)."""
    map_source: Literal["local", "cumulative", "none"] = "none"
    """``local``: the 6.4 m window (-l); ``cumulative``: the cumulative map (-g); ``none``:
    no map (open space)."""
    map_cell_m: float = bounded(0.4, 0.01)
    """-l: cell side of the window given to the map encoder (the local map OR-pooled), as
    HERO's."""
    cumulative_cells: int = bounded(32, 4)
    """-g: the central this many cells (0.4 m) of the cumulative map, as HERO-g's."""
    map_features: int = bounded(32, 1)
    """Width of the map embedding fused with the graph."""
    planning_depth: int | None = bounded(None, 1)
    """Search depth; None: the method's default (RGL 2, as ``mp_separate_dp``; SG-D3QN 1,
    as ``ts_separate``)."""
    planning_width: int | None = bounded(None, 1)
    """Actions kept per node; None: the method's default (RGL 2; SG-D3QN 10, halved per
    level)."""
    avoid_known_obstacles: bool = True
    """Leave out actions whose swept disc meets a known obstacle segment, as HERO's configs
    in layouts do (docs/decisions.md "Known obstacles")."""
    timeout_terminal: bool = True
    """The step limit takes no bootstrap (as HERO's)."""
    il_margin: float = bounded(0.8, 0.0)
    """SG-D3QN, IR-RE3: the margin of DQfD's large-margin loss in the imitation warm start
    (:func:`heronav.train.graph_update.margin_loss`; DQfD's 0.8)."""
    predictor_lr: float = bounded(1e-3, 0.0)
    """Adam learning rate of the state predictor (trained beside the value, RGL 4.2)."""
    intrinsic_beta: float = bounded(0.1, 0.0)
    """IR-RE3: scale of the intrinsic reward (beta)."""
    intrinsic_k: int = bounded(3, 1)
    """IR-RE3: the k of the k-nearest-neighbour state entropy."""

    @property
    def depth(self) -> int:
        """The planning depth in use."""
        return self.planning_depth or _PLANNING_DEFAULTS[self.method][0]

    @property
    def width(self) -> int:
        """The planning width in use."""
        return self.planning_width or _PLANNING_DEFAULTS[self.method][1]

    @property
    def q_learning(self) -> bool:
        """SG-D3QN and IR-RE3 learn action values; RGL a state value."""
        return self.method != "rgl"


def information_set(cfg: GraphConfig) -> str:
    """``g`` with the cumulative map, else ``l`` (the baselines never read the layout beyond
    what the robot has observed; the obstacle check of the transition reads only segments
    within one step's reach, inside the window)."""
    return "g" if cfg.map_source == "cumulative" else "l"


def display_name(cfg: GraphConfig, *, layouts: bool = True) -> str:
    """``RGL-l``, ``SG-D3QN-g``... in layouts; the bare name in open space."""
    base = DISPLAY[cfg.method]
    return f"{base}-{information_set(cfg)}" if layouts else base


# ------------------------------------------------------------------------------ state
def pedestrian_velocities(histories: np.ndarray, dt: float) -> np.ndarray:
    """``(E, N, 2)`` velocities from observed position histories ``(E, N, H, 2)``: the last
    step's displacement over ``dt`` (zero where the history is padded with the start)."""
    if histories.shape[2] < 2:
        return np.zeros((*histories.shape[:2], 2), np.float32)
    return ((histories[:, :, -1] - histories[:, :, -2]) / dt).astype(np.float32)


def robot_state(
    vel: torch.Tensor,
    theta: torch.Tensor,
    goal_rel: torch.Tensor,
    *,
    radius: float,
    v_pref: float,
) -> torch.Tensor:
    """``[..., 9]`` robot states at the robot itself (``px = py = 0``): velocity ``[..., 2]``,
    heading ``[...]``, goal relative to the robot ``[..., 2]``."""
    z = torch.zeros_like(theta)
    return torch.stack(
        (z, z, vel[..., 0], vel[..., 1], z + radius, goal_rel[..., 0], goal_rel[..., 1],
         z + v_pref, theta),
        dim=-1,
    )  # fmt: skip


def human_state(rel_pos: torch.Tensor, vel: torch.Tensor, *, radius: float) -> torch.Tensor:
    """``[..., N, 5]`` pedestrian states from positions relative to the robot and velocities."""
    r = torch.full_like(rel_pos[..., :1], radius)
    return torch.cat((rel_pos, vel, r), dim=-1)


def goal_frame(robot: torch.Tensor, humans: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """SG-D3QN's goal-aligned frame (``../notes/baselines.md`` 3.3) of robot-relative states:
    x toward the goal; robot ``[0, 0, v_x', v_y', r, d_g, 0, v_pref, theta - phi]``, pedestrians
    ``[p', v', r_h + r]`` (``phi`` the goal direction)."""
    gx, gy = robot[..., 5], robot[..., 6]
    phi = torch.atan2(gy, gx)
    c, s = torch.cos(phi), torch.sin(phi)
    vx, vy = robot[..., 2], robot[..., 3]
    z = torch.zeros_like(gx)
    r = torch.stack(
        (z, z, c * vx + s * vy, -s * vx + c * vy, robot[..., 4], torch.sqrt(gx * gx + gy * gy),
         z, robot[..., 7], robot[..., 8] - phi),
        dim=-1,
    )  # fmt: skip
    c, s = c[..., None], s[..., None]
    px, py, hvx, hvy = (humans[..., i] for i in range(4))
    h = torch.stack(
        (c * px + s * py, -s * px + c * py, c * hvx + s * hvy, -s * hvx + c * hvy,
         humans[..., 4] + robot[..., 4, None]),
        dim=-1,
    )  # fmt: skip
    return r, h


# ------------------------------------------------------------------------------ map
class MapEncoder(nn.Module):
    """The baselines' map channel: a small CNN over the map window and the goal field,
    ``[B, C + 3, S, S] -> [B, out]`` (three 3 x 3 convolutions with ReLU, the first two
    followed by 2 x 2 max pooling, a global average, a linear layer). The goal field (the
    vector from each cell centre to the goal, in window sides, and its length) tells the
    network where the goal lies on the map, which the graph's goal frame cannot.
    """

    def __init__(self, in_ch: int, out: int, *, window_m: float) -> None:
        super().__init__()
        self.window_m = float(window_m)
        self.conv = nn.Sequential(
            nn.Conv2d(in_ch + 3, 16, 3, padding=1),
            nn.ReLU(inplace=True),
            nn.MaxPool2d(2),
            nn.Conv2d(16, 32, 3, padding=1),
            nn.ReLU(inplace=True),
            nn.MaxPool2d(2),
            nn.Conv2d(32, 32, 3, padding=1),
            nn.ReLU(inplace=True),
            nn.AdaptiveAvgPool2d(1),
        )
        self.out = nn.Linear(32, out)

    def goal_field(self, goal_rel: torch.Tensor, size: int) -> torch.Tensor:
        """``[B, 3, S, S]`` vector from each cell centre to the goal (rows +y, columns +x)."""
        s = self.window_m
        c = (torch.arange(size, dtype=goal_rel.dtype) + 0.5) / size - 0.5
        b = goal_rel.shape[0]
        dx = (goal_rel[:, 0, None, None] / s - c[None, None, :]).expand(b, size, size)
        dy = (goal_rel[:, 1, None, None] / s - c[None, :, None]).expand(b, size, size)
        return torch.stack((dx, dy, torch.sqrt(dx * dx + dy * dy)), dim=1)

    def forward(self, maps: torch.Tensor, goal_rel: torch.Tensor) -> torch.Tensor:
        """``maps [B, C, S, S]`` (0/1), ``goal_rel [B, 2]`` metres from the window centre.

        The layers run channels-last: CPU convolution and pooling kernels are about twice as
        fast in that layout at these sizes (``[64, 19, 16, 16]``, forward and backward), the
        same function to float rounding."""
        x = maps.float()
        x = torch.cat((x, self.goal_field(goal_rel.to(x.dtype), x.shape[-1])), dim=1)
        x = x.contiguous(memory_format=torch.channels_last)
        return self.out(self.conv(x).flatten(1))


# ------------------------------------------------------------------------------ model
class GraphModel(nn.Module):
    """A graph baseline's learned parts: the value (RGL) or Q network (SG-D3QN, IR-RE3), the
    state predictor, the map encoder (-l / -g) and, for IR-RE3, the fixed random encoder.

    Args:
        cfg: the baseline.
        env_cfg: the env (its map channels and window, its robot's action set).
    """

    def __init__(self, cfg: GraphConfig, env_cfg: EnvConfig) -> None:
        super().__init__()
        rb = env_cfg.robot
        n_actions = len(action_table(rb.v_pref, rb.kinematics, rb.rotation_max_rad))
        self.cfg = cfg
        mf = 0
        self.map_encoder: MapEncoder | None = None
        if cfg.map_source != "none":
            ch = NUM_CATEGORIES + (2 if cfg.map_source == "cumulative" else 0)
            self.map_encoder = MapEncoder(ch, cfg.map_features, window_m=self.map_window_m(env_cfg))
            mf = cfg.map_features
        self.encoder: nn.Module | None = None
        if cfg.method == "rgl":
            from heronav.policies.rgl import RGLStatePredictor, RGLValueNet

            self.net: nn.Module = RGLValueNet(map_features=mf)
            self.predictor: nn.Module = RGLStatePredictor()
        else:
            from heronav.policies.sg_d3qn import DuelingQNet, SGD3QNNetConfig, SGD3QNStatePredictor

            self.net = DuelingQNet(SGD3QNNetConfig(n_actions=n_actions), map_features=mf)
            self.predictor = SGD3QNStatePredictor()
            if cfg.method == "ir-re3":
                from heronav.policies.ir_re3 import RandomEncoder

                self.encoder = RandomEncoder(seed=0)

    def map_window_m(self, env_cfg: EnvConfig) -> float:
        """Side of the map window the encoder sees (metres)."""
        if self.cfg.map_source == "cumulative":
            return self.cfg.cumulative_cells * 0.4
        return env_cfg.observation.window_m

    def value_params(self) -> list[nn.Parameter]:
        """Parameters of the value / Q network and the map encoder (the predictor has its
        own optimiser; the random encoder is fixed)."""
        ps = list(self.net.parameters())
        if self.map_encoder is not None:
            ps += list(self.map_encoder.parameters())
        return ps

    def encode_map(self, maps: torch.Tensor | None, goal_rel: torch.Tensor) -> torch.Tensor | None:
        """``[B, map_features]`` of the map windows (None without a map)."""
        if self.map_encoder is None:
            return None
        if maps is None:
            raise ValueError("maps: this baseline's map encoder needs a map window")
        return self.map_encoder(maps, goal_rel)

    def evaluate(
        self,
        robot: torch.Tensor,
        humans: torch.Tensor,
        mask: torch.Tensor,
        map_feat: torch.Tensor | None,
    ) -> torch.Tensor:
        """The network on robot-relative states (``[..., 9]``, ``[..., N, 5]``, ``[..., N]``):
        ``V [...]`` for RGL, ``Q [..., A]`` for SG-D3QN and IR-RE3 (in their goal frame);
        ``map_feat [B, M]`` is broadcast over the axes between the batch and the state."""
        if self.cfg.q_learning:
            robot, humans = goal_frame(robot, humans)
        mf = None
        if map_feat is not None:
            mf = map_feat.reshape(map_feat.shape[0], *([1] * (robot.dim() - 2)), -1)
            mf = mf.expand(*robot.shape[:-1], map_feat.shape[-1])
        return self.net(robot, humans, mask, mf)

    def predict_humans(
        self, robot: torch.Tensor, humans: torch.Tensor, mask: torch.Tensor
    ) -> torch.Tensor:
        """Next pedestrian states ``[..., N, 5]`` in the same robot-relative frame."""
        return self.predictor(robot, humans, mask)


# ------------------------------------------------------------------------------ observation
@dataclass
class GraphObserved:
    """What one decision of ``E`` envs reads (also what the replay memory stores).

    Attributes:
        robot: ``[E, 9]`` robot states (robot-relative, world axes).
        humans: ``[E, N, 5]`` pedestrian states, every slot of the observation.
        mask: ``[E, N]`` bool visible.
        pos: ``(E, 2)`` the robot's world position (the frame's origin).
        window: ``(E, C, S, S)`` uint8 map window, or None.
        goal_rel: ``[E, 2]`` goal relative to the robot (the window's centre).
    """

    robot: torch.Tensor
    humans: torch.Tensor
    mask: torch.Tensor
    pos: np.ndarray
    window: np.ndarray | None
    goal_rel: torch.Tensor


@dataclass
class Nodes:
    """``B`` search nodes, each of env ``env[b]``: the robot's world pose and the pedestrians
    now (world positions and robot-relative states), at step ``t``."""

    env: np.ndarray
    pos: np.ndarray
    theta: np.ndarray
    t: np.ndarray
    robot: torch.Tensor
    humans: torch.Tensor
    mask: torch.Tensor


@dataclass
class Expansion:
    """Every action of ``B`` nodes one step ahead: the transition's results and the child
    states (pedestrians as the state predictor has them).

    Attributes:
        reward, terminal, obstacle_hit: ``(B, A)``.
        robot: ``[B, A, 9]`` child robot states; ``humans``: ``[B, N, 5]`` the predicted
            pedestrians relative to each child (``[B, A, N, 5]``).
        p1, vel, theta: ``(B, A, ...)`` child poses (world).
        q1: ``(B, N, 2)`` predicted pedestrian world positions.
        mask: ``[B, N]`` the nodes' visible pedestrians.
    """

    reward: np.ndarray
    terminal: np.ndarray
    obstacle_hit: np.ndarray
    robot: torch.Tensor
    humans: torch.Tensor
    p1: np.ndarray
    vel: np.ndarray
    theta: np.ndarray
    q1: np.ndarray
    mask: torch.Tensor


class GraphPolicy(ActionSetPolicy):
    """A graph baseline on the batched simulator (``E`` envs at once): call :meth:`act`
    (action indices) or :meth:`actions` (continuous env actions, the evaluation runner's
    protocol). The method's planning rule is :func:`heronav.policies.rgl.plan` or
    :func:`heronav.policies.sg_d3qn.plan`, from the root's expansion.

    :attr:`information` is the information set (``l`` / ``g``) and :attr:`display_name` the
    table's name of the row.
    """

    def __init__(self, model: GraphModel, env_cfg: EnvConfig) -> None:
        super().__init__(env_cfg)
        self.model = model.eval()
        self.cfg = model.cfg
        self.name = model.cfg.method
        if self.cfg.map_source == "cumulative" and not env_cfg.observation.cumulative_map:
            raise ValueError("map_source 'cumulative' needs observation.cumulative_map = true")
        if env_cfg.observation.relative:
            raise ValueError("observation.relative: the graph baselines read world-frame histories")
        self.last_allowed: np.ndarray | None = None
        """``(E, A)`` the last decision's actions not meeting a known obstacle."""

    @property
    def information(self) -> str:
        """``l`` or ``g`` (:func:`information_set`)."""
        return information_set(self.cfg)

    @property
    def display_name(self) -> str:
        """``RGL-l``, ``SG-D3QN-g``, ... (``RGL`` in open space)."""
        return display_name(self.cfg, layouts=self.env_cfg.scenario.kind == "crowd+env")

    def observe(self, sim: Simulator, state: WorldState) -> GraphObserved:
        """The states of every env's robot and visible pedestrians, and the map window."""
        obs = self._observation(sim, state)
        f32 = torch.float32
        hist = obs["humans"]
        mask = torch.from_numpy(obs["humans_mask"].astype(bool))
        pos = np.asarray(state.robot_pos, np.float64)
        rel = torch.from_numpy((hist[:, :, -1] - pos[:, None]).astype(np.float32))
        hvel = torch.from_numpy(pedestrian_velocities(hist, self.env_cfg.dt_s))
        m = mask[..., None]
        humans = torch.where(
            m, human_state(rel, hvel, radius=self.env_cfg.crowd.radius_m), torch.zeros(())
        )
        goal_rel = torch.as_tensor(state.robot_goal - pos, dtype=f32)
        rb = self.env_cfg.robot
        robot = robot_state(
            torch.as_tensor(state.robot_vel, dtype=f32),
            torch.as_tensor(state.robot_theta, dtype=f32),
            goal_rel,
            radius=rb.radius_m,
            v_pref=rb.v_pref,
        )
        return GraphObserved(robot, humans, mask, pos, self._window(sim, state, obs), goal_rel)

    def _window(
        self, sim: Simulator, state: WorldState, obs: dict[str, np.ndarray]
    ) -> np.ndarray | None:
        src = self.cfg.map_source
        if src == "none":
            return None
        if src == "cumulative":
            full = obs["cumulative_map"]
            a = (full.shape[-1] - self.cfg.cumulative_cells) // 2
            n = self.cfg.cumulative_cells
            return np.ascontiguousarray(full[..., a : a + n, a : a + n])
        w = self.env_cfg.observation.window_m
        cells = int(round(w / self.cfg.map_cell_m))
        return self.observer(sim).window_maps(state, w, cells)

    # ---------------------------------------------------------------- search
    def root(self, state: WorldState, o: GraphObserved) -> Nodes:
        """The observed states as search nodes (visible pedestrians first, unused slots
        dropped: the graphs have as many nodes as the most crowded view)."""
        order = torch.from_numpy(visible_order(o.mask.numpy()))
        mask = torch.gather(o.mask, 1, order)
        humans = torch.gather(o.humans, 1, order[..., None].expand(-1, -1, HUMAN_DIM))
        return Nodes(
            env=np.arange(state.n_env),
            pos=np.asarray(state.robot_pos, np.float64),
            theta=np.asarray(state.robot_theta, np.float64),
            t=np.asarray(state.t),
            robot=o.robot,
            humans=humans,
            mask=mask,
        )

    def expand(self, state: WorldState, nodes: Nodes) -> Expansion:
        """Every action of every node, one step, against the pedestrians the state predictor
        predicts from the node's state (the method's model of the crowd)."""
        sim = self._sim
        assert sim is not None, "observe the state first"
        with torch.inference_mode():
            nxt = self.model.predict_humans(nodes.robot, nodes.humans, nodes.mask)
        nxt = torch.where(nodes.mask[..., None], nxt, nodes.humans)
        b, a = len(nodes.env), self.table.shape[0]
        q0 = nodes.pos[:, None] + nodes.humans[..., :2].numpy().astype(np.float64)
        q1 = nodes.pos[:, None] + nxt[..., :2].numpy().astype(np.float64)
        n = q0.shape[1]
        out, terminal = self.transition(
            sim, nodes.pos, nodes.theta, state.robot_goal[nodes.env], nodes.t, q0, q1,
            nodes.mask.numpy(), state.layout[nodes.env], timeout_terminal=self.cfg.timeout_terminal,
        )  # fmt: skip
        f32 = torch.float32
        goal = state.robot_goal[nodes.env][:, None]
        rb = self.env_cfg.robot
        robot = robot_state(
            torch.as_tensor(out.vel, dtype=f32),
            torch.as_tensor(out.theta, dtype=f32),
            torch.as_tensor(goal - out.p1, dtype=f32),
            radius=rb.radius_m,
            v_pref=rb.v_pref,
        )
        # The predicted pedestrians relative to each child pose: [B, A, N, 5].
        shift = torch.as_tensor(out.p1 - nodes.pos[:, None], dtype=f32)  # [B, A, 2]
        hum = nxt[:, None].expand(b, a, n, HUMAN_DIM).clone()
        hum[..., :2] -= shift[:, :, None]
        hum = torch.where(nodes.mask[:, None, :, None], hum, torch.zeros(()))
        return Expansion(
            out.reward.copy(),
            terminal,
            out.d_obst < 0,
            robot,
            hum,
            out.p1.copy(),
            out.vel.copy(),
            out.theta.copy(),
            q1,
            nodes.mask,
        )

    def children(self, parent: Nodes, x: Expansion, pick: np.ndarray) -> Nodes:
        """The child nodes of ``parent`` by actions ``pick (B, W)`` -> ``B * W`` nodes."""
        b, w = pick.shape
        rows = np.repeat(np.arange(b), w)
        cols = pick.reshape(-1)
        rt, ct = torch.from_numpy(rows), torch.from_numpy(cols)
        return Nodes(
            env=parent.env[rows],
            pos=x.p1[rows, cols],
            theta=x.theta[rows, cols],
            t=parent.t[rows] + 1,
            robot=x.robot[rt, ct],
            humans=x.humans[rt, ct],
            mask=parent.mask[rt],
        )

    def allowed(self, x: Expansion) -> np.ndarray:
        """``(B, A)`` actions left in (all, or those not meeting a known obstacle)."""
        if self.cfg.avoid_known_obstacles:
            return ~x.obstacle_hit
        return np.ones_like(x.obstacle_hit)

    # ---------------------------------------------------------------- decisions
    def q_values(self, sim: Simulator, state: WorldState, o: GraphObserved) -> np.ndarray:
        """``(E, A)`` the planning rule's scores of every action (``-inf``: not a candidate).

        In open space each env is scored in its episode frame (:meth:`heading_turns`): the
        world turned so that the episode goes +y, to within half a heading step, as the crowd
        setting's episodes all do, then the scores are mapped back onto the world's actions
        (SG-D3QN's Q head indexes world-frame actions, RGL's value reads world-frame states;
        trained on +y episodes only, both read any other direction as something else). The
        crowd setting's turns are 0: nothing changes there."""
        turns = self.heading_turns(state)
        if not turns.any():
            return self._q_values(sim, state, o)
        turned = turn_state(state, turns)
        q = self._q_values(sim, turned, self.observe(sim, turned))
        self.last_allowed = turn_actions(self.last_allowed, turns)
        return turn_actions(q, turns)

    def _q_values(self, sim: Simulator, state: WorldState, o: GraphObserved) -> np.ndarray:
        if self.cfg.q_learning:
            from heronav.policies.sg_d3qn import plan
        else:
            from heronav.policies.rgl import plan
        self.observer(sim)
        with torch.inference_mode():
            mf = self.model.encode_map(
                None if o.window is None else torch.from_numpy(o.window), o.goal_rel
            )
            root = self.root(state, o)
            x = self.expand(state, root)
            self.last_allowed = self.allowed(x)
            return plan(self, state, root, x, mf)

    def explore_mask(self, q: np.ndarray) -> np.ndarray | None:
        """With ``avoid_known_obstacles``, exploration draws from the actions that do not meet
        a known obstacle (all of them otherwise; the search's unscored actions included)."""
        return self.last_allowed if self.cfg.avoid_known_obstacles else None


def top_actions(score: np.ndarray, width: int) -> np.ndarray:
    """``(B, W)`` indices of the ``width`` best scores of each row (``-inf`` never picked
    before a finite score), best first."""
    w = min(width, score.shape[1])
    idx = np.argsort(-score, axis=1, kind="stable")[:, :w]
    return idx


__all__ = [
    "DISPLAY",
    "HUMAN_DIM",
    "METHODS",
    "ROBOT_DIM",
    "Expansion",
    "GraphConfig",
    "GraphModel",
    "GraphObserved",
    "GraphPolicy",
    "MapEncoder",
    "Nodes",
    "display_name",
    "goal_frame",
    "human_state",
    "information_set",
    "pedestrian_velocities",
    "robot_state",
    "top_actions",
]
