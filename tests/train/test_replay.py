"""Replay memory persistence: the filled slots round-trip, a mismatched file names its field."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from heronav.policies.hero_net import Candidates
from heronav.train.replay import ReplayBuffer

N, F, H = 3, 12, 4
SHAPES = {"n_humans": N, "human_features": F, "hidden": H, "map_shape": (16, 6, 6)}


def _filled(capacity: int, records: int) -> ReplayBuffer:
    buf = ReplayBuffer(capacity, **SHAPES)
    rng = np.random.default_rng(0)
    for _ in range(records):
        cur = Candidates(
            robot=torch.from_numpy(rng.normal(size=(1, 1, 8)).astype(np.float32)),
            humans=torch.from_numpy(rng.normal(size=(1, 1, N, F)).astype(np.float32)),
            node_pos=torch.from_numpy(rng.normal(size=(1, 1, N + 1, 2)).astype(np.float32)),
            mask=torch.from_numpy(rng.random((1, N)) < 0.5),
            offset=torch.zeros(1, 1, 2),
            angle=torch.from_numpy(rng.normal(size=(1, 1)).astype(np.float32)),
            goal_rel=torch.from_numpy(rng.normal(size=(1, 2)).astype(np.float32)),
            maps=None,
        )
        window = (rng.random((1, 16, 6, 6)) < 0.3).astype(np.uint8)
        i = buf.add(cur, 0, torch.from_numpy(rng.normal(size=(1, H)).astype(np.float32)), window)
        buf.set_transition(i, float(rng.normal()), bool(rng.random() < 0.1))
    return buf


def _same(a: ReplayBuffer, b: ReplayBuffer) -> None:
    n = len(a)
    assert len(b) == n and a.count == b.count
    for k in ("robot", "humans", "node_pos", "mask", "angle", "h_in", "maps", "reward", "gen"):
        assert np.array_equal(getattr(a, k)[:n], getattr(b, k)[:n]), k


def test_partly_filled_buffer_round_trips(tmp_path):
    buf = _filled(50, 17)
    buf.save(tmp_path / "r.npz")
    with np.load(tmp_path / "r.npz") as z:
        assert z["robot"].shape[0] == 17  # only the filled slots are written
    back = ReplayBuffer(50, **SHAPES)
    back.load(tmp_path / "r.npz")
    _same(buf, back)


def test_mismatched_file_names_the_field(tmp_path):
    _filled(50, 17).save(tmp_path / "r.npz")
    other = ReplayBuffer(50, **{**SHAPES, "n_humans": N + 1})  # one more pedestrian slot
    with pytest.raises(ValueError, match=r"r\.npz: field humans has shape"):
        other.load(tmp_path / "r.npz")
