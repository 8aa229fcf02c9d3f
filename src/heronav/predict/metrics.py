"""ADE / FDE and the constant-velocity baseline (ETH/UCY protocol, notes/stgcn.md section 2.7)."""

from __future__ import annotations

import torch


def displacement_errors(pred: torch.Tensor, gt: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Average and final displacement error per trajectory.

    Args:
        pred: ``[..., T, 2]`` predicted positions.
        gt: ``[..., T, 2]`` ground-truth positions (broadcastable against ``pred``).

    Returns:
        ``(ade, fde)`` each ``[...]``: mean over steps of the Euclidean error, and the error at
        the last step.
    """
    err = torch.linalg.vector_norm(pred - gt, dim=-1)
    return err.mean(dim=-1), err[..., -1]


def best_of_k(samples: torch.Tensor, gt: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-trajectory best-of-K: min ADE and, separately, min FDE over the K samples.

    Args:
        samples: ``[K, ..., T, 2]``.
        gt: ``[..., T, 2]``.

    Returns:
        ``(min_ade, min_fde)`` each ``[...]`` (the two minima may come from different samples,
        as in Social-GAN / Social-STGCNN).
    """
    ade, fde = displacement_errors(samples, gt.unsqueeze(0))
    return ade.min(dim=0).values, fde.min(dim=0).values


def constant_velocity(obs: torch.Tensor, pred_len: int) -> torch.Tensor:
    """Constant-velocity prediction: the last observed displacement, repeated.

    Args:
        obs: ``[..., T_obs, 2]`` observed positions (T_obs >= 2).
        pred_len: number of future steps.

    Returns:
        ``[..., pred_len, 2]``.
    """
    v = obs[..., -1, :] - obs[..., -2, :]
    steps = torch.arange(1, pred_len + 1, dtype=obs.dtype, device=obs.device)
    return obs[..., -1:, :] + steps[:, None] * v.unsqueeze(-2)
