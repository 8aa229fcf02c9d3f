"""Training configuration of the HERO policy (DESIGN.md "Learning"; one YAML file per run)."""

from __future__ import annotations

import errno
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from heronav.common.config import ConfigBase, ConfigError, bounded
from heronav.policies.graph_policy import GraphConfig
from heronav.policies.lookahead import HeroConfig
from heronav.sim.config import EnvConfig


@dataclass(frozen=True)
class ILConfig(ConfigBase):
    """Imitation warm start: fit the value to the discounted returns of expert episodes
    (CrowdNav's imitation learning)."""

    episodes: int = bounded(1000, 0)
    """Expert demonstrations (0: no warm start)."""
    expert: Literal["auto", "orca", "planner", "clairvoyant"] = "auto"
    """``orca`` (ORCA*, open crowds), ``planner`` (geodesic waypoints + ORCA, layouts),
    ``clairvoyant`` (plans made knowing the crowd's future, :mod:`heronav.bench.clairvoyant`;
    layouts, holonomic; the planner where none is found); ``auto`` picks by scenario."""
    plan_threads: int = bounded(1, 1)
    """Threads planning the ``clairvoyant`` expert's episodes."""
    responsibility: float = bounded(1.0, 0.0, 1.0)
    """The expert's ORCA share toward pedestrians (1: ORCA*, they ignore the robot; 0.5:
    CrowdNav's ORCA robot)."""
    time_horizon_obst: float | None = bounded(None, 1e-3)
    """The expert's obstacle horizon (s) in its ORCA solve; None: the pedestrians' (5 s),
    which the shipped models' demonstrations used (docs/env.md "An honest planner")."""
    successful_only: bool = False
    """Fit the value to the returns of the demonstrations that reached the goal only
    (docs/decisions.md "Imitation"); all of them stay in the replay memory for RL."""
    updates: int = bounded(2000, 0)
    """Gradient steps on the demonstrations."""
    lr: float = bounded(1e-3, 0.0)
    """Adam learning rate."""


@dataclass(frozen=True)
class RLConfig(ConfigBase):
    """Deep value learning with one-step lookahead (CrowdNav/RGL style)."""

    episodes: int = bounded(4000, 0)
    """Training episodes."""
    n_env: int = bounded(16, 1)
    """Envs played together; each collection round plays one episode in each."""
    lr: float = bounded(2.5e-4, 0.0)
    """Adam learning rate."""
    batch_size: int = bounded(64, 1)
    """Records per gradient step."""
    updates_per_step: float = bounded(0.25, 0.0)
    """Gradient steps per collected env step."""
    n_step: int = bounded(1, 1)
    """TD targets over this many steps (1: CrowdNav's one-step target); the reward of the
    goal then reaches the start of an episode in fewer target-network copies."""
    target_every: int = bounded(250, 1)
    """Copy the network to the target network every this many gradient steps."""
    epsilon_start: float = bounded(0.5, 0.0, 1.0)
    """Initial exploration rate (uniform over the action set)."""
    epsilon_end: float = bounded(0.1, 0.0, 1.0)
    """Final exploration rate."""
    epsilon_episodes: int = bounded(2000, 1)
    """Linear decay of the exploration rate over this many episodes."""
    buffer: int = bounded(50_000, 1)
    """Replay capacity (states)."""
    grad_clip: float = bounded(10.0, 0.0)
    """Gradient norm clip (0: none)."""
    val_every: int = bounded(500, 1)
    """Validate (and checkpoint) every this many episodes."""
    val_episodes: int = bounded(200, 1)
    """Validation episodes (fixed validation seeds)."""


@dataclass(frozen=True)
class PolicyTrainConfig(ConfigBase):
    """A training run of a learned policy (HERO or a graph baseline): the env, the policy and
    both phases (imitation, RL)."""

    env: EnvConfig = field(default_factory=EnvConfig)
    """The env trained in (its reward is the one of the tables)."""
    method: Literal["hero", "rgl", "sg-d3qn", "ir-re3"] = "hero"
    """Which policy: HERO (``hero``) or a graph baseline (its ``graph`` section)."""
    hero: HeroConfig = field(default_factory=HeroConfig)
    """The HERO policy and network."""
    graph: GraphConfig = field(default_factory=GraphConfig)
    """The graph baseline (with ``method`` one of ``rgl``, ``sg-d3qn``, ``ir-re3``; its
    ``method`` field must agree)."""
    il: ILConfig = field(default_factory=ILConfig)
    """Imitation warm start."""
    rl: RLConfig = field(default_factory=RLConfig)
    """Reinforcement learning."""
    seed: int = bounded(0, 0, 4)
    """Training seed: network initialisation, exploration and the training episodes (seed s
    uses training episode seeds from 200,000 s; heronav.evaluation.seeds)."""
    threads: int = bounded(2, 1)
    """Torch threads."""
    device: Literal["auto", "cpu", "cuda"] = "auto"
    """Where the networks, the optimiser and the replay batches of the gradient steps live
    (``auto``: a CUDA GPU where one is visible, else the CPU); the simulator and the decisions
    of collection and validation run on the CPU, on a copy of the networks refreshed after
    every round's updates. On the CPU a run is bit for bit the same whatever this says."""

    def _validate(self) -> None:
        if self.method != "hero" and self.graph.method != self.method:
            raise ConfigError(
                f"PolicyTrainConfig.graph.method: {self.graph.method!r} differs from method "
                f"{self.method!r}"
            )
        map_source = self.hero.map_source if self.method == "hero" else self.graph.map_source
        if map_source == "cumulative" and not self.env.observation.cumulative_map:
            raise ConfigError(
                f"PolicyTrainConfig.{'hero' if self.method == 'hero' else 'graph'}.map_source: "
                "'cumulative' needs env.observation.cumulative_map"
            )
        if self.env.action != "discrete":
            raise ConfigError("PolicyTrainConfig.env.action: the lookahead needs 'discrete'")
        if self.il.expert == "clairvoyant" and (
            self.env.scenario.kind != "crowd+env" or self.env.robot.kinematics != "holonomic"
        ):
            raise ConfigError(
                "PolicyTrainConfig.il.expert: 'clairvoyant' needs env.scenario.kind 'crowd+env' "
                "and env.robot.kinematics 'holonomic'"
            )

    @property
    def expert(self) -> str:
        """The imitation expert actually used."""
        if self.il.expert != "auto":
            return self.il.expert
        return "orca" if self.env.scenario.kind == "crowd" else "planner"


RUNS_DIR: str = "runs/hero"
"""Where ``heronav train`` and ``heronav sweep`` write their runs by default, and ``heronav bench
tables`` reads them."""


def validation_env(env: EnvConfig) -> EnvConfig:
    """The env of a run's validation episodes: a training env of the ``train`` split (layouts,
    or the recordings' training cuts) validates on the ``val`` split, never on what it trains
    on."""
    if env.scenario.kind in ("crowd+env", "dataset") and env.scenario.split == "train":
        return env.replace(scenario={"split": "val"})
    return env


def run_dir(root: str | Path, config: str | Path, seed: int) -> Path:
    """The directory of the run of config file ``config`` (its name) and ``seed`` under
    ``root``: ``<root>/<config name>-s<seed>``."""
    return Path(root) / f"{Path(config).stem}-s{seed}"


def run_config(
    path: str | Path, *, seed: int | None = None, device: str | None = None
) -> PolicyTrainConfig:
    """The training config of the YAML file ``path`` with a command line's overrides; a
    missing file is an error naming it."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(
            errno.ENOENT, "no such file (--config: a PolicyTrainConfig YAML)", str(path)
        )
    cfg = PolicyTrainConfig.from_yaml(path)
    if seed is not None:
        cfg = cfg.replace(seed=seed)
    if device is not None:
        cfg = cfg.replace(device=device)
    return cfg


TrainConfig = PolicyTrainConfig
"""Deprecated alias of :class:`PolicyTrainConfig`, kept while ``benchmarks/policy.py`` imports
it."""
