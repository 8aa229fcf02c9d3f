import math

import numpy as np
import pytest
import torch

from heronav.predict.gaussian import bivariate_nll, sample_displacements, to_positions
from heronav.predict.metrics import best_of_k, constant_velocity, displacement_errors


def test_nll_matches_closed_form():
    params = torch.tensor([[0.5, -0.2, 0.3, 0.6, 0.4]], dtype=torch.float64)
    target = torch.tensor([[0.8, 0.1]], dtype=torch.float64)
    mx, my, sx, sy, r = 0.5, -0.2, 0.3, 0.6, 0.4
    dx, dy = (0.8 - mx) / sx, (0.1 - my) / sy
    z = dx * dx + dy * dy - 2 * r * dx * dy
    closed = math.log(2 * math.pi * sx * sy * math.sqrt(1 - r * r)) + z / (2 * (1 - r * r))
    assert bivariate_nll(params, target).item() == pytest.approx(closed, rel=1e-12)
    cov = torch.tensor([[sx * sx, r * sx * sy], [r * sx * sy, sy * sy]], dtype=torch.float64)
    ref = torch.distributions.MultivariateNormal(torch.tensor([mx, my], dtype=torch.float64), cov)
    assert bivariate_nll(params, target).item() == pytest.approx(-ref.log_prob(target).item())
    # standard normal at its mean: log(2 pi)
    std = torch.tensor([0.0, 0.0, 1.0, 1.0, 0.0])
    assert bivariate_nll(std, torch.zeros(2)).item() == pytest.approx(math.log(2 * math.pi))


def test_samples_have_the_requested_moments():
    params = torch.tensor([[[1.0, -2.0, 0.5, 2.0, -0.6]]])  # [1, T=1, 5]
    gen = torch.Generator().manual_seed(0)
    s = sample_displacements(params, 200_000, generator=gen).reshape(-1, 2).double()
    assert s.mean(0).tolist() == pytest.approx([1.0, -2.0], abs=0.02)
    c = torch.cov(s.T)
    assert c[0, 0].item() == pytest.approx(0.25, rel=0.02)
    assert c[1, 1].item() == pytest.approx(4.0, rel=0.02)
    assert (c[0, 1] / (0.5 * 2.0)).item() == pytest.approx(-0.6, abs=0.01)


def test_shared_noise_reuses_one_draw_per_trajectory():
    params = torch.tensor([[0.0, 0.0, 1.0, 1.0, 0.0]]).repeat(12, 1)
    gen = torch.Generator().manual_seed(1)
    s = sample_displacements(params, 4, generator=gen, shared_noise=True)
    assert s.shape == (4, 12, 2)
    assert torch.allclose(s, s[:, :1].expand_as(s))


def test_ade_fde_worked_example():
    gt = torch.tensor([[1.0, 0.0], [2.0, 0.0], [3.0, 0.0]])
    pred = torch.tensor([[1.0, 1.0], [2.0, 0.0], [6.0, 4.0]])  # errors 1, 0, 5
    ade, fde = displacement_errors(pred, gt)
    assert ade.item() == pytest.approx(2.0) and fde.item() == pytest.approx(5.0)
    other = torch.tensor([[1.0, 3.0], [2.0, 3.0], [3.0, 3.0]])  # errors 3, 3, 3
    mins = best_of_k(torch.stack([pred, other]), gt)
    # min ADE from the first sample (2.0), min FDE from the second (3.0)
    assert mins[0].item() == pytest.approx(2.0) and mins[1].item() == pytest.approx(3.0)


def test_constant_velocity_and_positions():
    obs = torch.tensor(np.array([[0.0, 0.0], [0.5, 0.0], [1.0, 0.25]], dtype=np.float32))
    cv = constant_velocity(obs, 2)
    assert cv.tolist() == [[1.5, 0.5], [2.0, 0.75]]
    pos = to_positions(torch.tensor([[1.0, 0.0], [0.0, 2.0]]), torch.tensor([1.0, 1.0]))
    assert pos.tolist() == [[2.0, 1.0], [2.0, 3.0]]
