"""The clairvoyant search (:mod:`heronav.policies.clairvoyant`): the crowd's future it reads is the
crowd the env then plays, its plans replay to the goal, and on hand-made cases it finds the
way round a pedestrian, and none where a pedestrian holds the goal."""

from __future__ import annotations

import math

import numpy as np
import pytest

from heronav.bench.clairvoyant import run
from heronav.envs import HeroNavVectorEnv
from heronav.evaluation.runner import episode_layout
from heronav.evaluation.seeds import episode_seeds
from heronav.policies.clairvoyant import SearchInputs, plan_episode, search
from heronav.sim import EnvConfig, action_table, crowd_preset, kernel_params, pedestrian_futures

CFG = EnvConfig().replace(max_steps=30, scenario={"split": "test", "max_layouts": 4})


def test_the_future_read_is_the_crowd_the_env_plays_whatever_the_robot_does():
    venv = HeroNavVectorEnv(1, CFG)
    venv.reset(seed=[7], options={"layout": 1})
    peds, active = pedestrian_futures(venv.sim, venv.state, venv.np_random_list, 30)
    peds, active = peds[0], active[0]
    assert active.shape == peds.shape[:2] and active.sum() > 0
    rng = np.random.default_rng(0)
    for t in range(1, 31):
        _, _, term, trunc, _ = venv.step(rng.integers(0, 126, size=1))
        if term[0] or trunc[0]:
            break
        np.testing.assert_array_equal(venv.state.ped_pos[0], peds[t])
    assert t > 1


def test_found_plans_replay_to_the_goal():
    rows = run(CFG, episode_seeds("test", 4))
    assert [r["episode"] for r in rows] == [0, 1, 2, 3]
    assert any(r["status"] == "found" for r in rows)
    for r in rows:
        if r["status"] == "found":
            assert r["outcome"] == "success" and r["steps"] == r["planned_steps"]
        else:
            assert r["outcome"] == "not found" and r["status"] in ("late", "trapped", "budget")


def test_a_plan_of_one_episode_is_the_same_alone_and_in_a_run():
    venv = HeroNavVectorEnv(1, CFG)
    n = len(venv.sim.layout_names)
    seeds = episode_seeds("test", 3)
    venv.reset(seed=[int(seeds[2])], options={"layout": episode_layout(2, n)})
    plan = plan_episode(venv.sim, venv.state, 0, venv.np_random_list[0])
    row = run(CFG, seeds[2:3], first_episode=2)[0]
    assert row["status"] == plan.status and row["planned_steps"] == len(plan.actions)


def _open_search(start, goal, peds, n_steps=20):
    """The search in open space: a lattice far from every obstacle, no segments, no pruning."""
    peds = np.asarray(peds, dtype=np.float64).reshape(n_steps + 1, -1, 2)
    plan = search(
        SearchInputs(
            par=kernel_params(crowd_preset(0)), start=np.asarray(start, float),
            goal=np.asarray(goal, float), peds=peds, active=np.ones(peds.shape[:2], dtype=np.bool_),
            ped_r=np.full(peds.shape[1], 0.3), robot_r=0.3, table=action_table(1.0, "holonomic"),
            lattice=np.full((400, 400), 100.0), lattice_x0=-5.0, lattice_y0=-5.0,
            lattice_step=0.025, segs=np.zeros((0, 4)), field=np.zeros((100, 100)),
            field_x0=-5.0, field_y0=-5.0, field_res=0.1, reach_m=0.25, field_slack=1.09,
            dedup_m=0.05,
            sample_m=0.05, max_states=1_000_000,
        )
    )  # fmt: skip
    codes = {"found": len(plan.actions), "late": -1, "budget": -2, "trapped": -3}
    return codes[plan.status], plan.actions, plan.alive_steps


def _positions(start, acts):
    vel = action_table(1.0, "holonomic")
    p = [np.asarray(start, float)]
    for a in acts:
        p.append(p[-1] + vel[a] * 0.25)
    return np.array(p)


def test_open_space_plans_go_straight_at_full_speed():
    far = np.full((21, 1, 2), 4.5)  # a pedestrian standing far away
    n, acts, alive = _open_search((0.0, -2.0), (0.0, 2.0), far)
    assert n == math.ceil((4.0 - 0.3) / 0.25) == len(acts) and alive == n
    p = _positions((0.0, -2.0), acts)
    assert np.linalg.norm(p[-1] - (0.0, 2.0)) < 0.3


def test_a_pedestrian_on_the_goal_leaves_no_plan_and_one_crossing_is_avoided():
    on_goal = np.full((21, 1, 2), [0.0, 2.0])
    n, acts, alive = _open_search((0.0, -2.0), (0.0, 2.0), on_goal)
    assert n == -1 and len(acts) == 0 and alive == 20  # alive to the limit: never arrives
    # a pedestrian walking down the robot's straight line at 1 m/s
    down = np.stack([[[0.0, 2.5 - 0.25 * t]] for t in range(21)])
    n, acts, _ = _open_search((0.0, -2.0), (0.0, 2.0), down)
    assert n > 0
    p = _positions((0.0, -2.0), acts)
    # every step's closest approach stays outside the two radii (fine sampling of the motion)
    for t in range(n):
        for f in np.linspace(0, 1, 21):
            r = p[t] + f * (p[t + 1] - p[t])
            q = down[t, 0] + f * (down[t + 1, 0] - down[t, 0])
            assert np.linalg.norm(r - q) >= 0.6 - 1e-9


@pytest.mark.parametrize("kinematics", ["unicycle"])
def test_the_search_needs_holonomic_robots(kinematics):
    cfg = CFG.replace(robot={"kinematics": kinematics})
    venv = HeroNavVectorEnv(1, cfg)
    venv.reset(seed=[0], options={"layout": 0})
    with pytest.raises(ValueError, match="kinematics"):
        plan_episode(venv.sim, venv.state, 0, venv.np_random_list[0])


def test_threaded_planning_equals_planning_one_after_the_other():
    from heronav.policies import make_policy
    from heronav.policies.clairvoyant import ClairvoyantExpert

    venv = HeroNavVectorEnv(3, CFG)
    venv.reset(seed=11, options={"layout": 3})
    plans = []
    for threads in (1, 2):
        ex = ClairvoyantExpert(make_policy("planner"), threads=threads)
        ex.begin(venv.sim, venv.state, venv.np_random_list)
        plans.append(ex._plans)
    assert sum(p is not None for p in plans[0]) >= 1
    for a, b in zip(*plans, strict=True):
        assert (a is None and b is None) or np.array_equal(a, b)


@pytest.mark.parametrize("setting", ["crowd", "dataset"])
def test_open_space_plans_replay_in_the_env(setting):
    from heronav.sim import dataset_preset

    cfg = crowd_preset(5) if setting == "crowd" else dataset_preset("all", "test")
    rows = run(cfg, episode_seeds("test", 3))
    found = [r for r in rows if r["status"] == "found"]
    assert len(found) >= 2, [r["status"] for r in rows]
    # the env replays each found plan to the goal, in the planned number of steps
    assert all(r["outcome"] == "success" and r["steps"] == r["planned_steps"] for r in found)


def test_replay_pedestrians_entering_are_swept_from_their_entry_position():
    # dataset test episode 66: the search once swept a pedestrian entering during a step from
    # its stale position, where the env sweeps it standing at its entry point, and the plan
    # it found collided on replay
    from heronav.sim import dataset_preset

    (row,) = run(dataset_preset("all", "test"), [2_000_066], first_episode=66)
    assert row["status"] == "found" and row["outcome"] == "success"
    assert row["steps"] == row["planned_steps"]
