import numpy as np
import pytest
import torch

from heronav.predict.windows import (
    TrajectoryWindows,
    batch_indices,
    collate,
    rotate_batch,
    scale_batch,
)


def _windows(sizes):
    out = []
    for k, n in enumerate(sizes):
        obs = np.full((n, 8, 2), float(k), np.float32)
        fut = np.full((n, 12, 2), float(k) + 0.5, np.float32)
        out.append((obs, fut))
    return out


def test_from_windows_concat_and_window_access():
    a = TrajectoryWindows.from_windows(_windows([2, 3]), name="a")
    b = TrajectoryWindows.from_windows(_windows([4]), name="b")
    c = TrajectoryWindows.concat([a, b], name="ab")
    assert len(c) == 3 and c.num_pedestrians == 9 and c.sizes.tolist() == [2, 3, 4]
    obs, fut = c.window(2)
    assert obs.shape == (4, 8, 2) and float(obs[0, 0, 0]) == 0.0 and float(fut[0, 0, 0]) == 0.5


def test_bad_shapes_and_offsets_raise():
    with pytest.raises(ValueError, match=r"expected \[P, obs_len, 2\]"):
        TrajectoryWindows(np.zeros((3, 8, 3)), np.zeros((3, 12, 2)), np.array([0, 3]))
    with pytest.raises(ValueError, match="offsets"):
        TrajectoryWindows(np.zeros((3, 8, 2)), np.zeros((3, 12, 2)), np.array([0, 2]))
    with pytest.raises(ValueError, match="no windows"):
        TrajectoryWindows.from_windows([])


def test_batches_cover_every_window_once_and_pad_with_mask():
    d = TrajectoryWindows.from_windows(_windows([5, 2, 7, 3, 2, 6, 4]))
    rng = np.random.default_rng(0)
    batches = list(batch_indices(d, 3, rng))
    assert sorted(np.concatenate(batches).tolist()) == list(range(7))
    b = collate(d, np.array([1, 2]))
    assert b.obs.shape == (2, 7, 8, 2) and b.mask.sum(1).tolist() == [2, 7]
    assert float(b.obs[0, 2:].abs().sum()) == 0.0


def test_rotation_and_scale_keep_shapes_and_act_per_window():
    d = TrajectoryWindows.from_windows(_windows([2, 2]))
    b = collate(d, np.array([0, 1]))
    b.obs[..., 0] += 1.0  # so window 0 is not at the origin
    rng = np.random.default_rng(1)
    r = rotate_batch(b, rng)
    assert torch.allclose(r.obs.norm(dim=-1), b.obs.norm(dim=-1), atol=1e-5)
    s = scale_batch(b, rng, 0.5, 2.0)
    f = s.obs[..., 0, 0, 0] / b.obs[..., 0, 0, 0]
    assert ((f >= 0.5) & (f <= 2.0)).all() and torch.allclose(
        s.future / b.future, f[:, None, None, None].expand_as(b.future)
    )
    with pytest.raises(ValueError, match="scale range"):
        scale_batch(b, rng, 0.0, 1.0)
