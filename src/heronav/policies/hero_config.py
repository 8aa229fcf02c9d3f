"""Configuration of the HERO policy (paper section 5.2): network sizes, where its map comes
from, and the information set that follows (DESIGN.md "Benchmark protocol (v2)")."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from heronav.common.config import ConfigBase, bounded
from heronav.policies.hero_net import HeroNetConfig

MAP_SOURCES = ("local", "cumulative", "none")

INFORMATION_SETS: tuple[str, ...] = ("l", "g", "k")
"""What a method knows of the layout (DESIGN.md "Benchmark protocol (v2)"): ``l`` the 6.4 m
window around the robot and the goal; ``g`` the cells observed so far in the episode (the
cumulative map) and the goal; ``k`` the whole layout in advance (beyond the paper, always
labelled)."""


@dataclass(frozen=True)
class HeroConfig(ConfigBase):
    """The HERO policy: network sizes and where its map comes from (section 5.2)."""

    net: HeroNetConfig = field(default_factory=HeroNetConfig)
    """Value network sizes."""
    map_source: Literal["local", "cumulative", "none"] = "local"
    """``local``: the agent-centric local map (-l); ``cumulative``: the cumulative map (-g);
    ``none``: no map channel (open space)."""
    next_map: Literal["exact", "learned", "observed"] = "exact"
    """-l only: the next local map of each action as a crop of the known map ("exact": the map
    window's ring beyond the 6.4 m window is read from the layout, which makes the config -k in
    layouts), of the learned predictor's window (Eq. 8, "learned"), or of the observed window
    with that ring unknown, zero in every channel ("observed")."""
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
    goal_distance: Literal["euclidean", "geodesic", "observed_geodesic"] = "euclidean"
    """The robot node's distance to the goal: the straight line (the paper's ``w``), or in a
    layout the geodesic distance from each pose, so the value can tell a detour from progress
    (docs/decisions.md "Geodesic goal distance"): ``geodesic`` on the whole layout (the field
    the planner baseline routes by; -k), ``observed_geodesic`` on the cells observed so far
    (the cumulative map, never-seen cells free; -g; needs ``observation.cumulative_map``).
    Open space: the straight line either way."""
    avoid_known_obstacles: bool = False
    """Leave out of the argmax of Eq. 1 (and of the exploration) every action whose swept disc
    meets a known obstacle segment, the exact check the lookahead's reward makes, as ORCA*
    and the planner keep their hard obstacle constraints; stopping never meets one, so some
    action always remains. Off: Eq. 1 as written, where a wall's -0.25 can outbid a crowded
    future (docs/decisions.md "Known obstacles")."""


def information_set(cfg: HeroConfig, *, layouts: bool = True) -> str:
    """The information set of a HERO config (:data:`INFORMATION_SETS`).

    ``k`` where the config reads the layout beyond what the robot has observed: the whole
    layout's geodesic goal distance (``goal_distance: geodesic``) or, with the local map, the
    known map's ring beyond the 6.4 m window (``next_map: exact``); else ``g`` where it reads
    the cumulative map (``map_source: cumulative`` or ``goal_distance: observed_geodesic``);
    else ``l``. The lookahead's exact obstacle check reads only segments within one step's
    reach, inside the window, in every set.

    Args:
        cfg: the config.
        layouts: whether the policy runs in layouts (``crowd+env``); in open space there is no
            layout beyond the window to know, so only the map source decides.
    """
    if layouts and (
        cfg.goal_distance == "geodesic" or (cfg.map_source == "local" and cfg.next_map == "exact")
    ):
        return "k"
    if cfg.map_source == "cumulative" or cfg.goal_distance == "observed_geodesic":
        return "g"
    return "l"


def display_name(cfg: HeroConfig, *, layouts: bool = True) -> str:
    """The name benchmark tables give a HERO config: ``HERO-l``, ``HERO-g`` or ``HERO-k``
    (:func:`information_set`), ``HERO-k (cumulative map)`` for a -k config whose map channel
    is the cumulative map, so that the two shipped -k models keep distinct names."""
    info = information_set(cfg, layouts=layouts)
    if info == "k" and cfg.map_source == "cumulative":
        return "HERO-k (cumulative map)"
    return f"HERO-{info}"


__all__ = ["INFORMATION_SETS", "MAP_SOURCES", "HeroConfig", "display_name", "information_set"]
