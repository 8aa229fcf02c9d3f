"""Dataset registry: every trajectory source yields :class:`TrajectoryWindows` per split.

A source is registered by name (``--dataset``) with its scene names and a loader
``load(scene, split, obs_len, pred_len) -> TrajectoryWindows``. Two are built in: ETH/UCY
(``eth_ucy``, leave-one-scene-out, one model per held-out scene) and the HERO-Sim simulated
crowds (``sim``, :mod:`heronav.predict.sim_dataset`: seeded splits of the ``crowd`` and
``layouts`` settings, one model for both).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from heronav.predict import eth_ucy, sim_dataset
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
    one_model: bool = False
    """One model for every scene (``sim``: scenes are test sets, not held-out training data).

    Training with ``--test-scene all`` then trains a single run on the train/val splits of all
    scenes (``OUT/DATASET/all``, shipped as ``DATASET.pt``); a single scene trains on that scene
    only. Evaluation scores the one model on each scene's test split."""


DATASETS: dict[str, DatasetSource] = {
    "eth_ucy": DatasetSource("eth_ucy", eth_ucy.SCENES, eth_ucy.load_split, eth_ucy.DT_S),
    "sim": DatasetSource(
        "sim", sim_dataset.SCENES, sim_dataset.load_split, sim_dataset.DT_S, one_model=True
    ),
}
PLANNED: tuple[str, ...] = ()


def get_source(name: str) -> DatasetSource:
    """The registered source ``name``; ``ValueError`` naming the known ones otherwise."""
    if name in DATASETS:
        return DATASETS[name]
    if name in PLANNED:
        raise ValueError(f"dataset {name!r} is not available yet; use one of {tuple(DATASETS)}")
    raise ValueError(f"unknown dataset {name!r}: expected one of {tuple(DATASETS)}")


def training_runs(source: DatasetSource, scene: str) -> tuple[str, ...]:
    """The runs ``train --test-scene scene`` makes: one per held-out scene, or for a
    ``one_model`` source a single run (``"all"``: every scene's train/val splits together)."""
    if source.one_model and scene == "all":
        return ("all",)
    return resolve_scenes(source, scene)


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
