"""Spatial graph of the STGCN: edge weights and the normalisation of Eq. 5 (paper section 5.1).

One graph per observed time step over the pedestrians of a scene. The normalised adjacency
``D^-1/2 (A + I) D^-1/2`` is what every GCN layer multiplies its node features by.
"""

from __future__ import annotations

import torch

from heronav.predict.config import ADJACENCY_KERNELS


def edge_weights(
    positions: torch.Tensor,
    *,
    kernel: str = "inverse_distance",
    scale_m: float = 1.0,
    min_distance_m: float = 0.1,
    mask: torch.Tensor | None = None,
) -> torch.Tensor:
    """Weighted adjacency ``A`` (zero diagonal) between the nodes of each graph.

    Args:
        positions: ``[..., N, 2]`` node coordinates (metres). For ``kernel="velocity"`` pass the
            per-step displacements instead (Social-STGCNN's kernel).
        kernel: ``"inverse_distance"`` ``a_ij = 1 / max(d_ij, min_distance_m)``;
            ``"gaussian"`` ``exp(-d_ij^2 / (2 scale_m^2))``; ``"binary"`` ``d_ij <= scale_m``;
            ``"velocity"`` like ``"inverse_distance"`` on the inputs given (displacements).
        scale_m: Gaussian sigma or binary radius.
        min_distance_m: lower clamp of ``d_ij`` for the inverse kernels.
        mask: optional ``[..., N]`` bool, False for padding nodes (no edges to or from them).

    Returns:
        ``[..., N, N]`` non-negative symmetric weights with a zero diagonal.
    """
    if kernel not in ADJACENCY_KERNELS:
        raise ValueError(f"adjacency kernel {kernel!r}: expected one of {ADJACENCY_KERNELS}")
    diff = positions.unsqueeze(-2) - positions.unsqueeze(-3)
    dist = torch.linalg.vector_norm(diff, dim=-1)
    if kernel in ("inverse_distance", "velocity"):
        a = 1.0 / dist.clamp_min(min_distance_m)
    elif kernel == "gaussian":
        a = torch.exp(-(dist * dist) / (2.0 * scale_m * scale_m))
    else:
        a = (dist <= scale_m).to(positions.dtype)
    n = positions.shape[-2]
    eye = torch.eye(n, dtype=torch.bool, device=positions.device)
    a = a.masked_fill(eye, 0.0)
    if mask is not None:
        m = mask.to(a.dtype)
        a = a * m.unsqueeze(-1) * m.unsqueeze(-2)
    return a


def normalize_adjacency(a: torch.Tensor) -> torch.Tensor:
    """Kipf normalisation of Eq. 5: ``D^-1/2 (A + I) D^-1/2`` with ``D = diag(rowsum(A + I))``.

    Args:
        a: ``[..., N, N]`` non-negative weights with a zero diagonal.

    Returns:
        ``[..., N, N]``; every entry is in ``[0, 1]`` and an isolated node maps to itself.
    """
    n = a.shape[-1]
    a_hat = a + torch.eye(n, dtype=a.dtype, device=a.device)
    d_inv_sqrt = a_hat.sum(dim=-1).rsqrt()
    return a_hat * d_inv_sqrt.unsqueeze(-1) * d_inv_sqrt.unsqueeze(-2)
