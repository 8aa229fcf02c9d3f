"""Named env presets (registered ids) and config resolution."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from heronav.sim import EnvConfig, crowd_preset, dataset_preset


def _hero(**kw: Any) -> EnvConfig:
    return EnvConfig().replace(**kw) if kw else EnvConfig()


PRESETS: dict[str, EnvConfig] = {
    "hero": EnvConfig().replace(scenario={"split": "train"}),
    "hero-continuous": EnvConfig().replace(scenario={"split": "train"}, action="continuous"),
    "hero-house": EnvConfig(),
    "crowd": crowd_preset(5),
    "crowd-continuous": crowd_preset(5).replace(action="continuous"),
    "crowd-square": crowd_preset(5, "square_crossing"),
    "dataset": dataset_preset(),
}
"""Preset name -> config. ``hero``: the paper's crowd+env setting on the train layouts, 10
pedestrians; ``hero-house``: one furnished ProcTHOR house (quick demos, benchmarks); ``crowd``:
CrowdNav's circle crossing with 5 humans; ``crowd-square``: CrowdNav's square crossing;
``dataset``: the ETH/UCY test recordings replayed (paper Table 3, :mod:`heronav.sim.replay`)."""

ENV_IDS: dict[str, str] = {
    "HeroNav-v0": "hero",
    "HeroNav-Continuous-v0": "hero-continuous",
    "HeroNav-House-v0": "hero-house",
    "HeroNav-Crowd-v0": "crowd",
    "HeroNav-Crowd-Continuous-v0": "crowd-continuous",
    "HeroNav-CrowdSquare-v0": "crowd-square",
    "HeroNav-Dataset-v0": "dataset",
}
"""Registered Gymnasium ids and their presets."""


def resolve_config(config: EnvConfig | dict | str | Path | None) -> EnvConfig:
    """An ``EnvConfig`` from a config, a dict, a preset name or a YAML path (None: default)."""
    if config is None:
        return EnvConfig()
    if isinstance(config, EnvConfig):
        return config
    if isinstance(config, dict):
        return EnvConfig.from_dict(config)
    name = str(config)
    if name in PRESETS:
        return PRESETS[name]
    p = Path(name)
    if p.suffix in (".yaml", ".yml"):
        if not p.exists():
            raise FileNotFoundError(f"config: no file {p}")
        return EnvConfig.from_yaml(p)
    raise ValueError(f"config: {name!r} is not a preset {sorted(PRESETS)} nor a YAML file")
