"""Configuration of the STGCN predictor and of its training (paper section 5.1).

Frozen dataclasses on :class:`heronav.common.config.ConfigBase` (typed, range-checked, YAML and
dict round-trip), with a docstring per field; the defaults are the shipped models' settings.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, get_args

from heronav.common.config import ConfigBase, ConfigError, bounded

Adjacency = Literal["inverse_distance", "gaussian", "binary", "velocity"]
"""The type of :attr:`STGCNConfig.adjacency`."""
ADJACENCY_KERNELS: tuple[str, ...] = get_args(Adjacency)
"""Edge weightings of the spatial graph; see :func:`heronav.predict.graph.edge_weights`."""


@dataclass(frozen=True)
class STGCNConfig(ConfigBase):
    """Sizes and graph weighting of the STGCN of section 5.1 (Eq. 5 and Eq. 6)."""

    obs_len: int = bounded(8, 1)
    """History length lambda in steps (ETH/UCY protocol: 8 steps of 0.4 s)."""
    pred_len: int = bounded(12, 1)
    """Prediction horizon q in steps (ETH/UCY protocol: 12 steps of 0.4 s)."""
    hidden: int = bounded(32, 1)
    """Channel width of the GCN and TCN features."""
    gcn_layers: int = bounded(2, 1)
    """Number of residual GCN layers (the paper: two)."""
    tcn_dilations: tuple[int, ...] = (1, 2, 4)
    """Dilation d_l of each causal temporal convolution layer (Eq. 6), each >= 1."""
    tcn_kernel: int = bounded(3, 1)
    """Kernel size K of the temporal convolutions (Eq. 6)."""
    head_hidden: int = bounded(128, 1)
    """Width of the MLP that maps the lambda encoded steps to the q x 5 Gaussian parameters."""
    adjacency: Adjacency = "inverse_distance"
    """Edge weight a_ij of A in Eq. 5: one of ``ADJACENCY_KERNELS``."""
    adjacency_scale_m: float = 1.0
    """Length scale (> 0): the Gaussian kernel's sigma, the binary kernel's radius (metres)."""
    min_distance_m: float = 0.1
    """Distances are clamped below at this value (> 0) before ``1 / d`` so weights stay finite."""
    cv_residual: bool = True
    """Predict the mean displacement as a correction to the last observed displacement."""

    def _validate(self) -> None:
        if any(d < 1 for d in self.tcn_dilations):
            raise ConfigError(f"STGCNConfig.tcn_dilations: {self.tcn_dilations}, expected >= 1")
        for name in ("adjacency_scale_m", "min_distance_m"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"STGCNConfig.{name}: {getattr(self, name)}, expected > 0")


@dataclass(frozen=True)
class PredictorTrainConfig(ConfigBase):
    """Optimisation settings of :func:`heronav.predict.train.train` (the STGCN's training)."""

    epochs: int = bounded(120, 1)
    """Passes over the training windows."""
    batch_windows: int = bounded(32, 1)
    """Windows (scenes) per optimiser step; pedestrians of a window share a graph."""
    lr: float = bounded(3e-3, 0.0)
    """Adam learning rate at the start; cosine-decayed to ``lr * lr_final_ratio``."""
    lr_final_ratio: float = bounded(0.02, 0.0, 1.0)
    """Final learning rate as a fraction of ``lr``."""
    weight_decay: float = bounded(1e-4, 0.0)
    """AdamW weight decay."""
    grad_clip: float = bounded(5.0, 0.0)
    """Gradient norm clip."""
    rotate: bool = True
    """Augment each training window by a uniformly random rotation about the origin."""
    scale_range: tuple[float, float] = (0.6, 1.8)
    """Augment each training window by a log-uniform scale in this range ``(lo, hi)``,
    ``0 < lo <= hi`` ((1, 1): off)."""
    seed: int = bounded(0, 0)
    """Seed of torch and of the numpy Generator used for shuffling and augmentation."""
    val_samples: int = bounded(20, 1)
    """Samples for the best-of-K validation ADE used to select the best checkpoint."""
    num_threads: int = bounded(1, 1)
    """torch intra-op threads (keep 1 on a shared machine)."""
    model: STGCNConfig = field(default_factory=STGCNConfig)
    """Model configuration."""

    def _validate(self) -> None:
        r = self.scale_range
        if len(r) != 2 or not 0 < r[0] <= r[1]:
            raise ConfigError(
                f"PredictorTrainConfig.scale_range: {list(r)}, expected [lo, hi] with 0 < lo <= hi"
            )


TrainConfig = PredictorTrainConfig
"""Deprecated alias of :class:`PredictorTrainConfig`, kept while ``benchmarks/predictor.py``
imports it."""
