"""Configuration of the STGCN predictor and of its training (paper section 5.1).

Frozen dataclasses with a docstring per field; the defaults are the shipped models' settings.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

ADJACENCY_KERNELS: tuple[str, ...] = ("inverse_distance", "gaussian", "binary", "velocity")
"""Edge weightings of the spatial graph; see :func:`heronav.predict.graph.edge_weights`."""


@dataclass(frozen=True)
class STGCNConfig:
    """Sizes and graph weighting of the STGCN of section 5.1 (Eq. 5 and Eq. 6)."""

    obs_len: int = 8
    """History length lambda in steps (ETH/UCY protocol: 8 steps of 0.4 s)."""
    pred_len: int = 12
    """Prediction horizon q in steps (ETH/UCY protocol: 12 steps of 0.4 s)."""
    hidden: int = 32
    """Channel width of the GCN and TCN features."""
    gcn_layers: int = 2
    """Number of residual GCN layers (the paper: two)."""
    tcn_dilations: tuple[int, ...] = (1, 2, 4)
    """Dilation d_l of each causal temporal convolution layer (Eq. 6)."""
    tcn_kernel: int = 3
    """Kernel size K of the temporal convolutions (Eq. 6)."""
    head_hidden: int = 128
    """Width of the MLP that maps the lambda encoded steps to the q x 5 Gaussian parameters."""
    adjacency: str = "inverse_distance"
    """Edge weight a_ij of A in Eq. 5: one of ``ADJACENCY_KERNELS``."""
    adjacency_scale_m: float = 1.0
    """Length scale: the Gaussian kernel's sigma, the binary kernel's radius (metres)."""
    min_distance_m: float = 0.1
    """Distances are clamped below at this value before ``1 / d`` so weights stay finite."""
    cv_residual: bool = True
    """Predict the mean displacement as a correction to the last observed displacement."""

    def __post_init__(self) -> None:
        if self.adjacency not in ADJACENCY_KERNELS:
            raise ValueError(
                f"STGCNConfig.adjacency: got {self.adjacency!r}, "
                f"expected one of {ADJACENCY_KERNELS}"
            )
        for name in ("obs_len", "pred_len", "hidden", "gcn_layers", "tcn_kernel", "head_hidden"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"STGCNConfig.{name}: got {getattr(self, name)}, expected >= 1")
        if any(int(d) < 1 for d in self.tcn_dilations):
            raise ValueError(f"STGCNConfig.tcn_dilations: got {self.tcn_dilations}, expected >= 1")
        if self.adjacency_scale_m <= 0 or self.min_distance_m <= 0:
            raise ValueError("STGCNConfig.adjacency_scale_m and min_distance_m must be > 0")
        object.__setattr__(self, "tcn_dilations", tuple(int(d) for d in self.tcn_dilations))

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (YAML/JSON friendly)."""
        d = dataclasses.asdict(self)
        d["tcn_dilations"] = list(self.tcn_dilations)
        return d

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> STGCNConfig:
        """Build from a dict, naming any unknown key."""
        return _from_dict(cls, data)


@dataclass(frozen=True)
class TrainConfig:
    """Optimisation settings of :func:`heronav.predict.train.train`."""

    epochs: int = 120
    """Passes over the training windows."""
    batch_windows: int = 32
    """Windows (scenes) per optimiser step; pedestrians of a window share a graph."""
    lr: float = 3e-3
    """Adam learning rate at the start; cosine-decayed to ``lr * lr_final_ratio``."""
    lr_final_ratio: float = 0.02
    """Final learning rate as a fraction of ``lr``."""
    weight_decay: float = 1e-4
    """AdamW weight decay."""
    grad_clip: float = 5.0
    """Gradient norm clip."""
    rotate: bool = True
    """Augment each training window by a uniformly random rotation about the origin."""
    scale_range: tuple[float, float] = (0.6, 1.8)
    """Augment each training window by a log-uniform scale in this range ((1, 1): off)."""
    seed: int = 0
    """Seed of torch and of the numpy Generator used for shuffling and augmentation."""
    val_samples: int = 20
    """Samples for the best-of-K validation ADE used to select the best checkpoint."""
    num_threads: int = 1
    """torch intra-op threads (keep 1 on a shared machine)."""
    model: STGCNConfig = field(default_factory=STGCNConfig)
    """Model configuration."""

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (YAML/JSON friendly)."""
        d = dataclasses.asdict(self)
        d["model"] = self.model.to_dict()
        d["scale_range"] = list(self.scale_range)
        return d

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrainConfig:
        """Build from a dict, naming any unknown key."""
        data = dict(data)
        if "model" in data and isinstance(data["model"], dict):
            data["model"] = STGCNConfig.from_dict(data["model"])
        return _from_dict(cls, data)


def _from_dict(cls: type, data: dict[str, Any]) -> Any:
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ValueError(f"{cls.__name__}: unknown key(s) {unknown}, expected keys {sorted(names)}")
    data = dict(data)
    for key in ("tcn_dilations", "scale_range"):
        if key in data:
            data[key] = tuple(data[key])
    return cls(**data)
