"""The networks of the RGL baseline (Chen et al. 2020, "Relational Graph Learning for Crowd
Navigation"; notes ``baselines.md`` 3.2, 4.2), as pure torch modules.

Written from the architecture of ``ChanganVR/RelationalGraphLearning``
(``crowd_nav/policy/graph_model.py``, ``value_estimator.py``, ``state_predictor.py``) with the
settings of its ``configs/icra_benchmark/rgl.py`` and ``mp_separate.py``: two GCN layers,
``similarity_function = 'embedded_gaussian'``, ``layerwise_graph = False`` (one adjacency for
both layers), ``skip_connection = True``, ``X_dim = 32``, a state predictor with its own graph
(``share_graph_model = False``).

* :class:`RelationalGraph`: node embeddings ``w_r`` (9 -> 64 -> 32) and ``w_h`` (5 -> 64 -> 32),
  both ending in a ReLU; the embedded-Gaussian adjacency ``A = softmax(X W_a X^T)`` over the
  visible nodes; ``H1 = ReLU(A X W_1) + X``, ``H2 = ReLU(A H1 W_2) + H1``.
* :class:`RGLValueNet`: the graph and a value MLP on the robot node.
* :class:`RGLStatePredictor`: a second graph and a motion head on every pedestrian node that
  predicts its next 5-d state.

Tensor contract (the caller builds the features): ``robot [..., 9]`` = (px, py, vx, vy, radius,
gx, gy, v_pref, theta), ``humans [..., N, 5]`` = (px, py, vx, vy, radius), ``mask [..., N]`` bool
(the visible pedestrians). The leading dims are arbitrary (``[B]``, ``[B, A]``) and broadcast
against one another; ``N`` may be 0 and every pedestrian may be masked. The networks do not
transform frames: RGL feeds world-axis states (origin at the robot), but any 9 + 5 inputs work.

Masking: a masked pedestrian is no node of the graph. Its features are replaced by zeros before
the embedding (so even NaN there cannot leak), its column is left out of every softmax, its row of
the adjacency and its output node are zero. No output depends on a masked slot.

The helpers :func:`check_graph_inputs`, :func:`masked_softmax`, :func:`mlp`,
:func:`fuse_map_features` are shared with :mod:`heronav.policies.sg_d3qn` and
:mod:`heronav.policies.ir_re3`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torch import nn

from heronav.common.config import ConfigBase, ConfigError, bounded
from heronav.policies.graph_policy import top_actions

ROBOT_FEATURES: int = 9
"""Robot node inputs: (px, py, vx, vy, radius, gx, gy, v_pref, theta)."""

HUMAN_FEATURES: int = 5
"""Pedestrian node inputs: (px, py, vx, vy, radius)."""


@dataclass(frozen=True)
class RGLNetConfig(ConfigBase):
    """Sizes of the RGL networks (notes 3.2; RGL ``icra_benchmark/config.py``, ``rgl.py``,
    ``mp_separate.py``)."""

    x_dim: int = bounded(32, 1)
    """Width of the node embeddings and of both GCN layers (RGL ``gcn.X_dim``)."""
    embed_hidden: int = bounded(64, 1)
    """Hidden width of the embeddings ``w_r`` and ``w_h`` (RGL ``wr_dims = wh_dims = [64, 32]``)."""
    skip_connection: bool = True
    """``H1 = ReLU(A X W_1) + X`` and ``H2 = ReLU(A H1 W_2) + H1`` (RGL ``skip_connection``,
    True in ``rgl.py`` and ``mp_separate.py``); False drops the ``+ X`` and ``+ H1``."""
    value_hidden: tuple[int, ...] = (32, 100, 100)
    """Hidden widths of the value MLP; its output is the scalar value. RGL builds it as
    ``mlp(X_dim, [32, 100, 100, 1])``, i.e. 32 -> 32 -> 100 -> 100 -> 1 (the first 32 of
    ``value_network_dims`` is a hidden layer, not the input)."""
    motion_hidden: tuple[int, ...] = (64,)
    """Hidden widths of the motion head; its output is the 5-d state
    (RGL ``motion_predictor_dims = [64, 5]``)."""

    def _validate(self) -> None:
        for name in ("value_hidden", "motion_hidden"):
            if any(w < 1 for w in getattr(self, name)):
                raise ConfigError(f"RGLNetConfig.{name}: widths must be >= 1")


def mlp(sizes: tuple[int, ...] | list[int], *, last_relu: bool = False) -> nn.Sequential:
    """Linear layers of ``sizes`` (input first) with a ReLU between them, and after the last one
    when ``last_relu`` (the ``mlp`` helper of the CrowdNav family)."""
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2 or last_relu:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


def check_graph_inputs(
    robot: torch.Tensor, humans: torch.Tensor, mask: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """Validate and broadcast the shared inputs.

    Args:
        robot: ``[..., 9]`` float.
        humans: ``[..., N, 5]`` float.
        mask: ``[..., N]`` bool, True for a visible pedestrian.

    Returns:
        ``(robot, humans, mask, visible)`` broadcast to common leading dims ``L``: ``robot [L, 9]``,
        ``humans [L, N, 5]`` with the masked slots zeroed, ``mask [L, N]`` and
        ``visible [L, N + 1]``, the node mask (the robot, node 0, is always visible).

    Raises:
        ValueError: a wrong feature size, a non-bool mask, a mask of another ``N``, or leading
            dims that do not broadcast.
    """
    if robot.dim() < 1 or robot.shape[-1] != ROBOT_FEATURES:
        raise ValueError(f"robot: expected [..., {ROBOT_FEATURES}], got {tuple(robot.shape)}")
    if humans.dim() < 2 or humans.shape[-1] != HUMAN_FEATURES:
        raise ValueError(f"humans: expected [..., N, {HUMAN_FEATURES}], got {tuple(humans.shape)}")
    if mask.dtype != torch.bool:
        raise ValueError(f"mask: expected a bool tensor, got {mask.dtype}")
    if mask.dim() < 1 or mask.shape[-1] != humans.shape[-2]:
        raise ValueError(
            f"mask: expected [..., N] with N = {humans.shape[-2]}, got {tuple(mask.shape)}"
        )
    try:
        lead = torch.broadcast_shapes(robot.shape[:-1], humans.shape[:-2], mask.shape[:-1])
    except RuntimeError as err:
        raise ValueError(
            f"leading dims do not broadcast: robot {tuple(robot.shape)}, humans "
            f"{tuple(humans.shape)}, mask {tuple(mask.shape)}"
        ) from err
    n = humans.shape[-2]
    robot = robot.expand(*lead, ROBOT_FEATURES)
    mask = mask.expand(*lead, n)
    humans = humans.expand(*lead, n, HUMAN_FEATURES).masked_fill(~mask.unsqueeze(-1), 0.0)
    robot_node = torch.ones(*lead, 1, dtype=torch.bool, device=mask.device)
    visible = torch.cat((robot_node, mask), dim=-1)
    return robot, humans, mask, visible


def masked_softmax(logits: torch.Tensor, allowed: torch.Tensor) -> torch.Tensor:
    """Softmax over the last dim restricted to ``allowed`` entries; rows without any allowed
    entry are all zero (with zero gradients, no NaN)."""
    any_allowed = allowed.any(dim=-1, keepdim=True)
    fill = torch.where(
        any_allowed,
        torch.full_like(logits, float("-inf")),
        torch.zeros_like(logits),
    )
    weights = torch.softmax(torch.where(allowed, logits, fill), dim=-1)
    return weights * allowed.to(weights.dtype)


def fuse_map_features(
    embedding: torch.Tensor, map_feat: torch.Tensor | None, map_features: int
) -> torch.Tensor:
    """Concatenate ``map_feat [..., map_features]`` to the robot-node ``embedding [..., D]``.

    ``map_feat`` broadcasts to the embedding's leading dims (it may not widen them).

    Raises:
        ValueError: ``map_feat`` is missing while ``map_features > 0``, given while
            ``map_features == 0``, of another width, or of leading dims that do not broadcast.
    """
    if map_features == 0:
        if map_feat is not None:
            raise ValueError("map_feat given, but the network was built with map_features=0")
        return embedding
    if map_feat is None:
        raise ValueError(f"map_feat [..., {map_features}] is required (map_features > 0)")
    if map_feat.dim() < 1 or map_feat.shape[-1] != map_features:
        raise ValueError(f"map_feat: expected [..., {map_features}], got {tuple(map_feat.shape)}")
    lead = embedding.shape[:-1]
    try:
        ok = torch.broadcast_shapes(map_feat.shape[:-1], lead) == lead
    except RuntimeError:
        ok = False
    if not ok:
        raise ValueError(
            f"map_feat: leading dims {tuple(map_feat.shape[:-1])} do not match the graph "
            f"inputs' {tuple(lead)}"
        )
    return torch.cat((embedding, map_feat.expand(*lead, map_features)), dim=-1)


class NodeEmbedding(nn.Module):
    """The node features of the CrowdNav graphs: ``X = [w_r(robot); w_h(humans)]``, the
    robot's and the pedestrians' states embedded by their own MLPs (``[64, x_dim]``, ReLU
    after both layers, as RGL's and SG-D3QN's ``wr_dims`` / ``wh_dims``).

    Args:
        x_dim: width of the node features.
        hidden: hidden width of both MLPs.
    """

    def __init__(self, x_dim: int, hidden: int) -> None:
        super().__init__()
        self.w_r = mlp((ROBOT_FEATURES, hidden, x_dim), last_relu=True)
        self.w_h = mlp((HUMAN_FEATURES, hidden, x_dim), last_relu=True)

    def embed(
        self, robot: torch.Tensor, humans: torch.Tensor, mask: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """The node features ``X [L, N + 1, x_dim]`` (robot first) and the node mask
        ``visible [L, N + 1]``, ``L`` the broadcast leading dims (:func:`check_graph_inputs`)."""
        robot, humans, _, visible = check_graph_inputs(robot, humans, mask)
        x = torch.cat((self.w_r(robot).unsqueeze(-2), self.w_h(humans)), dim=-2)
        return x, visible


class RelationalGraph(NodeEmbedding):
    """RGL's relational graph (RGL ``graph_model.py`` class ``RGL``; notes 3.2).

    ``X = [w_r(robot); w_h(humans)]``, ``A = softmax(X W_a X^T)`` over the visible nodes (an
    embedded-Gaussian similarity), then two GCN layers with one adjacency and RGL's skip
    connection: ``H1 = ReLU(A X W_1) + X``, ``H2 = ReLU(A H1 W_2) + H1``.

    ``W_a``, ``W_1``, ``W_2`` are bias-free ``x_dim x x_dim`` matrices initialised from
    ``N(0, 1)``, as RGL does (``torch.randn``).

    Args:
        cfg: sizes (default :class:`RGLNetConfig`).
    """

    def __init__(self, cfg: RGLNetConfig | None = None) -> None:
        cfg = cfg or RGLNetConfig()
        super().__init__(cfg.x_dim, cfg.embed_hidden)
        self.cfg = cfg
        d = cfg.x_dim
        self.w_a = nn.Parameter(torch.randn(d, d))
        self.w1 = nn.Parameter(torch.randn(d, d))
        self.w2 = nn.Parameter(torch.randn(d, d))

    def adjacency(self, x: torch.Tensor, visible: torch.Tensor) -> torch.Tensor:
        """``A [L, N + 1, N + 1]``: row ``i`` of a visible node is ``softmax_j(x_i W_a x_j)`` over
        the visible ``j`` (it sums to 1); rows of masked nodes and columns of masked nodes are 0."""
        logits = (x @ self.w_a) @ x.transpose(-1, -2)
        allowed = visible.unsqueeze(-1) & visible.unsqueeze(-2)
        return masked_softmax(logits, allowed)

    def forward(
        self, robot: torch.Tensor, humans: torch.Tensor, mask: torch.Tensor
    ) -> torch.Tensor:
        """``robot [..., 9]``, ``humans [..., N, 5]``, ``mask [..., N]`` -> node embeddings
        ``H [..., N + 1, x_dim]`` (robot node first; masked pedestrians' nodes are zero)."""
        x, visible = self.embed(robot, humans, mask)
        a = self.adjacency(x, visible)
        h1 = torch.relu(a @ x @ self.w1)
        if self.cfg.skip_connection:
            h1 = h1 + x
        h2 = torch.relu(a @ h1 @ self.w2)
        if self.cfg.skip_connection:
            h2 = h2 + h1
        return h2 * visible.unsqueeze(-1).to(h2.dtype)


class RGLValueNet(nn.Module):
    """RGL's value network (RGL ``value_estimator.py``): :class:`RelationalGraph`, then an MLP on
    the robot node's embedding (concatenated with ``map_feat`` for the -l/-g variants):
    ``x_dim + map_features -> 32 -> 100 -> 100 -> 1`` with the default
    :attr:`RGLNetConfig.value_hidden`.

    Args:
        cfg: sizes (default :class:`RGLNetConfig`).
        map_features: width of the map encoder's vector fused at the robot node (0: none).
    """

    def __init__(self, cfg: RGLNetConfig | None = None, map_features: int = 0) -> None:
        super().__init__()
        if map_features < 0:
            raise ValueError(f"map_features: expected >= 0, got {map_features}")
        self.cfg = cfg = cfg or RGLNetConfig()
        self.map_features = int(map_features)
        self.graph = RelationalGraph(cfg)
        self.value = mlp((cfg.x_dim + self.map_features, *cfg.value_hidden, 1))

    def forward(
        self,
        robot: torch.Tensor,
        humans: torch.Tensor,
        mask: torch.Tensor,
        map_feat: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """``robot [..., 9]``, ``humans [..., N, 5]``, ``mask [..., N]``, ``map_feat
        [..., map_features]`` (only when ``map_features > 0``) -> values ``[...]``."""
        z = self.graph(robot, humans, mask)[..., 0, :]
        z = fuse_map_features(z, map_feat, self.map_features)
        return self.value(z).squeeze(-1)


class GraphStatePredictor(nn.Module):
    """A learned state predictor: a graph model of its own and a motion head
    ``x_dim -> 64 -> 5`` applied to every pedestrian node (RGL ``state_predictor.py`` with
    ``share_graph_model = False``; SG-D3QN keeps it with its graph attention network).

    Like RGL (``human_motion_predictor(state_embedding)[:, 1:, :]``, trained with an MSE against
    the observed next human states), the head outputs each pedestrian's next 5-d state
    (px, py, vx, vy, radius) itself, not a change to the current one.

    Args:
        graph: ``(robot, humans, mask) -> [..., N + 1, x_dim]`` node embeddings.
        x_dim: their width.
        motion_hidden: hidden widths of the motion head.
    """

    def __init__(self, graph: nn.Module, x_dim: int, motion_hidden: tuple[int, ...]) -> None:
        super().__init__()
        self.graph = graph
        self.motion = mlp((x_dim, *motion_hidden, HUMAN_FEATURES))

    def forward(
        self, robot: torch.Tensor, humans: torch.Tensor, mask: torch.Tensor
    ) -> torch.Tensor:
        """``robot [..., 9]``, ``humans [..., N, 5]``, ``mask [..., N]`` -> the predicted next
        states ``[..., N, 5]``; the masked slots are zeros."""
        pred = self.motion(self.graph(robot, humans, mask)[..., 1:, :])
        vis = mask.expand(pred.shape[:-1]).unsqueeze(-1)
        return torch.where(vis, pred, torch.zeros_like(pred))


class RGLStatePredictor(GraphStatePredictor):
    """RGL's learned state predictor: :class:`GraphStatePredictor` with its own
    :class:`RelationalGraph`.

    Args:
        cfg: sizes (default :class:`RGLNetConfig`).
    """

    def __init__(self, cfg: RGLNetConfig | None = None) -> None:
        cfg = cfg or RGLNetConfig()
        super().__init__(RelationalGraph(cfg), cfg.x_dim, cfg.motion_hidden)
        self.cfg = cfg


# ------------------------------------------------------------------------------ planning
def _values(pol: Any, x: Any, mf: torch.Tensor | None, env: np.ndarray) -> np.ndarray:
    """``(B, A)`` the value network on the children of an expansion ``x``."""
    b, a = x.robot.shape[:2]
    m = x.mask[:, None].expand(b, a, x.mask.shape[-1])
    v = pol.model.evaluate(x.robot, x.humans, m, None if mf is None else mf[env])
    return v.numpy().astype(np.float64)


def _one_step(pol: Any, x: Any, v: np.ndarray) -> np.ndarray:
    """``r + g V(s')`` of every action (no bootstrap on terminal steps; ``-inf`` for the
    actions left out)."""
    q = x.reward + pol.gamma_step * np.where(x.terminal, 0.0, v)
    return np.where(pol.allowed(x), q, -np.inf)


def v_planning(
    pol: Any, state: Any, nodes: Any, v_nodes: np.ndarray, depth: int, width: int,
    mf: torch.Tensor | None,
) -> np.ndarray:  # fmt: skip
    """RGL's ``V_planning(s, d, w)`` of ``B`` nodes (``model_predictive_rl.py``): ``V(s)`` at
    depth 1, else ``V(s) / d + (d - 1) / d * max_a (r + g V_planning(s_a, d - 1, w))`` over the
    ``w`` actions of best one-step value (action clipping)."""
    if depth <= 1:
        return v_nodes
    x = pol.expand(state, nodes)
    v = _values(pol, x, mf, nodes.env)
    pick = top_actions(_one_step(pol, x, v), width)
    rows = np.arange(len(nodes.env))[:, None]
    child = pol.children(nodes, x, pick)
    vc = v_planning(pol, state, child, v[rows, pick].reshape(-1), depth - 1, width, mf)
    vc = vc.reshape(pick.shape)
    ret = x.reward[rows, pick] + pol.gamma_step * np.where(x.terminal[rows, pick], 0.0, vc)
    ret = np.where(pol.allowed(x)[rows, pick], ret, -np.inf)
    return v_nodes / depth + (depth - 1) / depth * ret.max(axis=1)


def plan(pol: Any, state: Any, root: Any, x: Any, mf: torch.Tensor | None) -> np.ndarray:
    """RGL's decision (``model_predictive_rl.py`` ``predict``): every action's one-step value
    ``r + g V(s_a)`` (the reward of the transition against the state predictor's pedestrians),
    the best ``w`` kept (action clipping), each scored ``r + g V_planning(s_a, d, w)``;
    ``(E, A)`` scores, ``-inf`` for the actions not kept. Depth 1 is the one-step lookahead
    over every action. ``x``: the root's expansion (:meth:`GraphPolicy.expand`)."""
    d, w = pol.cfg.depth, pol.cfg.width
    v = _values(pol, x, mf, root.env)
    one = _one_step(pol, x, v)
    if d <= 1:
        return one
    pick = top_actions(one, w)
    rows = np.arange(len(root.env))[:, None]
    child = pol.children(root, x, pick)
    vp = v_planning(pol, state, child, v[rows, pick].reshape(-1), d, w, mf).reshape(pick.shape)
    q = np.full_like(one, -np.inf)
    ret = x.reward[rows, pick] + pol.gamma_step * np.where(x.terminal[rows, pick], 0.0, vp)
    q[rows, pick] = np.where(np.isfinite(one[rows, pick]), ret, -np.inf)
    return q


def bootstrap(model: Any, target: Any, nb: dict[str, Any]) -> torch.Tensor:
    """The TD target's bootstrap: the target network's value of the n-th next state."""
    mf = target.encode_map(nb["maps"], nb["goal_rel"])
    return target.evaluate(nb["robot"], nb["humans"], nb["mask"], mf)
