"""The RE3 intrinsic reward of the IR-RE3 baseline (Martinez-Baselga et al. 2023, "Improving
robot navigation in crowded environments using intrinsic rewards"; notes ``baselines.md`` 3.4,
4.4), as a pure torch module and function.

* :class:`RandomEncoder`: a fixed, never-trained encoder, as in
  ``dmartinezbaselga/intrinsic-rewards-navigation`` ``crowd_nav/policy/random_encoder.py`` for
  ``tree_search_rl``: an SG-D3QN :class:`~heronav.policies.sg_d3qn.GraphAttention` (robot node)
  -> Linear(32, 256) -> ReLU -> Linear(256, 128).
* :func:`re3_intrinsic_reward`: the textbook RE3 reward (Seo et al. 2021, "State Entropy
  Maximization with Random Encoders for Efficient Exploration"),
  ``beta * log(1 + ||e_i - e_kNN(i)||)`` with the distance to the ``k``-th nearest neighbour
  within the batch.

IR's settings: ``k = 3``, ``beta = 0.1``, schedule "constant" (notes 3.4).
"""

from __future__ import annotations

from typing import Any

import torch
from torch import nn

from heronav.policies.sg_d3qn import GraphAttention, SGD3QNNetConfig

EMBED_DIM: int = 128
"""Width of the random embedding (IR ``embeds_dim``)."""

HIDDEN: int = 256
"""Hidden width of the projection after the graph (IR: Linear(X_dim, 256))."""


class RandomEncoder(nn.Module):
    """A fixed random encoder (IR ``RE3._encoder_net``): :class:`GraphAttention`'s robot-node
    embedding -> Linear(x_dim, 256) -> ReLU -> Linear(256, 128).

    Its parameters are drawn once at construction from ``seed`` (the global torch RNG is left
    as it was) and have ``requires_grad = False``: RE3 never trains it.

    Args:
        cfg: sizes of the graph (default :class:`SGD3QNNetConfig`; ``n_actions`` and the
            dueling and motion sizes are unused).
        seed: seed of the parameters; the same seed (and cfg) gives the same encoder.
        hidden: hidden width of the projection.
        embed_dim: width of the embedding.
    """

    def __init__(
        self,
        cfg: SGD3QNNetConfig | None = None,
        *,
        seed: int = 0,
        hidden: int = HIDDEN,
        embed_dim: int = EMBED_DIM,
    ) -> None:
        super().__init__()
        if hidden < 1 or embed_dim < 1:
            raise ValueError(f"hidden and embed_dim must be >= 1, got {hidden}, {embed_dim}")
        self.cfg = cfg = cfg or SGD3QNNetConfig()
        self.seed = int(seed)
        self.embed_dim = int(embed_dim)
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(self.seed)
            self.graph = GraphAttention(cfg)
            self.project = nn.Sequential(
                nn.Linear(cfg.x_dim, hidden), nn.ReLU(), nn.Linear(hidden, embed_dim)
            )
        self.requires_grad_(False)
        self.eval()

    def forward(
        self, robot: torch.Tensor, humans: torch.Tensor, mask: torch.Tensor
    ) -> torch.Tensor:
        """``robot [..., 9]``, ``humans [..., N, 5]``, ``mask [..., N]`` (the contract of
        :mod:`heronav.policies.rgl`) -> embeddings ``[..., embed_dim]``."""
        return self.project(self.graph(robot, humans, mask)[..., 0, :])


def re3_intrinsic_reward(embeddings: torch.Tensor, k: int = 3, beta: float = 0.1) -> torch.Tensor:
    """Textbook RE3 intrinsic reward (Seo et al. 2021): ``beta * log(1 + ||e_i - e_kNN(i)||)``.

    ``e_kNN(i)`` is the ``k``-th nearest neighbour of ``e_i`` in the batch (Euclidean), the point
    itself excluded (another point at distance 0, a duplicate, does count as a neighbour).

    This is deliberately the textbook form. IR's released code
    (``random_encoder.py`` ``compute_states_entropy``) returns
    ``dist.argsort(axis=-1)[:, :k][:, -1]``, the batch *index* of a neighbour rather than its
    distance, with the point itself counted as its own first neighbour, and then normalises it by
    a moving standard deviation (whose mean update is also off: ``mean + delta + n / N``) before
    ``beta * log(x / std + 1)``; that reward does not measure state novelty, so it is not
    reproduced here.

    Args:
        embeddings: ``[B, D]``, e.g. :class:`RandomEncoder` outputs of a batch of states.
        k: which nearest neighbour (IR: 3); needs ``B > k``.
        beta: scale of the reward (IR: 0.1, constant).

    Returns:
        ``[B]`` rewards, in the embeddings' dtype and device (no gradient is cut: detach the
        embeddings, or use a :class:`RandomEncoder`'s, for a reward without one).

    Raises:
        ValueError: ``embeddings`` is not 2-d, ``k < 1``, or the batch has no ``k``-th neighbour
            (``B <= k``).
    """
    if embeddings.dim() != 2:
        raise ValueError(f"embeddings: expected [B, D], got {tuple(embeddings.shape)}")
    if k < 1:
        raise ValueError(f"k: expected >= 1, got {k}")
    b = embeddings.shape[0]
    if b <= k:
        raise ValueError(f"re3_intrinsic_reward: a batch of {b} has no {k}-th nearest neighbour")
    dist = torch.cdist(embeddings, embeddings, compute_mode="donot_use_mm_for_euclid_dist")
    eye = torch.eye(b, dtype=torch.bool, device=embeddings.device)
    dist = dist.masked_fill(eye, float("inf"))
    kth = torch.kthvalue(dist, k, dim=-1).values
    return beta * torch.log1p(kth)


def intrinsic_reward(encoder: Any, nb: dict[str, Any], *, k: int, beta: float) -> torch.Tensor:
    """IR-RE3's intrinsic reward of a replay batch: :func:`re3_intrinsic_reward` of the fixed
    random encoder's embeddings of the batch's next states (in SG-D3QN's goal frame), added to
    the TD targets as IR adds it to the rewards of its batches."""
    from heronav.policies.graph_policy import goal_frame

    robot, humans = goal_frame(nb["robot"], nb["humans"])
    return re3_intrinsic_reward(encoder(robot, humans, nb["mask"]), k=k, beta=beta)
