import numpy as np
import pytest
import torch

from heronav.predict.model import STGCN
from heronav.predict.predictor import SHIPPED, Predictor, weights_path


def _history(n: int) -> np.ndarray:
    t = np.arange(8, dtype=np.float32)[None, :, None]
    v = np.linspace(-0.5, 0.5, 2 * n, dtype=np.float32).reshape(n, 1, 2)
    return (v * t + np.arange(n, dtype=np.float32)[:, None, None]).astype(np.float32)


def test_predict_and_sample_shapes_and_determinism():
    torch.manual_seed(0)
    p = Predictor(STGCN())
    h = _history(6)
    mean = p.predict(h)
    assert mean.shape == (6, 12, 2)
    s1 = p.sample(h, 20, np.random.default_rng(3))
    s2 = p.sample(h, 20, np.random.default_rng(3))
    assert s1.shape == (20, 6, 12, 2) and np.array_equal(s1, s2)
    assert not np.array_equal(s1, p.sample(h, 20, np.random.default_rng(4)))
    # the sample mean approaches the most-likely trajectory
    big = p.sample(h, 4000, np.random.default_rng(0))
    assert np.abs(big.mean(0) - mean).max() < 0.15 * np.abs(mean - h[:, -1:]).max() + 0.05
    assert p.distribution(h).shape == (6, 12, 5)
    assert p.predict(np.zeros((0, 8, 2))).shape == (0, 12, 2)


def test_bad_history_raises():
    p = Predictor(STGCN())
    with pytest.raises(ValueError, match=r"expected \[N, 8, 2\]"):
        p.predict(np.zeros((3, 5, 2)))
    with pytest.raises(ValueError, match="non-finite"):
        p.predict(np.full((1, 8, 2), np.nan))
    with pytest.raises(ValueError, match="unknown weights"):
        weights_path("zara3")


@pytest.mark.parametrize("scene", SHIPPED)
def test_shipped_weights_load_and_are_small(scene):
    path = weights_path(scene)
    assert path.stat().st_size < 400_000
    blob = torch.load(path, weights_only=True)
    assert blob["meta"]["test_scene"] == scene and blob["meta"]["dataset"] == "eth_ucy"
    p = Predictor.load(scene)
    h = _history(4)
    out = p.predict(h)
    # a straight walker keeps going roughly straight and forward
    step = h[0, -1] - h[0, -2]
    assert np.dot(out[0, -1] - h[0, -1], step) > 0


def test_importing_heronav_does_not_import_torch():
    import subprocess
    import sys

    code = (
        "import sys, heronav, heronav.predict, heronav.predict.cli; print('torch' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
    from heronav import predict

    assert predict.Predictor is Predictor


@pytest.mark.parametrize("n", [1, 2, 7, 50])
def test_compiled_predictor_equals_eager(n):
    torch.manual_seed(0)
    model = STGCN()
    h = _history(n)
    fast, eager = Predictor(model), Predictor(model, compiled=False)
    assert np.allclose(fast.predict(h), eager.predict(h), atol=1e-5)
    assert np.allclose(fast.distribution(h), eager.distribution(h), atol=1e-5)
