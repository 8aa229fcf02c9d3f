"""Training of the STGCN by the Gaussian NLL (paper section 5.1), with resumable checkpoints.

A run folder holds ``config.yaml``, ``last.pt`` (model, optimiser, epoch, RNG states, history;
written atomically every epoch, resumed from automatically), ``best.pt`` (weights of the epoch
with the lowest validation best-of-K ADE, the file that ships) and ``log.jsonl``.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml

from heronav.common.checkpoints import config_section, load_state, load_torch, save_torch
from heronav.common.errors import FileFormatError
from heronav.common.files import write_atomic
from heronav.predict.config import PredictorTrainConfig, STGCNConfig
from heronav.predict.evaluate import evaluate, target_displacements
from heronav.predict.gaussian import bivariate_nll
from heronav.predict.model import STGCN
from heronav.predict.windows import (
    TrajectoryWindows,
    batch_indices,
    collate,
    rotate_batch,
    scale_batch,
)


def nll_loss(
    model: STGCN, obs: torch.Tensor, future: torch.Tensor, mask: torch.Tensor
) -> torch.Tensor:
    """Mean NLL of the future displacements over the real pedestrian-steps of a batch."""
    params = model(obs, mask)
    nll = bivariate_nll(params, target_displacements(obs, future))  # [B, N, Tp]
    m = mask.unsqueeze(-1).to(nll.dtype).expand_as(nll)
    return (nll * m).sum() / m.sum().clamp_min(1.0)


def lr_at(cfg: PredictorTrainConfig, epoch: int) -> float:
    """Cosine schedule from ``lr`` to ``lr * lr_final_ratio`` over ``epochs``."""
    r = cfg.lr_final_ratio
    frac = epoch / max(cfg.epochs - 1, 1)
    return cfg.lr * (r + (1.0 - r) * 0.5 * (1.0 + math.cos(math.pi * frac)))


def save_weights(model: STGCN, path: str | Path, meta: dict[str, Any] | None = None) -> None:
    """Write the shippable file: ``{"config": dict, "state_dict": ..., "meta": dict}``."""
    save_torch(
        {"config": model.config.to_dict(), "state_dict": model.state_dict(), "meta": meta or {}},
        path,
    )


def load_meta(path: str | Path) -> dict[str, Any]:
    """The ``meta`` dict of a weights file (dataset, test scene, ``dt_s``, epoch, scores);
    ``{}`` if the file has none.

    Raises:
        FileFormatError: the file is not a readable torch file, not a mapping, or its
            ``meta`` is not a mapping (the message names the file).
    """
    blob = load_torch(path)
    if not isinstance(blob, Mapping):
        raise FileFormatError(
            f"{path}: the payload is a {type(blob).__name__}, expected the mapping of "
            "predictor weights (config, state_dict, meta)"
        )
    meta = blob.get("meta", {})
    if not isinstance(meta, Mapping):
        raise FileFormatError(
            f"{path}: meta is a {type(meta).__name__}, expected a mapping (dataset, test "
            "scene, dt_s, ...)"
        )
    return dict(meta)


def load_weights(path: str | Path) -> STGCN:
    """Load a file written by :func:`save_weights` (with ``weights_only=True``).

    Raises:
        FileNotFoundError: ``path`` is not a file.
        FileFormatError: the file is not predictor weights, or its config or tensors are not
            an STGCN's (the message names the file).
    """
    blob = load_torch(path, keys=("config", "state_dict"))
    model = STGCN(config_section(blob, "config", STGCNConfig, path))
    load_state(model, blob["state_dict"], path)
    model.eval()
    return model


def train(
    train_data: TrajectoryWindows,
    val_data: TrajectoryWindows | None,
    config: PredictorTrainConfig,
    out_dir: str | Path,
    *,
    progress: bool = True,
    meta: dict[str, Any] | None = None,
    stop_after: int | None = None,
) -> dict[str, Any]:
    """Train (or resume) a run in ``out_dir``; returns the final history record.

    Args:
        train_data: training windows.
        val_data: validation windows (best checkpoint by best-of-K ADE); None keeps the last.
        config: optimisation and model settings; must equal the saved one when resuming.
        out_dir: run folder (created).
        progress: show a tqdm bar per epoch.
        meta: extra fields stored in ``best.pt`` (dataset, test scene).
        stop_after: run at most this many epochs in this call (the run resumes later).
    """
    from tqdm import tqdm

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(config.num_threads)
    cfg_path = out / "config.yaml"
    if cfg_path.exists():
        saved = PredictorTrainConfig.from_dict(yaml.safe_load(cfg_path.read_text()))
        if saved != config:  # fields added since the run started take their defaults
            raise ValueError(
                f"{cfg_path}: the run folder holds a different config; use a new --out folder"
            )
    else:
        write_atomic(cfg_path, yaml.safe_dump(config.to_dict(), sort_keys=False))

    torch.manual_seed(config.seed)
    rng = np.random.default_rng(config.seed)
    model = STGCN(config.model)
    opt = torch.optim.AdamW(model.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    start, best, history = 0, math.inf, []
    last_path = out / "last.pt"
    if last_path.exists():
        ck = load_torch(last_path)
        model.load_state_dict(ck["model"])
        opt.load_state_dict(ck["optimizer"])
        start, best, history = ck["epoch"], ck["best"], ck["history"]
        torch.set_rng_state(ck["torch_rng"])
        rng.bit_generator.state = ck["numpy_rng"]
    # the log is rebuilt from the checkpoint, so an epoch logged after the last save is dropped
    write_atomic(out / "log.jsonl", "".join(json.dumps(r) + "\n" for r in history))

    log = (out / "log.jsonl").open("a")
    end = config.epochs if stop_after is None else min(config.epochs, start + stop_after)
    for epoch in range(start, end):
        t0 = time.perf_counter()
        for g in opt.param_groups:
            g["lr"] = lr_at(config, epoch)
        model.train()
        batches = list(batch_indices(train_data, config.batch_windows, rng))
        total, n = 0.0, 0
        bar = tqdm(batches, desc=f"epoch {epoch + 1}/{config.epochs}", disable=not progress)
        for idx in bar:
            b = collate(train_data, idx)
            if config.rotate:
                b = rotate_batch(b, rng)
            if config.scale_range != (1.0, 1.0):
                b = scale_batch(b, rng, *config.scale_range)
            loss = nll_loss(model, b.obs, b.future, b.mask)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), config.grad_clip)
            opt.step()
            total += loss.item()
            n += 1
            bar.set_postfix(nll=f"{total / n:.3f}")
        rec: dict[str, Any] = {
            "epoch": epoch + 1,
            "lr": lr_at(config, epoch),
            "train_nll": total / max(n, 1),
            "train_s": time.perf_counter() - t0,
        }
        if val_data is not None:
            s = evaluate(model, val_data, num_samples=config.val_samples, seed=config.seed)
            rec.update(val_nll=s.nll, val_ade=s.ade, val_fde=s.fde, val_ade_ml=s.ade_ml)
            score = s.ade
        else:
            score = -float(epoch)
        if score < best:
            best = score
            rec["best"] = True
            save_weights(model, out / "best.pt", {**(meta or {}), "epoch": epoch + 1, **rec})
        history.append(rec)
        log.write(json.dumps(rec) + "\n")
        log.flush()
        save_torch(
            {
                "model": model.state_dict(),
                "optimizer": opt.state_dict(),
                "epoch": epoch + 1,
                "best": best,
                "history": history,
                "torch_rng": torch.get_rng_state(),
                "numpy_rng": rng.bit_generator.state,
            },
            last_path,
        )
        if progress:
            tqdm.write(json.dumps(rec))
    log.close()
    return history[-1] if history else {}
