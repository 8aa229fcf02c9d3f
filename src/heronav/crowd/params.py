"""ORCA parameters (RVO2's agent defaults and the simulator time step)."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class OrcaParams:
    """Parameters shared by every agent of an ORCA step (RVO2 ``setAgentDefaults``).

    The defaults are HERO-Sim's pedestrian settings (DESIGN.md, "HERO-Sim"), which are CrowdNav's.
    """

    neighbor_dist: float = 10.0
    """Agents closer than this (m, strict) are neighbour candidates."""
    max_neighbors: int = 10
    """At most this many nearest agents contribute a half-plane."""
    time_horizon: float = 5.0
    """Agent-agent time horizon tau (s)."""
    time_horizon_obst: float = 5.0
    """Agent-obstacle time horizon tau_o (s)."""
    time_step: float = 0.25
    """Simulation step dt (s); also the separation horizon of overlapping agents."""

    def __post_init__(self) -> None:
        for name in ("neighbor_dist", "time_horizon", "time_horizon_obst", "time_step"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"OrcaParams.{name} must be a finite number > 0, got {value!r}")
        if not isinstance(self.max_neighbors, int) or self.max_neighbors < 0:
            raise ValueError(
                f"OrcaParams.max_neighbors must be an int >= 0, got {self.max_neighbors!r}"
            )
