"""heronav.predict: the STGCN pedestrian trajectory predictor of paper section 5.1.

Public API (imported lazily, so ``import heronav.predict`` does not import torch):

- :class:`Predictor` (``predictor.py``): ``Predictor.load(name="eth").predict(history)`` maps
  ``history [N, 8, 2]`` (last 8 positions at 0.4 s, metres) to ``[N, 12, 2]`` future positions;
  ``sample(history, k, rng)`` draws ``[k, N, 12, 2]``.
- :class:`STGCN`, :class:`STGCNConfig` (``model.py``, ``config.py``): Eq. 5 GCN + Eq. 6 TCN.
- :class:`TrajectoryWindows` (``windows.py``): the dataset interface (windows of obs/future).
- :func:`load_split` (``eth_ucy.py``): ETH/UCY leave-one-scene-out splits.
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
    "TrainConfig": "heronav.predict.config",
    "TrajectoryWindows": "heronav.predict.windows",
    "load_split": "heronav.predict.eth_ucy",
    "train": "heronav.predict.train",
    "evaluate": "heronav.predict.evaluate",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'heronav.predict' has no attribute {name!r}")
