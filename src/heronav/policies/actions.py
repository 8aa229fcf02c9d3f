"""The robot's action set (re-exported from :mod:`heronav.sim.actions`, where the env and the
lookahead share it)."""

from heronav.sim.actions import (
    N_ACTIONS,
    N_HEADINGS,
    N_SPEEDS,
    action_table,
    continuous_to_params,
    robot_motion,
    speeds,
)

__all__ = [
    "N_ACTIONS",
    "N_HEADINGS",
    "N_SPEEDS",
    "action_table",
    "continuous_to_params",
    "robot_motion",
    "speeds",
]
