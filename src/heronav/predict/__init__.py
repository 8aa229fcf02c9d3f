"""heronav.predict: the STGCN pedestrian trajectory predictor of paper section 5.1.

Public API (imported lazily, so ``import heronav.predict`` does not import torch):

- :class:`Predictor` (``predictor.py``): ``Predictor.load().predict(history)`` maps
  ``history [N, 8, 2]`` (last 8 positions, ``dt_s`` apart, metres) to ``[N, 12, 2]`` future
  positions; ``sample(history, k, rng)`` draws ``[k, N, 12, 2]``. The default model ``"sim"``
  works at HERO-Sim's 0.25 s step; ``"eth"``, ..., ``"zara2"`` (ETH/UCY) at 0.4 s.
- :class:`STGCN`, :class:`STGCNConfig` (``model.py``, ``config.py``): Eq. 5 GCN + Eq. 6 TCN.
- :class:`PredictorTrainConfig` (``config.py``): the optimisation settings of :func:`train`.
- :class:`TrajectoryWindows` (``windows.py``): the dataset interface (windows of obs/future).
- :func:`load_split` (``eth_ucy.py``): ETH/UCY leave-one-scene-out splits.
- :class:`SimDataConfig`, :func:`generate_sim` (``sim_dataset.py``): HERO-Sim simulated-crowd
  windows (``crowd`` and ``layouts`` settings, seeded train/val/test).
- :func:`train`, :func:`evaluate` (``train.py``, ``evaluate.py``).

See ``docs/predict.md``.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "Predictor": "heronav.predict.predictor",
    "STGCN": "heronav.predict.model",
    "STGCNConfig": "heronav.predict.config",
    "PredictorTrainConfig": "heronav.predict.config",
    "TrajectoryWindows": "heronav.predict.windows",
    "load_split": "heronav.predict.eth_ucy",
    "SimDataConfig": "heronav.predict.sim_dataset",
    "generate_sim": "heronav.predict.sim_dataset",
    "train": "heronav.predict.train",
    "evaluate": "heronav.predict.evaluate",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        attr = "generate" if name == "generate_sim" else name
        return getattr(importlib.import_module(_EXPORTS[name]), attr)
    raise AttributeError(f"module 'heronav.predict' has no attribute {name!r}")
