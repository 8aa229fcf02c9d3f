"""Checkpoints of the graph baselines (RGL, SG-D3QN, IR-RE3): the model with the configs it
was trained with, and the shipped models."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from heronav.common.checkpoints import load_state, model_payload, save_torch
from heronav.policies.graph_policy import METHODS, GraphConfig, GraphModel
from heronav.policies.hero_checkpoint import check_kind, shipped_file
from heronav.sim import EnvConfig

FORMAT = "heronav.graph/1"

# Shipped as ``<method>-crowd.pt`` and ``<method>-{l,g}-env.pt`` beside HERO's.


def save_graph_checkpoint(
    path: str | Path, model: GraphModel, env_cfg: EnvConfig, **extra: Any
) -> None:
    """Write the model with its configs, atomically
    (:func:`heronav.common.checkpoints.save_torch`)."""
    payload = {
        "format": FORMAT,
        "graph": model.cfg.to_dict(),
        "env": env_cfg.to_dict(),
        "state_dict": model.state_dict(),
        **extra,
    }
    save_torch(payload, path)


def load_graph_checkpoint(path: str | Path) -> tuple[GraphModel, EnvConfig, dict[str, Any]]:
    """Read a checkpoint written by :func:`save_graph_checkpoint` (``weights_only=True``).

    Raises:
        FileNotFoundError: ``path`` is not a file.
        FileFormatError: (a ``ValueError``) naming the file: not a readable torch file, not a
            graph baseline checkpoint, a config section missing or bad, or a ``state_dict``
            that is not the tensors of the model those configs build.
    """
    payload, cfgs = model_payload(
        path, FORMAT, "graph baseline", {"graph": GraphConfig, "env": EnvConfig}
    )
    cfg, env_cfg = cfgs["graph"], cfgs["env"]
    model = GraphModel(cfg, env_cfg)
    load_state(model, payload["state_dict"], path)
    extra = {k: v for k, v in payload.items() if k not in ("graph", "env", "state_dict", "format")}
    return model, env_cfg, extra


def shipped_graph_checkpoint(method: str, kind: str, variant: str = "l") -> Path:
    """The shipped model of a method (``rgl`` / ``sg-d3qn`` / ``ir-re3``), a scenario kind
    (``crowd`` / ``crowd+env`` / ``dataset``, the last the crowd model) and, in layouts, a
    variant (l / g)."""
    if method not in METHODS:
        raise ValueError(f"method: {method!r} is not one of {list(METHODS)}")
    check_kind(kind, variant)
    name = f"{method}-{variant}-env.pt" if kind == "crowd+env" else f"{method}-crowd.pt"
    return shipped_file(name, method, kind)


__all__ = ["load_graph_checkpoint", "save_graph_checkpoint", "shipped_graph_checkpoint"]
