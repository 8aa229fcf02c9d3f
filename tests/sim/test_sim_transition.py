"""The pure transition: reward terms case by case, mid-step collisions, purity, configs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from heronav.evaluation.metrics import discounted_return
from heronav.sim import (
    OUTCOME_COLLISION_HUMAN,
    OUTCOME_COLLISION_OBSTACLE,
    OUTCOME_RUNNING,
    OUTCOME_SUCCESS,
    OUTCOME_TIMEOUT,
    ActionResults,
    ConfigError,
    EnvConfig,
    Simulator,
    StepInputs,
    action_table,
    crowd_preset,
    evaluate_actions,
    kernel_params,
    robot_motion,
    step_outcome,
    sweep_collisions,
)
from heronav.sim.collision import pack_segments

PAR = kernel_params(EnvConfig())


def _outcome(steps=1, d_min=np.inf, ch=False, co=False, goal=False, par=PAR):
    """Eq. 2 through the transition's own outcome function: ``ch`` a pedestrian hit, ``co`` a
    path 0.1 m into an obstacle, ``goal`` an end 0.1 m from the goal (tolerance 0.3 m)."""
    return step_outcome(
        par, steps, 0 if ch else -1, -0.1 if co else 1.0, 0.1 if goal else 2.0, d_min
    )


def _r(**kw):
    return float(_outcome(**kw)[1])


def test_reward_alive_is_minus_0005_T():
    assert _r(steps=1) == pytest.approx(-0.005)
    assert _r(steps=37) == pytest.approx(-0.185)


def test_reward_constant_time_penalty_mode():
    par = kernel_params(EnvConfig().replace(reward={"time_penalty_mode": "constant"}))
    assert _r(steps=37, d_min=0.2, par=par) == pytest.approx(-0.005 - 0.075)
    assert _r(steps=37, par=par) == -0.005
    # The compiled transition computes the same alive reward in both modes.
    for mode, expect in (("elapsed", -0.005), ("constant", -0.005)):
        env = crowd_preset(0).replace(reward={"time_penalty_mode": mode})
        sim = Simulator(env, 1)
        st = sim.new_state()
        sim.reset_env(st, 0, np.random.default_rng(0))
        for k in range(1, 4):
            st, ev = sim.step(st, np.zeros((1, 2)))
            assert ev.reward[0] == pytest.approx(expect * (k if mode == "elapsed" else 1))


def test_reward_discomfort_term_adds_alpha_dmin_minus_ddis_dt():
    # d_min 0.2 < d_dis 0.5: alpha (0.2 - 0.5) 0.25 = -0.075, plus -0.005 T.
    assert _r(steps=4, d_min=0.2) == pytest.approx(-0.02 - 0.075)
    assert _r(steps=4, d_min=0.5) == pytest.approx(-0.02)  # not strictly closer: no penalty
    assert _r(steps=4, d_min=0.7) == pytest.approx(-0.02)


def test_reward_terminal_cases_replace_the_alive_terms():
    assert _r(steps=10, d_min=0.1, goal=True) == 5.0
    assert _r(steps=10, d_min=0.1, co=True) == -0.25
    assert _r(steps=10, d_min=-0.1, ch=True) == -0.5
    assert _r(steps=10, ch=True, co=True, goal=True) == -0.5  # human first
    assert _r(steps=10, co=True, goal=True) == -0.25


def test_outcome_precedence_and_timeout():
    assert _outcome(steps=10, ch=True, co=True, goal=True)[0] == OUTCOME_COLLISION_HUMAN
    assert _outcome(steps=10, co=True, goal=True)[0] == OUTCOME_COLLISION_OBSTACLE
    assert _outcome(steps=10, goal=True)[0] == OUTCOME_SUCCESS
    assert _outcome(steps=49)[0] == OUTCOME_RUNNING
    code, r = _outcome(steps=50, d_min=0.2)  # the step limit: alive reward, timeout code
    assert code == OUTCOME_TIMEOUT and r == pytest.approx(-0.25 - 0.075)
    assert _outcome(steps=50, goal=True)[0] == OUTCOME_SUCCESS  # the goal on the last step


def test_robot_motion_holonomic_and_unicycle():
    vx, vy, th = robot_motion(False, 0.3, 0.0, -1.0)
    assert (vx, vy) == (0.0, -1.0) and th == pytest.approx(-math.pi / 2)
    assert robot_motion(False, 0.3, 0.0, 0.0) == (0.0, 0.0, 0.3)  # stopped: heading kept
    vx, vy, th = robot_motion(True, math.pi - 0.1, 0.5, 0.3)  # wraps to (-pi, pi]
    assert th == pytest.approx(-math.pi + 0.2)
    assert (vx, vy) == pytest.approx((0.5 * math.cos(th), 0.5 * math.sin(th)))


@pytest.mark.parametrize("kinematics", ["holonomic", "unicycle"])
def test_evaluate_actions_is_the_env_step_of_every_action(kinematics):
    # The lookahead's transition, given the pedestrians' true next positions, is the env's step.
    cfg = EnvConfig(
        scenario={"layouts": ["procthor/house_100"], "n_humans": 6, "humans_per_m2": 0.0},
        robot={"kinematics": kinematics},
        action="discrete",
    )
    sim = Simulator(cfg, 2)
    st = sim.new_state()
    rngs = [np.random.default_rng(40 + e) for e in range(2)]
    for e in range(2):
        sim.reset_env(st, e, rngs[e])
    for _ in range(3):
        sim.step(st, np.zeros((2, 2)), rngs, inplace=True)
    st.robot_pos[1] = st.ped_pos[1, 0] + [0.55, 0.0]  # env 1: a pedestrian within reach
    st.t[0] = cfg.max_steps - 1  # env 0: its last step, 0.35-0.45 m from an obstacle
    lay = sim.layout(int(st.layout[0]))
    near = np.argwhere((lay.clearance_m() > 0.35) & (lay.clearance_m() < 0.45))
    st.robot_pos[0] = (near[len(near) // 2][::-1] + 0.5) * lay.resolution_m + lay.origin_m
    rb = cfg.robot
    table = action_table(rb.v_pref, rb.kinematics, rb.rotation_max_rad)
    nxt, _ = sim.step(st, np.zeros((2, 2)), [np.random.default_rng(0)] * 2)
    e, a, n = 2, len(table), st.ped_pos.shape[1]
    out = ActionResults.empty(e, a)
    inp = StepInputs(
        st.robot_pos, st.robot_theta, st.robot_goal, st.t, np.full(e, rb.radius_m), st.ped_pos,
        nxt.ped_pos, np.full((e, n), cfg.crowd.radius_m), st.ped_active, sim.segments,
        sim.segment_offsets, st.layout,
    )  # fmt: skip
    evaluate_actions(kernel_params(cfg), table, inp, out)
    p1, vel, theta, r, code, d_obst = out
    for k in range(a):
        s1, ev = sim.step(st, np.tile(table[k], (2, 1)), [np.random.default_rng(0)] * 2)
        assert np.array_equal(s1.robot_pos, p1[:, k]) and np.array_equal(s1.robot_vel, vel[:, k])
        assert np.array_equal(s1.robot_theta, theta[:, k])
        assert np.array_equal(ev.reward, r[:, k]) and np.array_equal(ev.outcome, code[:, k])
        near = d_obst[:, k] < 1.0  # the env's clearance, wherever a segment is within reach
        assert np.array_equal(ev.d_obstacle[near], d_obst[near, k])
        assert np.array_equal(ev.d_obstacle < 0, d_obst[:, k] < 0)
    assert (code[0] == OUTCOME_TIMEOUT).any() and (code[1] == OUTCOME_COLLISION_HUMAN).any()
    if kinematics == "holonomic":  # some heading leads into the obstacle
        assert (code[0] == OUTCOME_COLLISION_OBSTACLE).any()


def test_discounted_return_uses_gamma_to_the_t_dt_vp():
    r = [1.0, 1.0, 5.0]
    want = 1 + 0.9**0.25 + 5 * 0.9**0.5
    assert discounted_return(r, 0.9, 0.25, 1.0) == pytest.approx(want)


def test_action_table_has_126_actions_with_crowdnav_speeds():
    t = action_table()
    assert t.shape == (126, 2)
    assert np.allclose(t[0], 0.0)
    sp = np.linalg.norm(t[1:], axis=1).reshape(5, 25)
    want = (np.exp(np.arange(1, 6) / 5) - 1) / (np.e - 1)
    assert np.allclose(sp, want[:, None])
    ang = np.arctan2(t[1:26, 1], t[1:26, 0]) % (2 * np.pi)
    assert np.allclose(np.sort(ang), np.arange(25) * 2 * np.pi / 25)


def _sweep(p0, p1, q0, q1, segs=None):
    e = 1
    d = np.empty(e)
    hit = np.empty(e, dtype=np.int64)
    th = np.empty(e)
    do = np.empty(e)
    to = np.empty(e)
    flat, off = pack_segments([np.zeros((0, 2, 2))] if segs is None else [segs])
    sweep_collisions(
        np.array([p0], float),
        np.array([p1], float),
        np.array([0.3]),
        np.array([q0], float),
        np.array([q1], float),
        np.full((1, len(q0)), 0.3),
        np.ones((1, len(q0)), dtype=bool),
        flat,
        off,
        np.array([0]),
        d,
        hit,
        th,
        do,
        to,
    )
    return d[0], hit[0], th[0], do[0]


def test_collision_with_a_pedestrian_found_mid_step():
    # Robot and pedestrian swap places: both ends 2 m apart, they pass through each other.
    d, hit, t, _ = _sweep([-1, 0], [1, 0], [[1, 0.1]], [[-1, 0.1]])
    assert hit == 0 and d < 0
    # Closest approach 0.1 m centre distance at mid-step; contact when |2 - 4t| ~ 0.592.
    assert t == pytest.approx((2 - math.sqrt(0.36 - 0.01)) / 4, abs=1e-9)
    # The end-of-step positions alone are 2 m apart: an end-only check would miss it.
    d2, hit2, _, _ = _sweep([-1, 0], [1, 0], [[1, 2.0]], [[-1, 2.0]])
    assert hit2 == -1 and d2 == pytest.approx(2.0 - 0.6)


def test_collision_with_an_obstacle_segment_found_mid_step():
    wall = np.array([[[0.0, -1.0], [0.0, 1.0]]])
    _, _, _, d_obst = _sweep([-0.5, 0], [0.5, 0], [[5, 5]], [[5, 5]], wall)
    assert d_obst == pytest.approx(-0.3)  # the path crosses the wall
    _, _, _, d_far = _sweep([-1.0, 0], [-0.6, 0], [[5, 5]], [[5, 5]], wall)
    assert d_far == pytest.approx(0.3)


def _crowd_sim(n=5, e=2):
    cfg = crowd_preset(n)
    sim = Simulator(cfg, e)
    st = sim.new_state()
    rngs = [np.random.default_rng(10 + i) for i in range(e)]
    for i in range(e):
        sim.reset_env(st, i, rngs[i])
    return sim, st, rngs


def test_step_is_pure_without_inplace():
    sim, st, rngs = _crowd_sim()
    before = st.copy()
    act = np.tile([0.0, 1.0], (2, 1))
    s1, ev1 = sim.step(st, act, rngs)
    for name in ("robot_pos", "ped_pos", "ped_vel", "t", "ped_hist"):
        assert np.array_equal(getattr(st, name), getattr(before, name))
    s2, ev2 = sim.step(st, act, rngs)
    assert np.array_equal(s1.ped_pos, s2.ped_pos)
    assert np.array_equal(ev1.reward, ev2.reward)
    assert np.allclose(s1.robot_pos, st.robot_pos + [0.0, 0.25])
    assert np.all(s1.t == 1)


def test_robot_reaching_goal_is_success_and_terminal():
    sim, st, rngs = _crowd_sim(n=0, e=1)
    st.robot_pos[0] = st.robot_goal[0] - [0.0, 0.4]
    s, ev = sim.step(st, np.array([[0.0, 1.0]]), rngs)
    assert ev.outcome[0] == OUTCOME_SUCCESS and ev.terminated[0] and ev.reward[0] == 5.0


def test_pedestrian_collision_is_terminal_with_its_reward():
    sim, st, rngs = _crowd_sim(n=1, e=1)
    st.ped_pos[0, 0] = st.robot_pos[0] + [0.0, 0.7]
    st.ped_goal[0, 0] = st.ped_wp[0, 0, 0] = st.ped_pos[0, 0]
    st.ped_vel[0, 0] = 0.0
    _, ev = sim.step(st, np.array([[0.0, 1.0]]), rngs)
    assert ev.outcome[0] == OUTCOME_COLLISION_HUMAN and ev.reward[0] == -0.5


def test_layout_episode_obstacle_collision_and_truncation():
    cfg = EnvConfig().replace(scenario={"n_humans": 0})
    sim = Simulator(cfg, 1)
    st = sim.new_state()
    rng = np.random.default_rng(3)
    sim.reset_env(st, 0, rng)
    lay = sim.layout(0)
    assert st.layout[0] == 0 and lay.name == "procthor/house_100"
    # Drive straight in one direction until something is hit: the walls enclose the house.
    for _ in range(200):
        st, ev = sim.step(st, np.array([[1.0, 0.0]]), [rng], inplace=True)
        if ev.terminated[0] or ev.truncated[0]:
            break
    assert ev.outcome[0] in (OUTCOME_COLLISION_OBSTACLE, 4)
    if ev.outcome[0] == OUTCOME_COLLISION_OBSTACLE:
        assert ev.reward[0] == -0.25
    else:
        assert st.t[0] == cfg.max_steps and ev.truncated[0] and not ev.terminated[0]


def test_pedestrians_route_around_furniture_and_take_new_goals():
    cfg = EnvConfig().replace(scenario={"n_humans": 6, "humans_per_m2": 0.0})
    sim = Simulator(cfg, 1)
    st = sim.new_state()
    rng = np.random.default_rng(0)
    sim.reset_env(st, 0, rng)
    goals0 = st.ped_goal.copy()
    for _ in range(400):
        st, _ = sim.step(st, np.zeros((1, 2)), [rng], inplace=True)
    assert np.all(np.isfinite(st.ped_pos))
    assert (np.linalg.norm(st.ped_goal - goals0, axis=-1)[0, :6] > 1e-6).any()
    # No pedestrian ends up inside furniture or walls (clearance of the 5 cm grid).
    lay = sim.layout(0)
    rc = np.floor((st.ped_pos[0, :6] - lay.origin_m) / lay.resolution_m).astype(int)[:, ::-1]
    assert np.all(lay.clearance_m()[rc[:, 0], rc[:, 1]] > 0.2)


def test_config_yaml_round_trip_and_validation():
    cfg = EnvConfig().replace(scenario={"n_humans": 7}, reward={"goal": 4.0})
    assert EnvConfig.from_yaml(cfg.to_yaml()) == cfg
    with pytest.raises(ConfigError, match="kinematics.*holonomic"):
        EnvConfig.from_dict({"robot": {"kinematics": "tank"}})
    with pytest.raises(ConfigError, match="unknown key.*radius"):
        EnvConfig.from_dict({"robot": {"radius": 0.3}})
    with pytest.raises(ConfigError, match="n_humans"):
        EnvConfig().replace(scenario={"n_humans": 30})


def test_small_layout_holds_as_many_pedestrians_as_fit():
    # 12.9 m2 of free floor: 10 pedestrians with the spawn separation do not always fit.
    cfg = EnvConfig(
        scenario={
            "layouts": ["r2v/84fddc3b9e2acb4f43d450f23c99"],
            "n_humans": 10,
            "humans_per_m2": 0.0,
        }
    )
    sim = Simulator(cfg, 1)
    st = sim.new_state()
    counts = []
    for seed in range(2_000_042, 2_000_050):
        sim.reset_env(st, 0, np.random.default_rng(seed))
        n = int(st.ped_active[0].sum())
        counts.append(n)
        p = st.ped_pos[0, :n]
        gaps = np.linalg.norm(p[:, None] - p[None], axis=-1) + np.eye(n) * 9
        assert gaps.min() >= 2 * cfg.crowd.radius_m + cfg.scenario.spawn_separation_m - 1e-9
    assert min(counts) < 10 and max(counts) == 10


def test_crowd_size_is_capped_by_the_free_floor_unless_asked_for():
    small, large = "procthor/house_100", "procthor/hallway/house_1"  # 20.1 and 194.4 m2 free
    cfg = EnvConfig(scenario={"layouts": [small, large], "n_humans": 10, "humans_per_m2": 0.2})
    sim = Simulator(cfg, 1)
    st = sim.new_state()
    for name in (small, large):
        area = sim.layout(sim.layout_names.index(name)).free_area_m2
        sim.reset_env(st, 0, np.random.default_rng(3), layout=name)
        assert int(st.ped_active[0].sum()) == min(10, round(0.2 * area))
    sim.reset_env(st, 0, np.random.default_rng(3), layout=small)
    assert int(st.ped_active[0].sum()) == 4  # round(0.2 * 20.085)
    # An explicit size is taken as asked; density 0 gives exactly n_humans.
    sim.reset_env(st, 0, np.random.default_rng(3), layout=small, n_humans=8)
    assert int(st.ped_active[0].sum()) == 8
    exact = Simulator(cfg.replace(scenario={"humans_per_m2": 0.0}), 1)
    st = exact.new_state()
    exact.reset_env(st, 0, np.random.default_rng(3), layout=small)
    assert int(st.ped_active[0].sum()) == 10
    with pytest.raises(ConfigError, match="humans_per_m2"):
        EnvConfig().replace(scenario={"humans_per_m2": -0.1})
