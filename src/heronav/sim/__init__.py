"""HERO-Sim world state and the pure, batched transition (paper sections 3, 4; DESIGN.md).

Imports neither gymnasium nor torch: the env (:mod:`heronav.envs`) wraps it, and every
lookahead and search calls the same compiled transition (:mod:`heronav.sim.transition`).
"""

from heronav.sim.actions import N_ACTIONS, action_table, continuous_to_params, speeds
from heronav.sim.collision import sweep_collisions, sweep_pedestrians, sweep_segments
from heronav.sim.config import (
    ConfigError,
    CrowdConfig,
    EnvConfig,
    ObservationConfig,
    RewardConfig,
    RobotConfig,
    ScenarioConfig,
    crowd_preset,
    dataset_preset,
)
from heronav.sim.replay import Replay, ReplayEpisode, Tracks, load_tracks, resample
from heronav.sim.state import (
    OUTCOME_COLLISION_HUMAN,
    OUTCOME_COLLISION_OBSTACLE,
    OUTCOME_RUNNING,
    OUTCOME_SUCCESS,
    OUTCOME_TIMEOUT,
    OUTCOMES,
    WorldState,
)
from heronav.sim.transition import (
    ActionResults,
    StepInputs,
    evaluate_actions,
    kernel_params,
    robot_motion,
    step_outcome,
)
from heronav.sim.world import Events, Simulator, layout_pool, pedestrian_futures

__all__ = [
    "N_ACTIONS",
    "OUTCOMES",
    "OUTCOME_COLLISION_HUMAN",
    "OUTCOME_COLLISION_OBSTACLE",
    "OUTCOME_RUNNING",
    "OUTCOME_SUCCESS",
    "OUTCOME_TIMEOUT",
    "ActionResults",
    "ConfigError",
    "CrowdConfig",
    "EnvConfig",
    "Events",
    "ObservationConfig",
    "RewardConfig",
    "Replay",
    "ReplayEpisode",
    "RobotConfig",
    "ScenarioConfig",
    "Simulator",
    "StepInputs",
    "Tracks",
    "WorldState",
    "action_table",
    "continuous_to_params",
    "crowd_preset",
    "dataset_preset",
    "evaluate_actions",
    "kernel_params",
    "layout_pool",
    "load_tracks",
    "pedestrian_futures",
    "resample",
    "robot_motion",
    "speeds",
    "step_outcome",
    "sweep_collisions",
    "sweep_pedestrians",
    "sweep_segments",
]
