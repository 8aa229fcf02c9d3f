"""Bivariate Gaussian output of the STGCN: NLL and sampling (paper section 5.1).

Parameters are stored last-axis ``(mu_x, mu_y, sigma_x, sigma_y, rho)``, over per-step
displacements; positions follow by cumulative sum from the last observed position.
"""

from __future__ import annotations

import math

import torch

RHO_LIMIT = 0.995
"""|rho| is kept below this so ``1 - rho^2`` stays away from 0."""


def bivariate_nll(params: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Negative log-likelihood of ``target`` under the bivariate normal ``params``.

    ``-log N = log(2 pi) + log sx + log sy + 0.5 log(1 - rho^2) + z / (2 (1 - rho^2))`` with
    ``z = (dx/sx)^2 + (dy/sy)^2 - 2 rho (dx/sx) (dy/sy)``.

    Args:
        params: ``[..., 5]`` ``(mu_x, mu_y, sigma_x, sigma_y, rho)`` with sigma > 0, |rho| < 1.
        target: ``[..., 2]``.

    Returns:
        ``[...]`` the NLL of each point (nats).
    """
    mx, my, sx, sy, rho = params.unbind(-1)
    nx = (target[..., 0] - mx) / sx
    ny = (target[..., 1] - my) / sy
    one_m = 1.0 - rho * rho
    z = nx * nx + ny * ny - 2.0 * rho * nx * ny
    return (
        math.log(2.0 * math.pi)
        + torch.log(sx)
        + torch.log(sy)
        + 0.5 * torch.log(one_m)
        + z / (2.0 * one_m)
    )


def sample_displacements(
    params: torch.Tensor,
    num_samples: int,
    *,
    generator: torch.Generator | None = None,
    shared_noise: bool = False,
) -> torch.Tensor:
    """Draw displacement samples from ``params`` ``[..., T, 5]``.

    Args:
        params: ``[..., T, 5]`` Gaussian parameters per future step.
        num_samples: K.
        generator: torch generator (determinism).
        shared_noise: False (default, the literature's protocol): every step is drawn
            independently. True: one standard-normal draw per trajectory is reused at every
            step, which gives smooth trajectories whose spread grows linearly with the horizon.

    Returns:
        ``[K, ..., T, 2]`` displacements.
    """
    shape = (num_samples, *params.shape[:-1], 2)
    if shared_noise:
        shape = (num_samples, *params.shape[:-2], 1, 2)
    z = torch.randn(shape, generator=generator, dtype=params.dtype, device=params.device)
    return displacements_from_noise(params, z)


def displacements_from_noise(params: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
    """Map standard-normal ``z`` ``[K, ..., T or 1, 2]`` to samples of ``params`` ``[..., T, 5]``.

    ``x = mu_x + sigma_x z1``, ``y = mu_y + sigma_y (rho z1 + sqrt(1 - rho^2) z2)``.
    """
    mx, my, sx, sy, rho = params.unbind(-1)
    z1, z2 = z[..., 0], z[..., 1]
    dx = mx + sx * z1
    dy = my + sy * (rho * z1 + torch.sqrt(1.0 - rho * rho) * z2)
    return torch.stack((dx, dy), dim=-1)


def to_positions(displacements: torch.Tensor, last_position: torch.Tensor) -> torch.Tensor:
    """Absolute positions from displacements ``[..., T, 2]`` and ``last_position`` ``[..., 2]``."""
    return last_position.unsqueeze(-2) + torch.cumsum(displacements, dim=-2)
