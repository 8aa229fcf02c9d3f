import numpy as np
import pytest
import torch

from heronav.predict.config import STGCNConfig
from heronav.predict.model import STGCN, TemporalLayer


def _scene(n: int, seed: int = 0) -> torch.Tensor:
    rng = np.random.default_rng(seed)
    start = rng.uniform(-4, 4, size=(n, 1, 2))
    vel = rng.normal(0, 0.4, size=(n, 1, 2))
    t = np.arange(8)[None, :, None]
    return torch.tensor(start + vel * t + rng.normal(0, 0.02, (n, 8, 2)), dtype=torch.float32)


@pytest.mark.parametrize("adjacency", ["inverse_distance", "gaussian", "binary", "velocity"])
def test_permuting_pedestrians_permutes_predictions(adjacency):
    torch.manual_seed(0)
    model = STGCN(STGCNConfig(adjacency=adjacency, adjacency_scale_m=20.0)).eval()
    obs = _scene(7)
    perm = torch.tensor([3, 0, 6, 1, 5, 2, 4])
    with torch.no_grad():
        out = model(obs[None])[0]
        out_p = model(obs[perm][None])[0]
    assert torch.allclose(out_p, out[perm], atol=1e-5)
    # the graph matters: another pedestrian's motion changes pedestrian 0's prediction
    moved = obs.clone()
    moved[1, :, 0] += 0.1 * torch.arange(8.0)
    with torch.no_grad():
        assert not torch.allclose(model(moved[None])[0, 0], out[0], atol=1e-4)


def test_padding_does_not_change_real_pedestrians():
    torch.manual_seed(0)
    model = STGCN().eval()
    obs = _scene(4)
    padded = torch.cat((obs, torch.zeros(3, 8, 2)))[None]
    mask = torch.tensor([[True] * 4 + [False] * 3])
    with torch.no_grad():
        assert torch.allclose(model(padded, mask)[0, :4], model(obs[None])[0], atol=1e-5)


def test_output_is_a_valid_gaussian_and_translation_invariant():
    torch.manual_seed(0)
    model = STGCN().eval()
    obs = _scene(5)
    with torch.no_grad():
        out = model(obs[None])
        shifted = model(obs[None] + torch.tensor([10.0, -3.0]))
    assert out.shape == (1, 5, 12, 5)
    assert (out[..., 2:4] > 0).all() and (out[..., 4].abs() < 1).all()
    assert torch.allclose(out, shifted, atol=1e-4)


def test_wrong_history_length_and_bad_config():
    with pytest.raises(ValueError, match="expected obs_len=8"):
        STGCN()(torch.zeros(1, 2, 6, 2))
    with pytest.raises(ValueError, match="adjacency"):
        STGCNConfig(adjacency="knn")
    with pytest.raises(ValueError, match="unknown key"):
        STGCNConfig.from_dict({"hiden": 3})


def test_temporal_layer_equals_causal_dilated_conv1d():
    torch.manual_seed(0)
    layer = TemporalLayer(6, kernel=3, dilation=2)
    h = torch.randn(4, 8, 6)  # [M, T, C]
    ref = torch.nn.functional.conv1d(
        torch.nn.functional.pad(h.transpose(1, 2), (4, 0)),
        layer.conv.weight,
        layer.conv.bias,
        dilation=2,
    )
    expected = torch.relu(ref).transpose(1, 2) + h
    assert torch.allclose(layer(h), expected, atol=1e-6)
    # causality: changing the last step leaves earlier outputs unchanged
    h2 = h.clone()
    h2[:, -1] += 1.0
    assert torch.allclose(layer(h2)[:, :-1], layer(h)[:, :-1])
