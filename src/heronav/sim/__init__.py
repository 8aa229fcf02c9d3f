"""HERO-Sim world state and the pure, batched transition (paper sections 3, 4; DESIGN.md).

Imports neither gymnasium nor torch: the env (:mod:`heronav.envs`) wraps it, and policies use
the same functions for one-step lookahead.
"""

from heronav.sim.actions import N_ACTIONS, action_table, continuous_to_params, robot_motion, speeds
from heronav.sim.collision import sweep_collisions
from heronav.sim.config import (
    ConfigError,
    CrowdConfig,
    EnvConfig,
    ObservationConfig,
    RewardConfig,
    RobotConfig,
    ScenarioConfig,
    crowd_preset,
)
from heronav.sim.reward import discounted_return, reward
from heronav.sim.state import OUTCOMES, WorldState
from heronav.sim.world import Events, Simulator, layout_pool, pedestrian_futures

__all__ = [
    "N_ACTIONS",
    "OUTCOMES",
    "ConfigError",
    "CrowdConfig",
    "EnvConfig",
    "Events",
    "ObservationConfig",
    "RewardConfig",
    "RobotConfig",
    "ScenarioConfig",
    "Simulator",
    "WorldState",
    "action_table",
    "continuous_to_params",
    "crowd_preset",
    "discounted_return",
    "layout_pool",
    "pedestrian_futures",
    "reward",
    "robot_motion",
    "speeds",
    "sweep_collisions",
]
