"""Typed, validated, YAML round-trip configs of HERO-Sim (DESIGN.md; paper sections 3, 4, 6.1).

Every config is a frozen dataclass on :class:`heronav.common.config.ConfigBase`, with a docstring
per field. ``from_dict`` rejects unknown keys and wrong values with a message naming the key and
what is allowed; ``to_yaml``/``from_yaml`` round-trip exactly. The defaults are the paper's
settings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from heronav.common.config import ConfigBase, ConfigError, bounded

__all__ = [
    "ConfigError",
    "CrowdConfig",
    "EnvConfig",
    "ObservationConfig",
    "RewardConfig",
    "RobotConfig",
    "ScenarioConfig",
    "crowd_preset",
    "dataset_preset",
]


@dataclass(frozen=True)
class RobotConfig(ConfigBase):
    """The robot (paper sections 3, 6.1; DESIGN.md "Robot, actions, observations")."""

    radius_m: float = bounded(0.3, 1e-3)
    """Body radius rho (m), collision geometry."""
    v_pref: float = bounded(1.0, 1e-3)
    """Maximum (preferred) speed v_p (m/s)."""
    kinematics: Literal["holonomic", "unicycle"] = "holonomic"
    """Holonomic: the action is a velocity. Unicycle: a speed and a rotation of the heading."""
    rotation_max_rad: float = bounded(math.pi / 4, 1e-3, math.pi)
    """Unicycle only: the largest heading change per step (CrowdNav: pi/4)."""
    goal_tolerance_m: float = bounded(0.3, 0.0)
    """Success when the robot centre ends a step this close to the goal (CrowdNav: the radius)."""


@dataclass(frozen=True)
class RewardConfig(ConfigBase):
    """Eq. 2 of the paper: the constants (section 6.1)."""

    goal: float = 5.0
    """Reward for reaching the target."""
    collision_human: float = -0.5
    """Reward for a collision with a pedestrian."""
    collision_obstacle: float = -0.25
    """Reward for a collision with an obstacle."""
    time_penalty: float = bounded(0.005, 0.0)
    """Per-step penalty factor: ``-time_penalty * T`` while alive, T = steps elapsed (1, 2, ...)."""
    time_penalty_mode: Literal["elapsed", "constant"] = "elapsed"
    """``elapsed``: the alive term is ``-time_penalty * T`` at every step (Eq. 2 as written,
    DESIGN.md); ``constant``: ``-time_penalty`` at every step, so ``-time_penalty * T`` is what
    ``T`` steps cost in all (docs/decisions.md "Time penalty": under ``elapsed`` an early
    collision is worth more than a late success, and RL learns to collide)."""
    discomfort_weight: float = bounded(1.0, 0.0)
    """alpha of the discomfort term ``alpha (d_min - d_dis) dt``."""
    discomfort_dist_m: float = bounded(0.5, 0.0)
    """d_dis: surface distance to the nearest pedestrian below which the robot is penalised."""
    gamma: float = bounded(0.9, 0.0, 1.0)
    """Discount factor, applied as ``gamma ** (t dt v_p)`` (CrowdNav's convention)."""


@dataclass(frozen=True)
class CrowdConfig(ConfigBase):
    """Pedestrians (section 4.3; DESIGN.md "HERO-Sim")."""

    radius_m: float = bounded(0.3, 1e-3)
    """Body radius (m), collision geometry."""
    orca_safety_m: float = bounded(0.01, 0.0)
    """Added to every radius in the ORCA solve (CrowdNav's +0.01)."""
    v_pref: float = bounded(1.0, 0.0)
    """Preferred and maximum speed (m/s)."""
    v_pref_range: tuple[float, ...] | None = None
    """``(lo, hi)``: each pedestrian's preferred and maximum speed is drawn uniformly in
    ``[lo, hi]`` m/s at every reset (after every other draw of the reset), instead of
    ``v_pref`` for all; ``v_pref`` still scales the ``crowd`` scenario's start noise
    (docs/decisions.md "Pedestrian speeds")."""
    nash: bool = True
    """Nash split of avoidance effort (Eq. 3-4) from persistent personalities; False: ORCA 0.5."""
    personality_seed: int = 0
    """Personalities depend on this seed, the layout name and the pedestrian slot only."""
    new_goal_on_arrival: bool = True
    """Take a new goal on arrival (after the dwell); False: stay at the goal (CrowdNav)."""
    arrival_m: float = bounded(0.3, 0.0)
    """A pedestrian has arrived when this close to its goal (or a waypoint, then turns)."""
    attractor_prob: float = bounded(0.5, 0.0, 1.0)
    """Layouts: the probability that a new goal is a semantic attractor (with a dwell time)."""
    contact_guard: bool = True
    """Use the crowd core's contact guard (docs/decisions.md)."""

    def _validate(self) -> None:
        r = self.v_pref_range
        if r is not None and (len(r) != 2 or not 0.0 < r[0] <= r[1]):
            raise ConfigError(
                f"CrowdConfig.v_pref_range: {list(r)}, expected [lo, hi] with 0 < lo <= hi (m/s)"
            )

    @property
    def max_speed(self) -> float:
        """The fastest any pedestrian walks (m/s): ``v_pref``, or the top of ``v_pref_range``."""
        return self.v_pref if self.v_pref_range is None else float(self.v_pref_range[1])


@dataclass(frozen=True)
class ScenarioConfig(ConfigBase):
    """Episode generation (sections 4.1, 6.1, 6.4): ``crowd`` (CrowdNav), ``crowd+env`` (a
    layout) or ``dataset`` (ETH/UCY recordings replayed, :mod:`heronav.sim.replay`)."""

    kind: Literal["crowd", "crowd+env", "dataset"] = "crowd+env"
    """``crowd``: open space, CrowdNav generators; ``crowd+env``: a furnished layout;
    ``dataset``: open space, the pedestrians of an ETH/UCY recording replayed (Table 3)."""
    crowd_rule: Literal["circle_crossing", "square_crossing"] = "circle_crossing"
    """``crowd`` only: CrowdNav's human generator."""
    n_humans: int = bounded(10, 0)
    """Number of pedestrians (the crowd size is adjustable, section 4.1). ``dataset``: the most
    pedestrians of the recording replayed at once; beyond it, those that come nearest to the
    robot's start-goal segment are kept (docs/decisions.md "Dataset episodes")."""
    humans_per_m2: float = bounded(0.2, 0.0)
    """``crowd+env``: at most this many pedestrians per m² of the layout's traversable floor
    (``min(n_humans, round(humans_per_m2 * free_area_m2))``), so a small apartment is not
    packed with the crowd of a house; 0: exactly ``n_humans`` (as many as fit). An explicit
    per-episode size (``reset_env(n_humans=...)``, ``options["n_humans"]``) is not capped.
    0.2 puts ORCA* on the paper's Table 1 SR (DESIGN.md "Benchmark protocol"; docs/env.md
    "Calibration")."""
    humans_per_m2_mix: tuple[float, ...] = ()
    """``crowd+env``: when given, each episode's cap per m² is drawn uniformly from these
    values (drawn after the layout), instead of ``humans_per_m2``: the training mix of the
    protocol's densities (DESIGN.md "Benchmark protocol (v2)")."""
    max_humans: int = bounded(20, 1)
    """Padding of the pedestrian arrays (fixed observation shapes); n_humans <= max_humans."""
    circle_radius_m: float = bounded(4.0, 0.1)
    """``crowd``: circle radius; the robot goes from (0, -r) to (0, r)."""
    square_width_m: float = bounded(10.0, 0.1)
    """``crowd``: square_crossing side."""
    layouts: tuple[str, ...] = ("procthor/house_100",)
    """``crowd+env``: explicit layout names; used when ``split`` is empty. Shipped names
    (``heronav layouts list``) or user layouts ``file:<absolute path>[#<index>]``
    (``heronav.layouts.registry.user_layout_names``; ``heronav eval --layouts DIR``)."""
    split: Literal["", "train", "val", "test"] = ""
    """``crowd+env``: take the layouts of this split instead of ``layouts``. ``dataset``: the
    part of each scene's leave-one-scene-out split (``heronav.predict.eth_ucy.split_files``):
    ``test`` (or empty) the held-out recordings, ``train`` / ``val`` the other recordings'
    train / val cuts."""
    scene: Literal["all", "eth", "hotel", "univ", "zara1", "zara2"] = "all"
    """``dataset``: the ETH/UCY scene (leave-one-scene-out fold); ``all``: the five, episode
    ``k`` of an evaluation in scene ``k mod 5`` (the scenes are the simulator's pool)."""
    max_layouts: int = bounded(0, 0)
    """With ``split``: use only the first this many layouts of the split (0: all)."""
    min_geodesic_m: float = bounded(2.0, 0.0)
    """``crowd+env``: minimum geodesic start-goal distance; ``dataset``: the straight line's
    (open space)."""
    max_geodesic_m: float = bounded(8.0, 0.0)
    """``crowd+env``: maximum geodesic start-goal distance (50 steps at 1 m/s cover 12.5 m);
    ``dataset``: the straight line's."""
    clearance_m: float = bounded(0.35, 0.0)
    """``crowd+env``: robot start and goal clearance from obstacles."""
    spawn_separation_m: float = bounded(0.2, 0.0)
    """Minimum surface gap between any two agents' start positions (and goals, CrowdNav)."""
    replay_margin_m: float = bounded(1.0, 0.0)
    """``dataset``: the robot's start and goal lie in the bounding box of the crowd's positions
    during the episode's time window shrunk by this much on every side."""
    replay_gap_m: float = bounded(0.5, 0.0)
    """``dataset``: minimum surface gap between the robot and every pedestrian at its start
    (at the first step) and at its goal (at the first and the last step of the window)."""

    def _validate(self) -> None:
        if self.n_humans > self.max_humans:
            raise ConfigError(
                f"ScenarioConfig.n_humans: {self.n_humans} exceeds max_humans {self.max_humans}"
            )
        if self.max_geodesic_m < self.min_geodesic_m:
            raise ConfigError("ScenarioConfig.max_geodesic_m: must be >= min_geodesic_m")
        if any(not d > 0 for d in self.humans_per_m2_mix):
            raise ConfigError(
                f"ScenarioConfig.humans_per_m2_mix: {list(self.humans_per_m2_mix)}, expected "
                "densities > 0 (per m²)"
            )
        if self.kind == "dataset" and self.min_geodesic_m <= 0:
            raise ConfigError("ScenarioConfig.min_geodesic_m: must be > 0 for 'dataset'")
        if self.kind == "crowd+env" and not self.split and not self.layouts:
            raise ConfigError("ScenarioConfig.layouts: give at least one layout or a split")


@dataclass(frozen=True)
class ObservationConfig(ConfigBase):
    """Observation options (DESIGN.md "Robot, actions, observations"; section 3)."""

    history: int = bounded(8, 0)
    """lambda: past positions kept per pedestrian (the leaf holds lambda + 1 positions)."""
    velocities: bool = False
    """Add ground-truth pedestrian velocities (for velocity-based baselines)."""
    local_map: bool = True
    """Add the agent-centric semantic local map (C x M x M uint8)."""
    map_cells: int = bounded(64, 1)
    """M: local map side in cells (6.4 m / M per cell)."""
    window_m: float = bounded(6.4, 0.1)
    """Side of the square window: local map extent and pedestrian visibility."""
    cumulative_map: bool = False
    """Add the -g variant's cumulative map of everything observed this episode."""
    relative: bool = False
    """Positions relative to the robot (pedestrians, goal) instead of world coordinates."""


@dataclass(frozen=True)
class EnvConfig(ConfigBase):
    """Everything that defines a HERO-Sim env (one source of truth, saved beside results)."""

    dt_s: float = bounded(0.25, 1e-3)
    """Time step (s)."""
    max_steps: int = bounded(50, 1)
    """Truncation after this many steps (section 6.1: timeout > 50 steps is a failure)."""
    action: Literal["discrete", "continuous"] = "discrete"
    """Discrete: 25 headings x 5 speeds + stop (126); continuous: a velocity in [-1, 1]^2 v_p."""
    robot: RobotConfig = field(default_factory=RobotConfig)
    """The robot."""
    reward: RewardConfig = field(default_factory=RewardConfig)
    """Eq. 2 constants."""
    crowd: CrowdConfig = field(default_factory=CrowdConfig)
    """Pedestrians."""
    scenario: ScenarioConfig = field(default_factory=ScenarioConfig)
    """Episode generation."""
    observation: ObservationConfig = field(default_factory=ObservationConfig)
    """Observation options."""
    personal_space_m: float = bounded(0.2, 0.0)
    """Metrics: a surface distance below this is a personal-space intrusion (CrowdNav's 0.2)."""


DATASET_MAX_HUMANS = 64
"""``dataset``: pedestrians replayed at most (UNIV has up to 75 at once; docs/decisions.md
"Dataset episodes")."""


def dataset_preset(
    scene: str = "all", split: str = "test", max_humans: int = DATASET_MAX_HUMANS
) -> EnvConfig:
    """The real-crowd setting (paper Table 3, Table 2 "-dataset"): ETH/UCY recordings replayed
    in open space, the robot invisible to them, start and goal 4-8 m apart inside the crowd's
    movement range, no map. ``split``: the part of the scene's leave-one-scene-out split."""
    return EnvConfig(
        crowd=CrowdConfig(nash=False, new_goal_on_arrival=False),
        scenario=ScenarioConfig(
            kind="dataset",
            scene=scene,
            split=split,
            n_humans=max_humans,
            max_humans=max_humans,
            min_geodesic_m=4.0,
            max_geodesic_m=8.0,
        ),
        observation=ObservationConfig(local_map=False),
    )


def crowd_preset(n_humans: int = 5, rule: str = "circle_crossing") -> EnvConfig:
    """CrowdNav's crowd-only setting (paper Table 2 "-crowd"): 5 invisible-robot humans on a 4 m
    circle, classic ORCA, humans stay at their goals, no map."""
    return EnvConfig(
        crowd=CrowdConfig(nash=False, new_goal_on_arrival=False),
        scenario=ScenarioConfig(
            kind="crowd", crowd_rule=rule, n_humans=n_humans, max_humans=max(n_humans, 20)
        ),
        observation=ObservationConfig(local_map=False),
    )
