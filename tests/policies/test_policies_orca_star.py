"""ORCA* and the geodesic planner: open-space behaviour, obstacles, and the planner's edge."""

from __future__ import annotations

import numpy as np
import pytest

from heronav.evaluation import evaluate, summarize
from heronav.evaluation.seeds import episode_seeds
from heronav.policies import GeodesicOrca, OrcaStar
from heronav.policies.orca_star import PLANNER_HORIZON_OBST_S
from heronav.sim import EnvConfig, Simulator, crowd_preset
from heronav.sim.config import ConfigError
from heronav.train.config import PolicyTrainConfig


def test_orca_star_goes_straight_to_the_goal_without_humans():
    sim = Simulator(crowd_preset(0), 1)
    st = sim.new_state()
    sim.reset_env(st, 0, np.random.default_rng(0))
    v = OrcaStar().velocities(sim, st)
    assert np.allclose(v[0], [0.0, 1.0])


def test_orca_star_avoids_a_pedestrian_in_its_way():
    sim = Simulator(crowd_preset(1), 1)
    st = sim.new_state()
    sim.reset_env(st, 0, np.random.default_rng(0))
    st.ped_pos[0, 0] = [0.1, -2.5]
    st.ped_vel[0, 0] = [0.0, 0.0]
    v = OrcaStar().velocities(sim, st)[0]
    assert abs(v[0]) > 0.05  # sidesteps


def _empty_layouts(policy) -> dict:
    """``policy``'s summary over 12 test episodes in layouts without pedestrians."""
    cfg = EnvConfig().replace(scenario={"n_humans": 0, "min_geodesic_m": 3.0})
    return summarize(evaluate(policy, cfg, episode_seeds("test", 12), n_env=4))


@pytest.fixture(scope="module")
def planner_empty() -> dict:
    """The planner (its default horizon) in :func:`_empty_layouts`, shared by two tests."""
    return _empty_layouts(GeodesicOrca())


def test_planner_beats_straight_line_orca_in_layouts(planner_empty):
    orca = _empty_layouts(OrcaStar())
    plan = planner_empty
    assert plan["sr"] >= orca["sr"] and plan["sr"] >= 0.75


def test_planner_keeps_its_own_obstacle_horizon(planner_empty):
    # With the pedestrians' 5 s horizon ORCA lets the robot close on a wall ahead at only about
    # (distance - radius) / 5 s; the planner's shorter horizon gets it there sooner.
    slow = _empty_layouts(GeodesicOrca(time_horizon_obst=None))
    fast = planner_empty
    assert GeodesicOrca().time_horizon_obst == PLANNER_HORIZON_OBST_S
    assert OrcaStar().time_horizon_obst is None
    assert fast["sr"] >= slow["sr"] and fast["as"] < slow["as"]


def test_obstacle_horizon_must_be_positive():
    for bad in (0.0, -1.0, float("inf"), float("nan")):
        with pytest.raises(ValueError, match="time_horizon_obst"):
            OrcaStar(time_horizon_obst=bad)
    with pytest.raises(ConfigError, match="time_horizon_obst"):
        PolicyTrainConfig.from_dict({"il": {"time_horizon_obst": -1.0}})
