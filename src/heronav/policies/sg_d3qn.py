"""The networks of the SG-D3QN baseline (Zhou et al. 2022, "Robot Navigation in a Crowd by
Integrating Deep Reinforcement Learning and Online Planning"; notes ``baselines.md`` 3.3, 4.3), as
pure torch modules.

Written from the architecture of ``nubot-nudt/SG-D3QN`` (``crowd_nav/policy/graph_model.py``
class ``GAT_RL`` and ``GraphAttentionLayer``, ``helpers.py`` ``DuelingDQN``,
``value_estimator.py`` ``DQNNetwork``, ``state_predictor.py``) with the settings of its
``configs/icra_benchmark/ts_separate.py``: ``X_dim = 32``, ``skip_connection = True``, a state
predictor with its own graph (``share_graph_model = False``).

* :class:`GraphAttention`: node embeddings ``w_r`` (9 -> 64 -> 32) and ``w_h`` (5 -> 64 -> 32),
  both ending in a ReLU; two graph-attention layers whose scores are an MLP of the concatenated
  pair ``[x_i, x_j]`` (64 -> 64 -> 1) through ``LeakyReLU(0.04)``, softmax over the neighbours
  of the adjacency (all ones, except that pedestrian nodes do not aggregate from the robot node),
  ``H_{l+1} = softmax(e) H_l`` (no weight matrix: the layer only mixes); output ``H1 + H2 + X``.
* :class:`DuelingQNet`: the graph, then the dueling head on the robot node
  (``DQNNetwork``/``DuelingDQN``).
* :class:`SGD3QNStatePredictor`: a second graph and a motion head 32 -> 64 -> 5 on every
  pedestrian node.

Tensor contract and masking as in :mod:`heronav.policies.rgl` (``robot [..., 9]``,
``humans [..., N, 5]``, ``mask [..., N]`` bool, broadcasting leading dims, ``N`` may be 0): a
masked pedestrian is no node (its inputs zeroed, its column out of every softmax, its node zero
in the output). SG-D3QN feeds goal-aligned states (notes 3.3); the networks do not transform
frames.

Cost: the pairwise scoring MLP is evaluated on ``(N + 1)^2`` pairs per graph, a hidden tensor
of ``[..., N + 1, N + 1, 64]``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from heronav.common.config import ConfigBase, ConfigError, bounded
from heronav.policies.graph_policy import top_actions
from heronav.policies.rgl import (
    GraphStatePredictor,
    NodeEmbedding,
    fuse_map_features,
    masked_softmax,
    mlp,
)

N_ACTIONS: int = 126
"""Size of the project's discrete action set (the Q head's output)."""


@dataclass(frozen=True)
class SGD3QNNetConfig(ConfigBase):
    """Sizes of the SG-D3QN networks (notes 3.3; SG-D3QN ``icra_benchmark/config.py``,
    ``ts_separate.py``, ``helpers.py``)."""

    x_dim: int = bounded(32, 1)
    """Width of the node embeddings and of both attention layers (SG-D3QN ``gcn.X_dim``)."""
    embed_hidden: int = bounded(64, 1)
    """Hidden width of the embeddings ``w_r`` and ``w_h`` (``wr_dims = wh_dims = [64, 32]``)."""
    score_hidden: int = bounded(64, 1)
    """Hidden width of the pair-scoring MLP ``[x_i, x_j] -> score`` (SG-D3QN: ``2 * X_dim``)."""
    leaky_slope: float = bounded(0.04, 0.0, 1.0)
    """Negative slope of the LeakyReLU applied to the pair scores."""
    skip_connection: bool = True
    """Output ``H1 + H2 + X`` (True, as ``ts_separate.py``) or ``H2`` alone."""
    dueling_width: int = bounded(128, 1)
    """Width of the dueling head's shared layers and of both streams' hidden layer."""
    n_actions: int = bounded(N_ACTIONS, 1)
    """Actions of the Q head (the project's action set: 126)."""
    motion_hidden: tuple[int, ...] = (64,)
    """Hidden widths of the state predictor's motion head (``motion_predictor_dims = [64, 5]``)."""

    def _validate(self) -> None:
        if any(w < 1 for w in self.motion_hidden):
            raise ConfigError("SGD3QNNetConfig.motion_hidden: widths must be >= 1")


class _AttentionLayer(nn.Module):
    """One SG-D3QN ``GraphAttentionLayer``: ``e_ij = LeakyReLU(MLP([x_i, x_j]))``,
    ``h_i = sum_j softmax_j(e_ij) x_j`` over the allowed ``j``.

    The MLP's first linear map of the concatenated pair equals ``W_l x_i + W_r x_j + b``; it is
    computed per node and broadcast over the pairs (the same function, ``N + 1`` instead of
    ``(N + 1)^2`` products for that layer)."""

    def __init__(self, x_dim: int, hidden: int, slope: float) -> None:
        super().__init__()
        self.x_dim = x_dim
        self.slope = slope
        self.score = mlp((2 * x_dim, hidden, 1))

    def scores(self, x: torch.Tensor) -> torch.Tensor:
        """Raw pair scores ``[..., M, M]`` (row ``i`` = receiver, column ``j`` = sender)."""
        first, out = self.score[0], self.score[2]
        w_i, w_j = first.weight[:, : self.x_dim], first.weight[:, self.x_dim :]
        u = F.linear(x, w_i, first.bias)
        v = F.linear(x, w_j)
        hidden = torch.relu(u.unsqueeze(-2) + v.unsqueeze(-3))
        return out(hidden).squeeze(-1)

    def forward(self, x: torch.Tensor, allowed: torch.Tensor) -> torch.Tensor:
        e = F.leaky_relu(self.scores(x), self.slope)
        return masked_softmax(e, allowed) @ x


class GraphAttention(NodeEmbedding):
    """SG-D3QN's ``GAT_RL`` graph (notes 3.3).

    ``X = [w_r(robot); w_h(humans)]``; ``H1 = GAT_0(X)``, ``H2 = GAT_1(H1)``; output
    ``H1 + H2 + X`` (``skip_connection``) or ``H2``. The adjacency: node ``i`` aggregates from
    every visible node ``j`` (itself included), except that a pedestrian node does not aggregate
    from the robot node; masked pedestrians are no nodes.

    Args:
        cfg: sizes (default :class:`SGD3QNNetConfig`).
    """

    def __init__(self, cfg: SGD3QNNetConfig | None = None) -> None:
        cfg = cfg or SGD3QNNetConfig()
        super().__init__(cfg.x_dim, cfg.embed_hidden)
        self.cfg = cfg
        d = cfg.x_dim
        self.gat0 = _AttentionLayer(d, cfg.score_hidden, cfg.leaky_slope)
        self.gat1 = _AttentionLayer(d, cfg.score_hidden, cfg.leaky_slope)

    @staticmethod
    def adjacency(visible: torch.Tensor) -> torch.Tensor:
        """Allowed edges ``[L, N + 1, N + 1]`` bool (row ``i`` aggregates from column ``j``):
        both nodes visible, and not (``i`` a pedestrian and ``j`` the robot)."""
        m = visible.shape[-1]
        base = torch.ones(m, m, dtype=torch.bool, device=visible.device)
        base[1:, 0] = False
        return base & visible.unsqueeze(-1) & visible.unsqueeze(-2)

    def forward(
        self, robot: torch.Tensor, humans: torch.Tensor, mask: torch.Tensor
    ) -> torch.Tensor:
        """``robot [..., 9]``, ``humans [..., N, 5]``, ``mask [..., N]`` -> node embeddings
        ``[..., N + 1, x_dim]`` (robot node first; masked pedestrians' nodes are zero)."""
        x, visible = self.embed(robot, humans, mask)
        allowed = self.adjacency(visible)
        h1 = self.gat0(x, allowed)
        h2 = self.gat1(h1, allowed)
        out = h1 + h2 + x if self.cfg.skip_connection else h2
        return out * visible.unsqueeze(-1).to(out.dtype)


class DuelingQNet(nn.Module):
    """SG-D3QN's Q network (``DQNNetwork`` with ``DuelingDQN``; notes 3.3).

    The robot node's embedding of :class:`GraphAttention` (concatenated with ``map_feat`` for the
    -l/-g variants) -> 128 -> 128 (ReLU each); value stream 128 -> 128 -> 1, advantage stream
    128 -> 128 -> ``n_actions``; ``Q = V + A - mean_a(A)``.

    SG-D3QN's ``DuelingDQN`` subtracts ``advantages.mean()``, the mean over the whole batch
    tensor (all samples and actions), so one sample's Q depends on the others in its batch; this
    module takes the mean over each sample's actions, as the dueling architecture defines it
    (Wang et al. 2016, Eq. 9), so that one sample's Q does not depend on its batch.

    Args:
        cfg: sizes (default :class:`SGD3QNNetConfig`; ``cfg.n_actions`` outputs).
        map_features: width of the map encoder's vector fused at the robot node (0: none).
    """

    def __init__(self, cfg: SGD3QNNetConfig | None = None, map_features: int = 0) -> None:
        super().__init__()
        if map_features < 0:
            raise ValueError(f"map_features: expected >= 0, got {map_features}")
        self.cfg = cfg = cfg or SGD3QNNetConfig()
        self.map_features = int(map_features)
        w = cfg.dueling_width
        self.graph = GraphAttention(cfg)
        self.features = mlp((cfg.x_dim + self.map_features, w, w), last_relu=True)
        self.value_stream = mlp((w, w, 1))
        self.advantage_stream = mlp((w, w, cfg.n_actions))

    def streams(
        self,
        robot: torch.Tensor,
        humans: torch.Tensor,
        mask: torch.Tensor,
        map_feat: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """The state value ``V [...]`` and the advantages ``A [..., n_actions]`` (before the
        mean is subtracted); inputs as :meth:`forward`."""
        z = self.graph(robot, humans, mask)[..., 0, :]
        f = self.features(fuse_map_features(z, map_feat, self.map_features))
        return self.value_stream(f).squeeze(-1), self.advantage_stream(f)

    def forward(
        self,
        robot: torch.Tensor,
        humans: torch.Tensor,
        mask: torch.Tensor,
        map_feat: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """``robot [..., 9]``, ``humans [..., N, 5]``, ``mask [..., N]``, ``map_feat
        [..., map_features]`` (only when ``map_features > 0``) -> ``Q [..., n_actions]``."""
        v, a = self.streams(robot, humans, mask, map_feat)
        return v.unsqueeze(-1) + a - a.mean(dim=-1, keepdim=True)


class SGD3QNStatePredictor(GraphStatePredictor):
    """SG-D3QN's learned state predictor (``state_predictor.py``, ``share_graph_model = False``):
    :class:`~heronav.policies.rgl.GraphStatePredictor` with its own :class:`GraphAttention`
    (the next 5-d state itself, as SG-D3QN).

    Args:
        cfg: sizes (default :class:`SGD3QNNetConfig`).
    """

    def __init__(self, cfg: SGD3QNNetConfig | None = None) -> None:
        cfg = cfg or SGD3QNNetConfig()
        super().__init__(GraphAttention(cfg), cfg.x_dim, cfg.motion_hidden)
        self.cfg = cfg


# ------------------------------------------------------------------------------ planning
def _q(pol: Any, nodes: Any, mf: torch.Tensor | None) -> np.ndarray:
    """``(B, A)`` the Q network on ``B`` nodes."""
    q = pol.model.evaluate(
        nodes.robot, nodes.humans, nodes.mask, None if mf is None else mf[nodes.env]
    )
    return q.numpy().astype(np.float64)


def _scores(
    pol: Any, state: Any, nodes: Any, q: np.ndarray, depth: int, width: int,
    mf: torch.Tensor | None, x: Any = None,
) -> np.ndarray:  # fmt: skip
    """SG-D3QN's ``V_planning`` below a node set (``tree_searchrl.py``): the ``w`` actions of
    highest Q (of those left in), each scored ``(r + g V(s_a) + Q(s, a)) / 2`` with
    ``V(s_a)`` the best score one level down at half the width (``max_a Q`` at the last
    level), no bootstrap on terminal steps; ``(B, A)``, ``-inf`` for the others. ``x``: the
    nodes' expansion where it is known."""
    x = pol.expand(state, nodes) if x is None else x
    qm = np.where(pol.allowed(x), q, -np.inf)
    pick = top_actions(qm, width)
    rows = np.arange(len(nodes.env))[:, None]
    child = pol.children(nodes, x, pick)
    qc = _q(pol, child, mf)
    if depth <= 1:
        vc = qc.max(axis=1)
    else:
        vc = _scores(pol, state, child, qc, depth - 1, max(1, width // 2), mf).max(axis=1)
    vc = vc.reshape(pick.shape)
    ret = (x.reward[rows, pick] + pol.gamma_step * np.where(x.terminal[rows, pick], 0.0, vc)
           + q[rows, pick]) / 2  # fmt: skip
    out = np.full_like(q, -np.inf)
    out[rows, pick] = np.where(np.isfinite(qm[rows, pick]), ret, -np.inf)
    return out


def plan(pol: Any, state: Any, root: Any, x: Any, mf: torch.Tensor | None) -> np.ndarray:
    """SG-D3QN's online tree search from the observed states (depth ``d``, width ``w``
    halving per level; the reward of each predicted step is the env's own, against the state
    predictor's pedestrians): ``(E, A)`` scores, ``-inf`` outside the searched actions.
    ``x``: the root's expansion (:meth:`GraphPolicy.expand`)."""
    return _scores(pol, state, root, _q(pol, root, mf), pol.cfg.depth, pol.cfg.width, mf, x)


def bootstrap(model: Any, target: Any, nb: dict[str, Any]) -> torch.Tensor:
    """Double DQN: the target network's Q of the online network's best action in the n-th
    next state."""
    mf = model.encode_map(nb["maps"], nb["goal_rel"])
    best = model.evaluate(nb["robot"], nb["humans"], nb["mask"], mf).argmax(dim=1, keepdim=True)
    tmf = target.encode_map(nb["maps"], nb["goal_rel"])
    return target.evaluate(nb["robot"], nb["humans"], nb["mask"], tmf).gather(1, best)[:, 0]
