"""Pedestrian dynamics for HERO-Sim (paper section 4): ORCA with polygon obstacles, as RVO2 does
it, with the Nash-equilibrium split of avoidance effort; compiled with numba and batched."""

from heronav.crowd.crowd import Crowd
from heronav.crowd.nash import nash_responsibility, personalities
from heronav.crowd.obstacles import ObstacleSet
from heronav.crowd.orca import ObstacleBatch, orca_velocities, step
from heronav.crowd.params import OrcaParams

__all__ = [
    "Crowd",
    "ObstacleBatch",
    "ObstacleSet",
    "OrcaParams",
    "nash_responsibility",
    "orca_velocities",
    "personalities",
    "step",
]
