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
