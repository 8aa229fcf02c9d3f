"""Benchmark protocol v2 (DESIGN.md "Benchmark protocol (v2)"; ``docs/benchmark.md``).

Settings and their env configs, the density ladder of ``crowd+env``, the test episodes, and a
hash of all of it that every cached result is keyed by:

- ``crowd``: CrowdNav's circle crossing, 5 humans invisible to none but the robot, 50 steps;
- ``crowd+env``: the furnished test layouts (unseen in training) at 0.05 / 0.10 / 0.20
  pedestrians per m^2 of free floor, at most 10; 0.05 is the headline level;
- ``dataset``: the ETH/UCY recordings replayed as the crowd (the held-out test part of every
  scene, episode ``k`` in scene ``k mod 5``), open space.

Episode ``k`` of a cell has test seed ``2,000,000 + k`` and, in layouts, test layout
``k mod L`` (:func:`heronav.evaluation.evaluate`).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass

from heronav.evaluation.seeds import SEED_BASE
from heronav.sim import EnvConfig, crowd_preset, dataset_preset

VERSION: int = 2
"""Protocol version; part of :func:`protocol_hash`."""
DENSITIES: tuple[float, ...] = (0.05, 0.10, 0.20)
"""``crowd+env`` crowd densities, pedestrians per m^2 of free floor."""
HEADLINE_DENSITY: float = 0.05
"""The density of Table 1's headline and of Table 2's ``crowd+env`` rows."""
MAX_HUMANS: int = 10
"""``crowd+env``: at most this many pedestrians (``min(10, round(density * free area))``)."""
CROWD_HUMANS: int = 5
"""``crowd``: CrowdNav's five circle-crossing humans."""
EPISODES: int = 1000
"""Test episodes per cell."""
SPLIT: str = "test"
"""Seeds and layouts of every cell."""
SETTINGS: tuple[str, ...] = ("crowd", "crowd+env", "dataset")
"""Every setting of the protocol."""
AVAILABLE_SETTINGS: tuple[str, ...] = ("crowd", "crowd+env", "dataset")
"""Settings that can be run today."""


@dataclass(frozen=True)
class Cell:
    """A setting at one density (None: the setting has one crowd)."""

    setting: str
    density: float | None = None

    @property
    def label(self) -> str:
        """``crowd``, ``crowd+env@0.05``, ..."""
        return self.setting if self.density is None else f"{self.setting}@{self.density:g}"

    @property
    def available(self) -> bool:
        return self.setting in AVAILABLE_SETTINGS


def cell_config(cell: Cell) -> EnvConfig:
    """The env config of a cell (continuous actions: a policy's velocity / v_pref)."""
    if cell.setting == "crowd":
        return crowd_preset(CROWD_HUMANS).replace(action="continuous")
    if cell.setting == "crowd+env":
        if cell.density is None or cell.density <= 0:
            raise ValueError(f"crowd+env: a density > 0 is needed, got {cell.density}")
        return EnvConfig().replace(
            action="continuous",
            scenario={"split": SPLIT, "n_humans": MAX_HUMANS, "humans_per_m2": cell.density},
        )
    if cell.setting == "dataset":
        return dataset_preset("all", SPLIT).replace(action="continuous")
    raise ValueError(f"setting {cell.setting!r} is not one of {SETTINGS}")


def table_cells(table: int) -> tuple[Cell, ...]:
    """The cells of a table: 1: ``crowd+env`` at every density; 2: ``crowd``, ``dataset`` and
    ``crowd+env`` at the headline density; 3: ``dataset``."""
    if table == 1:
        return tuple(Cell("crowd+env", d) for d in DENSITIES)
    if table == 2:
        return (Cell("crowd"), Cell("dataset"), Cell("crowd+env", HEADLINE_DENSITY))
    if table == 3:
        return (Cell("dataset"),)
    raise ValueError(f"table: {table} is not one of [1, 2, 3]")


def protocol_hash() -> str:
    """SHA-256 (hex, 16 digits) over the version, seeds, split and every available cell's
    env config: a result computed under another protocol never matches."""
    cells = sorted({c for t in (1, 2, 3) for c in table_cells(t) if c.available}, key=str)
    doc = {
        "version": VERSION,
        "seed_base": SEED_BASE[SPLIT],
        "split": SPLIT,
        "cells": {c.label: cell_config(c).to_dict() for c in cells},
    }
    blob = json.dumps(doc, sort_keys=True, default=str).encode()
    return hashlib.sha256(blob).hexdigest()[:16]
