"""Inference API of the STGCN for the navigation policy (paper section 5.1).

The policy calls :meth:`Predictor.predict` (or :meth:`Predictor.sample`) every decision with
the last ``obs_len`` positions of the N visible pedestrians; no velocities are needed.
"""

from __future__ import annotations

import math
import warnings
from importlib import resources
from numbers import Real
from pathlib import Path

import numpy as np
import torch

from heronav.common.errors import FileFormatError
from heronav.predict.gaussian import displacements_from_noise, to_positions
from heronav.predict.model import STGCN
from heronav.predict.train import load_meta, load_weights

SHIPPED: tuple[str, ...] = ("eth", "hotel", "univ", "zara1", "zara2")
"""Shipped ETH/UCY leave-one-out models (0.4 s steps), named by the held-out scene."""
SIM_WEIGHTS = "sim"
"""The shipped simulator model (``weights/sim.pt``): trained on HERO-Sim crowds at 0.25 s."""
MODELS: tuple[str, ...] = (SIM_WEIGHTS, *SHIPPED)
"""Every shipped model name."""
DEFAULT_WEIGHTS = SIM_WEIGHTS
"""Default model: the simulator model, whose 0.25 s step is HERO-Sim's, so the navigation policy
feeds its own pedestrian history directly (docs/predict.md, decision 14). For real 0.4 s data use
an ETH/UCY model (``"eth"``: trained on hotel, univ, zara1, zara2)."""


def weights_dir() -> Path:
    """Folder of the shipped ``*.pt`` files."""
    return Path(str(resources.files("heronav.predict") / "weights"))


def weights_path(name: str, dataset: str = "eth_ucy") -> Path:
    """Path of shipped weights ``name`` (``"sim"`` or an ETH/UCY held-out scene), or ``name``
    itself if it is a ``.pt`` file.

    Raises:
        FileNotFoundError: ``name`` ends in ``.pt`` and is not a file.
        ValueError: ``name`` is no shipped model, or its file is missing.
    """
    p = Path(name)
    if p.suffix == ".pt":
        if not p.is_file():
            raise FileNotFoundError(f"{p}: no such file (predictor weights)")
        return p
    if name not in MODELS:
        raise ValueError(f"unknown weights {name!r}: expected one of {MODELS} or a .pt file")
    path = weights_dir() / (f"{name}.pt" if name == SIM_WEIGHTS else f"{dataset}_{name}.pt")
    if not path.exists():
        raise ValueError(f"shipped weights {path} are missing (train with heronav predict train)")
    return path


class Predictor:
    """Predicts future pedestrian positions from position histories.

    Args:
        model: a trained :class:`STGCN`.
        dt_s: time step the model was trained at (ETH/UCY: 0.4 s; the simulator model: 0.25 s,
            HERO-Sim's step); histories must use it. :meth:`load` reads it from the file.
        compiled: run a frozen TorchScript trace of ``model`` (built on first use; about half
            the per-call overhead of eager mode; the same numbers, tested).
    """

    def __init__(self, model: STGCN, *, dt_s: float = 0.4, compiled: bool = True) -> None:
        self.model = model.eval()
        self.dt_s = dt_s
        self.obs_len = model.config.obs_len
        self.pred_len = model.config.pred_len
        self.compiled = compiled
        self._net: torch.nn.Module | None = None

    def _forward(self, h: torch.Tensor) -> torch.Tensor:
        if not self.compiled:
            return self.model(h)
        if self._net is None:
            example = torch.randn(1, 3, self.obs_len, 2, generator=torch.Generator().manual_seed(0))
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # the trace's shape check is a constant branch
                traced = torch.jit.trace(self.model, (example,), check_trace=False)
                self._net = torch.jit.optimize_for_inference(torch.jit.freeze(traced.eval()))
        return self._net(h)

    @classmethod
    def load(cls, name: str = DEFAULT_WEIGHTS) -> Predictor:
        """Load shipped weights by name (default :data:`DEFAULT_WEIGHTS`, the simulator model;
        or an ETH/UCY held-out scene, see :data:`MODELS`) or a ``.pt`` path, with
        ``weights_only=True``; :attr:`dt_s` is the step stored in the file (0.4 s if absent).

        Raises:
            FileNotFoundError: a ``.pt`` path that is not a file.
            ValueError: an unknown name; a
                :class:`~heronav.common.errors.FileFormatError` naming the file where it is
                not predictor weights (payload, config, tensors, ``meta`` or its ``dt_s``).
        """
        path = weights_path(name)
        model = load_weights(path)
        dt_s = load_meta(path).get("dt_s", 0.4)
        if isinstance(dt_s, bool) or not isinstance(dt_s, Real) or not 0.0 < dt_s < math.inf:
            raise FileFormatError(
                f"{path}: meta.dt_s is {dt_s!r}, expected the model's time step in seconds "
                "(a finite number > 0)"
            )
        return cls(model, dt_s=float(dt_s))

    def _check(self, history: np.ndarray) -> torch.Tensor:
        h = np.asarray(history, dtype=np.float32)
        if h.ndim != 3 or h.shape[1:] != (self.obs_len, 2):
            raise ValueError(
                f"history has shape {h.shape}, expected [N, {self.obs_len}, 2] (oldest first)"
            )
        if not np.isfinite(h).all():
            raise ValueError("history holds non-finite positions")
        return torch.from_numpy(h)[None]

    @torch.inference_mode()
    def distribution(self, history: np.ndarray) -> np.ndarray:
        """Gaussian parameters ``[N, pred_len, 5]`` ``(mu_x, mu_y, sigma_x, sigma_y, rho)`` of the
        future per-step displacements of each pedestrian."""
        h = self._check(history)
        if h.shape[1] == 0:
            return np.zeros((0, self.pred_len, 5), np.float32)
        return self._forward(h)[0].numpy()

    @torch.inference_mode()
    def predict(self, history: np.ndarray) -> np.ndarray:
        """Most-likely future positions.

        Args:
            history: ``[N, obs_len, 2]`` positions in metres, oldest first, ``dt_s`` apart, in
                any fixed world frame. A pedestrian seen for fewer steps can be padded by
                repeating its earliest position.

        Returns:
            ``[N, pred_len, 2]`` positions at ``t + dt_s, ..., t + pred_len dt_s``.
        """
        h = self._check(history)
        if h.shape[1] == 0:
            return np.zeros((0, self.pred_len, 2), np.float32)
        params = self._forward(h)[0]
        return to_positions(params[..., :2], h[0, :, -1]).numpy()

    @torch.inference_mode()
    def sample(
        self,
        history: np.ndarray,
        num_samples: int,
        rng: np.random.Generator,
        *,
        shared_noise: bool = False,
    ) -> np.ndarray:
        """``[num_samples, N, pred_len, 2]`` sampled future positions (noise from ``rng``)."""
        h = self._check(history)
        n = h.shape[1]
        if n == 0:
            return np.zeros((num_samples, 0, self.pred_len, 2), np.float32)
        params = self._forward(h)[0]
        steps = 1 if shared_noise else self.pred_len
        z = torch.from_numpy(rng.standard_normal((num_samples, n, steps, 2)).astype(np.float32))
        return to_positions(displacements_from_noise(params, z), h[0, :, -1]).numpy()
