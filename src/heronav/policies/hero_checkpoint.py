"""HERO checkpoints: the model with the configs it was trained with, and the shipped models."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from heronav.common.checkpoints import load_state, model_payload, save_torch
from heronav.policies.hero_config import HeroConfig
from heronav.policies.hero_model import HeroModel
from heronav.sim import EnvConfig


def save_checkpoint(path: str | Path, model: HeroModel, env_cfg: EnvConfig, **extra: Any) -> None:
    """Write the model with its configs, atomically
    (:func:`heronav.common.checkpoints.save_torch`)."""
    payload = {
        "format": "heronav.hero/1",
        "hero": model.cfg.to_dict(),
        "env": env_cfg.to_dict(),
        "state_dict": model.state_dict(),
        **extra,
    }
    save_torch(payload, path)


WEIGHTS_DIR = Path(__file__).resolve().parent / "weights"
"""Shipped HERO checkpoints (``hero-{l,g}-{crowd,env}.pt``)."""


def shipped_checkpoint(kind: str, variant: str = "l") -> Path:
    """The shipped model of a scenario kind (``crowd`` / ``crowd+env`` / ``dataset``) and
    variant (l / g). The ETH/UCY replay (``dataset``) is open space: the crowd model, not
    retrained on the recordings (as the paper's Table 2 reads)."""
    check_kind(kind, variant)
    return shipped_file(f"hero-{variant}-{'env' if kind == 'crowd+env' else 'crowd'}.pt",
                        f"HERO-{variant}", kind)  # fmt: skip


def check_kind(kind: str, variant: str) -> None:
    """A scenario kind and a map variant of the shipped models, or a ValueError naming them."""
    if variant not in ("l", "g"):
        raise ValueError(f"variant: {variant!r} is not one of ['l', 'g']")
    if kind not in ("crowd", "crowd+env", "dataset"):
        raise ValueError(f"kind: {kind!r} is not one of ['crowd', 'crowd+env', 'dataset']")


def shipped_file(name: str, what: str, kind: str) -> Path:
    """``WEIGHTS_DIR / name``, or a FileNotFoundError listing what is shipped."""
    path = WEIGHTS_DIR / name
    if not path.is_file():
        shipped = sorted(p.name for p in WEIGHTS_DIR.glob("*.pt")) if WEIGHTS_DIR.is_dir() else []
        raise FileNotFoundError(
            f"no shipped {what} model for {kind!r} ({name}); shipped: {shipped}; pass --checkpoint"
        )
    return path


def load_checkpoint(path: str | Path) -> tuple[HeroModel, EnvConfig, dict[str, Any]]:
    """Read a checkpoint written by :func:`save_checkpoint` (``weights_only=True``).

    Raises:
        FileNotFoundError: ``path`` is not a file.
        FileFormatError: (a ``ValueError``) naming the file: not a readable torch file, not a
            HERO checkpoint, a config section missing or bad, or a ``state_dict`` that is not
            the tensors of the model those configs build.
    """
    payload, cfgs = model_payload(
        path, "heronav.hero/1", "HERO", {"hero": HeroConfig, "env": EnvConfig}
    )
    cfg, env_cfg = cfgs["hero"], cfgs["env"]
    model = HeroModel(cfg, env_cfg)
    load_state(model, payload["state_dict"], path)
    extra = {k: v for k, v in payload.items() if k not in ("hero", "env", "state_dict", "format")}
    return model, env_cfg, extra


__all__ = ["WEIGHTS_DIR", "load_checkpoint", "save_checkpoint", "shipped_checkpoint"]
