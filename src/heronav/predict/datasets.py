"""Dataset registry: every trajectory source yields :class:`TrajectoryWindows` per split.

A source is registered by name (``--dataset``) with its scene names and a loader
``load(scene, split, obs_len, pred_len) -> TrajectoryWindows``. ETH/UCY is built in; the
HERO-Sim crowd dataset (``sim``) will register here once the simulator exists.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from heronav.predict import eth_ucy
from heronav.predict.windows import TrajectoryWindows


@dataclass(frozen=True)
class DatasetSource:
    """A named trajectory source."""

    name: str
    """The ``--dataset`` value."""
    scenes: tuple[str, ...]
    """Test scenes (for ETH/UCY: the held-out scene of each leave-one-out split)."""
    load: Callable[..., TrajectoryWindows]
    """``load(scene, split, *, obs_len, pred_len)`` with split in train/val/test."""
    dt_s: float
    """Time step of one window step."""


DATASETS: dict[str, DatasetSource] = {
    "eth_ucy": DatasetSource("eth_ucy", eth_ucy.SCENES, eth_ucy.load_split, eth_ucy.DT_S),
}
PLANNED: tuple[str, ...] = ("sim",)


def get_source(name: str) -> DatasetSource:
    """The registered source ``name``; ``ValueError`` naming the known ones otherwise."""
    if name in DATASETS:
        return DATASETS[name]
    if name in PLANNED:
        raise ValueError(f"dataset {name!r} is not available yet (needs HERO-Sim); use 'eth_ucy'")
    raise ValueError(f"unknown dataset {name!r}: expected one of {tuple(DATASETS)}")


def resolve_scenes(source: DatasetSource, scene: str) -> tuple[str, ...]:
    """``"all"`` -> every scene of ``source``; a single name is checked."""
    if scene == "all":
        return source.scenes
    if scene not in source.scenes:
        raise ValueError(
            f"unknown scene {scene!r} for dataset {source.name!r}: expected one of "
            f"{source.scenes + ('all',)}"
        )
    return (scene,)
