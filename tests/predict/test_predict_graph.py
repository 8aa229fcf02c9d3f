import math

import pytest
import torch

from heronav.predict.graph import edge_weights, normalize_adjacency


def test_normalized_adjacency_matches_hand_computation():
    # three pedestrians on a line: 0 at x=0, 1 at x=1, 2 at x=3
    pos = torch.tensor([[0.0, 0.0], [1.0, 0.0], [3.0, 0.0]])
    a = edge_weights(pos, kernel="inverse_distance")
    expected_a = torch.tensor([[0, 1, 1 / 3], [1, 0, 1 / 2], [1 / 3, 1 / 2, 0]])
    assert torch.allclose(a, expected_a)
    # A + I row sums: 7/3, 5/2, 11/6
    d = [7 / 3, 5 / 2, 11 / 6]
    a_hat = expected_a + torch.eye(3)
    by_hand = torch.tensor(
        [[a_hat[i, j].item() / math.sqrt(d[i] * d[j]) for j in range(3)] for i in range(3)]
    )
    got = normalize_adjacency(a)
    assert torch.allclose(got, by_hand, atol=1e-6)
    assert got[0, 0].item() == pytest.approx(3 / 7)
    assert got[0, 1].item() == pytest.approx(1 / math.sqrt(7 / 3 * 5 / 2))


def test_gaussian_and_binary_kernels_and_mask():
    pos = torch.tensor([[0.0, 0.0], [0.0, 2.0], [0.0, 0.5]])
    g = edge_weights(pos, kernel="gaussian", scale_m=1.0)
    assert g[0, 1].item() == pytest.approx(math.exp(-2.0))
    b = edge_weights(pos, kernel="binary", scale_m=1.0)
    assert b.tolist() == [[0, 0, 1], [0, 0, 0], [1, 0, 0]]
    m = edge_weights(pos, mask=torch.tensor([True, True, False]))
    assert m[0, 2].item() == 0.0 and m[2, 0].item() == 0.0 and m[0, 1].item() == 0.5
    # an isolated (masked) node keeps only its self-loop
    n = normalize_adjacency(m)
    assert n[2].tolist() == [0.0, 0.0, 1.0]


def test_min_distance_clamps_inverse_kernel():
    pos = torch.tensor([[0.0, 0.0], [0.0, 0.0]])
    a = edge_weights(pos, kernel="inverse_distance", min_distance_m=0.1)
    assert a[0, 1].item() == pytest.approx(10.0)


def test_unknown_kernel_raises():
    with pytest.raises(ValueError, match="expected one of"):
        edge_weights(torch.zeros(2, 2), kernel="cosine")
