"""HERO in open space does not depend on the world's orientation: the map channel reads its
world-frame inputs in the episode's frame (start-to-goal straight ahead), so a rotated open
world gives the same values; in the crowd setting that frame is the world's."""

from __future__ import annotations

import numpy as np
import pytest

from heronav.bench.runners import MethodSpec
from heronav.envs.vector_env import HeroNavVectorEnv
from heronav.policies.lookahead import shipped_checkpoint
from heronav.sim import crowd_preset
from heronav.sim.actions import N_HEADINGS, N_SPEEDS


def _policy_env():
    cfg = crowd_preset(0)
    spec = MethodSpec("hero", checkpoint=str(shipped_checkpoint("crowd", "l")))
    pol, cfg = spec.build(cfg)
    return pol, cfg.replace(action="continuous")


def _q(pol, cfg, start, goal, steps: int = 0) -> np.ndarray:
    """Q of every action at step ``steps`` of an open-space episode from ``start`` to ``goal``
    (no pedestrians), after ``steps`` steps of the action toward the goal."""
    venv = HeroNavVectorEnv(1, cfg)
    venv.reset(seed=[3])
    st = venv.state
    st.robot_pos[0], st.robot_goal[0] = start, goal
    d = np.subtract(goal, start)
    st.robot_theta[0] = np.arctan2(d[1], d[0])
    for _ in range(steps + 1):
        o = pol.observe(venv.sim, venv.state)
        q = pol.q_values(venv.sim, venv.state, o)[0]
        if _ < steps:
            venv.step((d / np.linalg.norm(d))[None].astype(np.float32))
    return q


@pytest.mark.parametrize("k", [3, 12, 19])
def test_values_are_the_same_in_a_rotated_open_world(k):
    """Rotating the world by k headings of the action set (k * 2 pi / 25) permutes the actions:
    action (speed, heading h) there is (speed, h - k) here, with the same value."""
    pol, cfg = _policy_env()
    start, goal = np.array([0.0, -4.0]), np.array([0.0, 4.0])
    a = k * 2 * np.pi / N_HEADINGS
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    for steps in (0, 3):
        q0 = _q(pol, cfg, start, goal, steps)
        q1 = _q(pol, cfg, rot @ start + [1.5, -2.0], rot @ goal + [1.5, -2.0], steps)
        moved0 = q0[1:].reshape(N_SPEEDS, N_HEADINGS)
        moved1 = np.roll(q1[1:].reshape(N_SPEEDS, N_HEADINGS), -k, axis=1)
        np.testing.assert_allclose(moved1, moved0, atol=2e-4)
        assert abs(q1[0] - q0[0]) < 2e-4  # stop


def test_the_crowd_setting_keeps_the_world_frame():
    """CrowdNav's episodes go from (0, -r) to (0, r): their frame is exactly 0."""
    pol, cfg = _policy_env()
    venv = HeroNavVectorEnv(2, crowd_preset(5).replace(action="continuous"))
    venv.reset(seed=[0, 1])
    pol.observe(venv.sim, venv.state)
    assert np.array_equal(pol.frame, np.zeros(2))
    # kept through the episode, set again at the next start
    pol.frame[:] = 0.5
    venv.step(np.zeros((2, 2), np.float32))
    pol.observe(venv.sim, venv.state)
    assert np.array_equal(pol.frame, [0.5, 0.5])


def test_turn_actions_undoes_the_turn_of_the_world():
    """A world turned by k headings: its action (s, h) moves where the original's (s, h + k)
    moves; turn_actions maps the turned world's scores back onto the original's actions."""
    from heronav.policies.discrete import turn_actions, turn_state
    from heronav.sim.actions import action_table

    venv = HeroNavVectorEnv(2, crowd_preset(3).replace(action="continuous"))
    venv.reset(seed=[0, 1])
    turns = np.array([4, 21])
    turned = turn_state(venv.state, turns)
    # distances are kept
    d0 = np.linalg.norm(venv.state.ped_pos - venv.state.robot_pos[:, None], axis=-1)
    d1 = np.linalg.norm(turned.ped_pos - turned.robot_pos[:, None], axis=-1)
    np.testing.assert_allclose(d1, d0, atol=1e-12)
    table = action_table()
    # a score per action: the x velocity each action gives in the turned world, mapped back,
    # is the x velocity in the turned frame of the original world's action
    for e, k in enumerate(turns):
        a = -2 * np.pi / N_HEADINGS * k
        rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        q_turned = table[:, 0][None].repeat(2, 0)
        back = turn_actions(q_turned, turns)[e]
        np.testing.assert_allclose(back, (table @ rot.T)[:, 0], atol=1e-12)


@pytest.mark.parametrize("method", ["sg-d3qn", "rgl"])
def test_graph_baselines_score_a_turned_open_world_alike(method):
    from heronav.policies.graph_checkpoint import shipped_graph_checkpoint

    spec = MethodSpec(method, checkpoint=str(shipped_graph_checkpoint(method, "crowd", "l")))
    pol, cfg = spec.build(crowd_preset(0))
    cfg = cfg.replace(action="continuous")
    k = 9
    a = k * 2 * np.pi / N_HEADINGS
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    start, goal = np.array([0.0, -4.0]), np.array([0.0, 4.0])
    q0 = _q(pol, cfg, start, goal)
    q1 = _q(pol, cfg, rot @ start, rot @ goal)
    moved0 = q0[1:].reshape(N_SPEEDS, N_HEADINGS)
    moved1 = np.roll(q1[1:].reshape(N_SPEEDS, N_HEADINGS), -k, axis=1)
    # the search expands the top-scored actions: near ties may pick others after the turn's
    # rounding, so the scores are compared where both searched, and the choice must agree
    both = np.isfinite(moved0) & np.isfinite(moved1)
    assert both.sum() >= 2  # RGL scores its w = 2 best actions, SG-D3QN its w = 10
    np.testing.assert_allclose(moved1[both], moved0[both], atol=2e-4)
    assert np.argmax(moved1) == np.argmax(moved0)
