"""The window dataset interface shared by every trajectory source (ETH/UCY, simulated crowds).

A dataset is a list of windows. A window is one scene cut: the pedestrians present throughout
``obs_len + pred_len`` steps, with ``obs [N, obs_len, 2]`` observed and ``future [N, pred_len, 2]``
positions in metres, N >= 1 varying per window. Storage is flat: the pedestrian-windows of all
windows concatenated, plus CSR ``offsets`` (window ``w`` holds rows ``offsets[w]:offsets[w+1]``).

Any new source (for example HERO-Sim crowds, ``--dataset sim``) only has to build a
:class:`TrajectoryWindows` (``TrajectoryWindows.from_windows([(obs, future), ...])``); training and
evaluation take nothing else.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
import torch


@dataclass(frozen=True)
class TrajectoryWindows:
    """Windows of pedestrian trajectories (see the module docstring for the format).

    Attributes:
        obs: ``[P, obs_len, 2]`` float32 observed positions of all P pedestrian-windows.
        future: ``[P, pred_len, 2]`` float32 future positions.
        offsets: ``[W + 1]`` int64, window w is rows ``offsets[w]:offsets[w + 1]``.
        name: a label (for example ``"eth/test"``).
    """

    obs: np.ndarray
    future: np.ndarray
    offsets: np.ndarray
    name: str = ""

    def __post_init__(self) -> None:
        obs, fut, off = self.obs, self.future, self.offsets
        if obs.ndim != 3 or obs.shape[-1] != 2 or fut.ndim != 3 or fut.shape[-1] != 2:
            raise ValueError(
                f"TrajectoryWindows {self.name!r}: obs {obs.shape} / future {fut.shape}, "
                "expected [P, obs_len, 2] / [P, pred_len, 2]"
            )
        if obs.shape[0] != fut.shape[0]:
            raise ValueError(f"TrajectoryWindows {self.name!r}: obs and future row counts differ")
        if off.ndim != 1 or off[0] != 0 or off[-1] != obs.shape[0] or np.any(np.diff(off) < 1):
            raise ValueError(
                f"TrajectoryWindows {self.name!r}: offsets must start at 0, end at {obs.shape[0]}"
                " and increase strictly"
            )

    @classmethod
    def from_windows(
        cls, windows: Sequence[tuple[np.ndarray, np.ndarray]], name: str = ""
    ) -> TrajectoryWindows:
        """Build from ``[(obs [N, obs_len, 2], future [N, pred_len, 2]), ...]``."""
        if not windows:
            raise ValueError(f"TrajectoryWindows {name!r}: no windows")
        sizes = [len(o) for o, _ in windows]
        offsets = np.concatenate(([0], np.cumsum(sizes))).astype(np.int64)
        obs = np.concatenate([np.asarray(o, dtype=np.float32) for o, _ in windows])
        fut = np.concatenate([np.asarray(f, dtype=np.float32) for _, f in windows])
        return cls(obs, fut, offsets, name)

    @classmethod
    def concat(cls, parts: Sequence[TrajectoryWindows], name: str = "") -> TrajectoryWindows:
        """Concatenate datasets with the same window lengths."""
        obs = np.concatenate([p.obs for p in parts])
        fut = np.concatenate([p.future for p in parts])
        offs, base = [np.zeros(1, np.int64)], 0
        for p in parts:
            offs.append(p.offsets[1:] + base)
            base += p.num_pedestrians
        return cls(obs, fut, np.concatenate(offs), name)

    def __len__(self) -> int:
        return len(self.offsets) - 1

    @property
    def num_pedestrians(self) -> int:
        """Number of pedestrian-windows P."""
        return int(self.obs.shape[0])

    @property
    def sizes(self) -> np.ndarray:
        """Pedestrians per window ``[W]``."""
        return np.diff(self.offsets)

    def window(self, w: int) -> tuple[np.ndarray, np.ndarray]:
        """``(obs [N, obs_len, 2], future [N, pred_len, 2])`` of window ``w``."""
        a, b = self.offsets[w], self.offsets[w + 1]
        return self.obs[a:b], self.future[a:b]


@dataclass(frozen=True)
class Batch:
    """Padded batch of windows: ``obs [B, N, To, 2]``, ``future [B, N, Tp, 2]``, ``mask [B, N]``."""

    obs: torch.Tensor
    future: torch.Tensor
    mask: torch.Tensor


def collate(data: TrajectoryWindows, indices: Sequence[int] | np.ndarray) -> Batch:
    """Pad the windows ``indices`` of ``data`` to the largest pedestrian count among them."""
    idx = np.asarray(indices, dtype=np.int64)
    sizes = data.offsets[idx + 1] - data.offsets[idx]
    n = int(sizes.max())
    b = len(idx)
    obs = np.zeros((b, n, data.obs.shape[1], 2), np.float32)
    fut = np.zeros((b, n, data.future.shape[1], 2), np.float32)
    mask = np.zeros((b, n), bool)
    for i, w in enumerate(idx):
        a, e = data.offsets[w], data.offsets[w + 1]
        obs[i, : e - a] = data.obs[a:e]
        fut[i, : e - a] = data.future[a:e]
        mask[i, : e - a] = True
    return Batch(torch.from_numpy(obs), torch.from_numpy(fut), torch.from_numpy(mask))


def batch_indices(
    data: TrajectoryWindows,
    batch_windows: int,
    rng: np.random.Generator | None = None,
) -> Iterator[np.ndarray]:
    """Window indices per batch; windows of similar size are batched together to limit padding.

    With ``rng`` the order is shuffled (windows within size buckets, then batches); without it
    the order is deterministic (sorted by size).
    """
    w = len(data)
    sizes = data.sizes
    if rng is None:
        order = np.argsort(sizes, kind="stable")
    else:
        perm = rng.permutation(w)
        order = perm[np.argsort(sizes[perm], kind="stable")]
    batches = [order[i : i + batch_windows] for i in range(0, w, batch_windows)]
    if rng is not None:
        batches = [batches[i] for i in rng.permutation(len(batches))]
    yield from batches


def rotate_batch(batch: Batch, rng: np.random.Generator) -> Batch:
    """Rotate every window of ``batch`` by its own uniform random angle about the origin."""
    theta = rng.uniform(0.0, 2.0 * np.pi, size=batch.obs.shape[0])
    c, s = np.cos(theta), np.sin(theta)
    rot = torch.from_numpy(np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)).float()
    r = rot[:, None, None]  # [B, 1, 1, 2, 2]
    obs = (r @ batch.obs.unsqueeze(-1)).squeeze(-1)
    fut = (r @ batch.future.unsqueeze(-1)).squeeze(-1)
    return Batch(obs, fut, batch.mask)


def scale_batch(batch: Batch, rng: np.random.Generator, low: float, high: float) -> Batch:
    """Scale every window of ``batch`` about the origin by its own log-uniform factor.

    Scaling positions scales speeds and inter-pedestrian distances together; it stands for
    scenes recorded at other frame rates or with other metric calibrations (the ETH file's step
    is about 0.67 s, not 0.4 s; the UCY metres are approximate).
    """
    if not 0 < low <= high:
        raise ValueError(f"scale range ({low}, {high}): expected 0 < low <= high")
    s = np.exp(rng.uniform(np.log(low), np.log(high), size=batch.obs.shape[0]))
    f = torch.from_numpy(s.astype(np.float32))[:, None, None, None]
    return Batch(batch.obs * f, batch.future * f, batch.mask)


def resample_windows(
    data: TrajectoryWindows, src_dt_s: float, dst_dt_s: float, obs_len: int, pred_len: int
) -> TrajectoryWindows:
    """Linearly resample every window of ``data`` to ``obs_len + pred_len`` steps of ``dst_dt_s``.

    Each window's positions (observed then future, ``src_dt_s`` apart) are interpolated at
    ``0, dst_dt_s, 2 dst_dt_s, ...`` from its first frame; the window must span that long
    (``ValueError`` otherwise). Used to score a model on data of another step (the 0.25 s
    simulator model on ETH/UCY's 0.4 s windows).
    """
    if src_dt_s <= 0 or dst_dt_s <= 0:
        raise ValueError(f"resample_windows: steps {src_dt_s}, {dst_dt_s} must be > 0")
    full = np.concatenate((data.obs, data.future), axis=1).astype(np.float64)
    seq = obs_len + pred_len
    span = (full.shape[1] - 1) * src_dt_s
    if (seq - 1) * dst_dt_s > span + 1e-9:
        raise ValueError(
            f"resample_windows: {seq} steps of {dst_dt_s} s need {(seq - 1) * dst_dt_s:.2f} s, "
            f"the windows of {data.name!r} span {span:.2f} s"
        )
    t_src = np.arange(full.shape[1]) * src_dt_s
    t_dst = np.arange(seq) * dst_dt_s
    out = np.empty((full.shape[0], seq, 2))
    for p in range(full.shape[0]):
        for c in range(2):
            out[p, :, c] = np.interp(t_dst, t_src, full[p, :, c])
    out = out.astype(np.float32)
    return TrajectoryWindows(out[:, :obs_len], out[:, obs_len:], data.offsets.copy(), data.name)
