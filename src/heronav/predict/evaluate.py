"""Scoring of a predictor on windows: best-of-K and most-likely ADE/FDE, constant velocity."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import torch

from heronav.predict.gaussian import bivariate_nll, sample_displacements, to_positions
from heronav.predict.metrics import best_of_k, constant_velocity, displacement_errors
from heronav.predict.model import STGCN
from heronav.predict.windows import TrajectoryWindows, batch_indices, collate


@dataclass(frozen=True)
class Scores:
    """Mean errors (metres) over all pedestrian-windows of a dataset."""

    ade: float
    """Best-of-K ADE (per pedestrian min over K samples)."""
    fde: float
    """Best-of-K FDE (per pedestrian min, taken separately from the ADE's)."""
    ade_ml: float
    """Most-likely (the Gaussian means) ADE."""
    fde_ml: float
    """Most-likely FDE."""
    ade_cv: float
    """Constant-velocity baseline ADE."""
    fde_cv: float
    """Constant-velocity baseline FDE."""
    nll: float
    """Mean NLL per pedestrian-step of the future displacements (nats)."""
    windows: int
    """Windows scored."""
    pedestrians: int
    """Pedestrian-windows scored."""
    samples: int
    """K."""

    def to_dict(self) -> dict[str, float | int]:
        """Plain dict."""
        return asdict(self)


def target_displacements(obs: torch.Tensor, future: torch.Tensor) -> torch.Tensor:
    """Future per-step displacements ``[..., Tp, 2]`` (the first from the last observation)."""
    prev = torch.cat((obs[..., -1:, :], future[..., :-1, :]), dim=-2)
    return future - prev


@torch.inference_mode()
def evaluate(
    model: STGCN,
    data: TrajectoryWindows,
    *,
    num_samples: int = 20,
    seed: int = 0,
    batch_windows: int = 64,
    shared_noise: bool = False,
) -> Scores:
    """Score ``model`` on ``data`` with the ETH/UCY protocol (notes/stgcn.md section 2.7).

    Args:
        model: the predictor (put in eval mode here).
        data: windows to score.
        num_samples: K of best-of-K.
        seed: seed of the sampling generator (the scores are deterministic given it).
        batch_windows: windows per forward pass.
        shared_noise: see :func:`heronav.predict.gaussian.sample_displacements`.
    """
    model.eval()
    gen = torch.Generator().manual_seed(seed)
    sums = np.zeros(7)
    count = 0
    for idx in batch_indices(data, batch_windows):
        b = collate(data, idx)
        params = model(b.obs, b.mask)
        m = b.mask
        last = b.obs[..., -1, :]
        samples = to_positions(
            sample_displacements(params, num_samples, generator=gen, shared_noise=shared_noise),
            last,
        )
        ade, fde = best_of_k(samples, b.future)
        ade_ml, fde_ml = displacement_errors(to_positions(params[..., :2], last), b.future)
        ade_cv, fde_cv = displacement_errors(constant_velocity(b.obs, b.future.shape[-2]), b.future)
        nll = bivariate_nll(params, target_displacements(b.obs, b.future)).mean(-1)
        vals = [ade, fde, ade_ml, fde_ml, ade_cv, fde_cv, nll]
        sums += np.array([float(v[m].sum()) for v in vals])
        count += int(m.sum())
    mean = sums / max(count, 1)
    return Scores(*[float(v) for v in mean], len(data), count, num_samples)
