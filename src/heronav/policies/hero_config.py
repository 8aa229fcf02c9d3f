"""Configuration of the HERO policy (paper section 5.2): network sizes and where its map
comes from."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from heronav.common.config import ConfigBase, bounded
from heronav.policies.hero_net import HeroNetConfig

MAP_SOURCES = ("local", "cumulative", "none")


@dataclass(frozen=True)
class HeroConfig(ConfigBase):
    """The HERO policy: network sizes and where its map comes from (section 5.2)."""

    net: HeroNetConfig = field(default_factory=HeroNetConfig)
    """Value network sizes."""
    map_source: Literal["local", "cumulative", "none"] = "local"
    """``local``: the agent-centric local map (-l); ``cumulative``: the cumulative map (-g);
    ``none``: no map channel (open space)."""
    next_map: Literal["exact", "learned"] = "exact"
    """-l only: the next local map of each action as a crop of the known map ("exact") or of
    the learned predictor's window (Eq. 8, "learned")."""
    map_cell_m: float = bounded(0.4, 0.01)
    """-l: cell side of the map window given to the network: the local map's 5 cm cells
    OR-pooled (max-pooled, so thin obstacles survive), as the local map itself is from 5 cm to
    0.1 m. 0.4 m keeps the map channel's training cost near the social channel's
    (docs/decisions.md "Map channel"); collisions with obstacles are still checked exactly,
    against the segments, by the lookahead's reward."""
    pad_cells: int = bounded(1, 1)
    """-l: cells added on every side of the local map window so every reachable pose's map
    is a crop (0.25 m per step needs 0.25 m)."""
    cumulative_cells: int = bounded(32, 2)
    """-g: the central this many cells of the cumulative map (0.4 m cells: 12.8 m) go to the
    network; its features are sampled on a square of the same side."""
    predictor: str = "sim"
    """Shipped STGCN weights (or a ``.pt`` path) for the pedestrian futures."""
    timeout_terminal: bool = True
    """The value sees the elapsed time, so the step limit is part of its task: a step that
    reaches it takes no bootstrap, in the lookahead and in the TD targets (docs/decisions.md
    "Timeouts")."""
    goal_distance: Literal["euclidean", "geodesic"] = "euclidean"
    """The robot node's distance to the goal: the straight line (the paper's ``w``), or in a
    layout the geodesic distance on the known map from each pose (the field the planner
    baseline routes by), so the value can tell a detour from progress (docs/decisions.md
    "Geodesic goal distance"). Open space: the straight line either way."""
    avoid_known_obstacles: bool = False
    """Leave out of the argmax of Eq. 1 (and of the exploration) every action whose swept disc
    meets a known obstacle segment, the exact check the lookahead's reward makes, as ORCA*
    and the planner keep their hard obstacle constraints; stopping never meets one, so some
    action always remains. Off: Eq. 1 as written, where a wall's -0.25 can outbid a crowded
    future (docs/decisions.md "Known obstacles")."""


__all__ = ["MAP_SOURCES", "HeroConfig"]
