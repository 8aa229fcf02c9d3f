"""The HERO model: the value network and, with the learned next map, the map predictor."""

from __future__ import annotations

from torch import nn

from heronav.layouts import NUM_CATEGORIES
from heronav.policies.hero_config import HeroConfig
from heronav.policies.hero_net import HeroValueNet
from heronav.policies.unet import MapPredictor
from heronav.sim import EnvConfig


class HeroModel(nn.Module):
    """The value network and, with ``next_map="learned"``, the map predictor (Eq. 8)."""

    def __init__(self, cfg: HeroConfig, env_cfg: EnvConfig) -> None:
        super().__init__()
        self.cfg = cfg
        ob = env_cfg.observation
        if cfg.map_source == "local":
            window = ob.window_m + 2 * cfg.pad_cells * cfg.map_cell_m
            ch, sample = NUM_CATEGORIES, ob.window_m
        elif cfg.map_source == "cumulative":
            window = cfg.cumulative_cells * 0.4
            ch, sample = NUM_CATEGORIES + 2, window
        else:
            window, ch, sample = 1.0, 0, 1.0
        self.window_m = window
        self.value = HeroValueNet(cfg.net, map_ch=ch, window_m=window, sample_m=sample)
        self.map_predictor = (
            MapPredictor(NUM_CATEGORIES, cfg.pad_cells)
            if cfg.map_source == "local" and cfg.next_map == "learned"
            else None
        )


__all__ = ["HeroModel"]
