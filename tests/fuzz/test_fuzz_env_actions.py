"""Malformed actions to ``step`` (``heronav.envs``): out of range, NaN, inf, wrong shape or
dtype each give a ``ValueError`` naming the action, before the state moves; continuous values
outside ``[-1, 1]`` are clipped (docs/env.md, ``heronav.sim.continuous_to_params``), so they act
as the clipped action, and nothing non-finite reaches an observation."""

import gymnasium as gym
import numpy as np
import pytest

from heronav.envs import HeroNavVectorEnv

RANGE = "outside [0, 126) (Discrete(126))"
INTEGERS = "expected integers in [0, 126)"

DISCRETE_BAD = {
    "126": (126, RANGE),
    "minus_1": (-1, RANGE),
    "huge_int64": (np.int64(2**40), RANGE),
    "uint8_200": (np.uint8(200), RANGE),
    "python_huge": (10**30, INTEGERS),
    "nan": (float("nan"), INTEGERS),
    "inf": (float("inf"), INTEGERS),
    "minus_inf": (-np.inf, INTEGERS),
    "float": (3.7, INTEGERS),
    "integral_float": (3.0, INTEGERS),
    "float_array": (np.array([5.0]), INTEGERS),
    "complex": (1j, INTEGERS),
    "bool": (True, INTEGERS),
    "numpy_bool": (np.bool_(False), INTEGERS),
    "digit_string": ("3", INTEGERS),
    "word": ("stop", INTEGERS),
    "bytes": (b"1", INTEGERS),
    "none": (None, INTEGERS),
    "object": (object(), INTEGERS),
    "dict": ({"action": 3}, INTEGERS),
    "two_actions": ([1, 2], "expected 1 integer(s) in [0, 126), got shape (2,)"),
    "empty_int_array": (np.array([], dtype=np.int64), "got shape (0,)"),
    "nested_two": ([[1, 2]], "got shape (1, 2)"),
    "ragged": ([[1], [1, 2]], "not an array"),
}

CONTINUOUS_BAD = {
    "nan": (np.array([np.nan, 0.0]), "expected finite numbers"),
    "inf": (np.array([0.0, np.inf], np.float32), "expected finite numbers"),
    "both_minus_inf": ([-np.inf, -np.inf], "expected finite numbers"),
    "nan_float16": (np.array([0.5, np.nan], np.float16), "expected finite numbers"),
    "scalar": (0.5, "expected shape (2,), got ()"),
    "three": (np.zeros(3), "expected shape (2,), got (3,)"),
    "one": ([0.1], "expected shape (2,), got (1,)"),
    "two_by_two": (np.zeros((2, 2)), "expected shape (2,), got (2, 2)"),
    "column": (np.zeros((2, 1)), "expected shape (2,), got (2, 1)"),
    "empty": (np.zeros(0), "expected shape (2,), got (0,)"),
    "strings": (np.array(["a", "b"]), "expected real numbers"),
    "digit_strings": (["0.5", "0.5"], "expected real numbers"),
    "none": (None, "expected real numbers"),
    "objects": (np.array([None, 1.0], dtype=object), "expected real numbers"),
    "bools": (np.array([True, False]), "expected real numbers"),
    "complex": (np.array([1j, 0]), "expected real numbers"),
    "ragged": ([[0.1], [0.1, 0.2]], "not an array"),
}


@pytest.fixture(scope="module")
def crowd_env():
    env = gym.make("HeroNav-Crowd-v0")
    yield env
    env.close()


@pytest.fixture(scope="module")
def hero_env():
    env = gym.make("HeroNav-v0")
    yield env
    env.close()


@pytest.mark.parametrize("case", sorted(DISCRETE_BAD))
def test_a_bad_discrete_action_is_named_crowd(case, crowd_env, refused_action):
    refused_action(crowd_env, *DISCRETE_BAD[case])


@pytest.mark.parametrize("case", sorted(DISCRETE_BAD))
def test_a_bad_discrete_action_is_named_hero(case, hero_env, refused_action):
    # an open-space episode of the layout env: the same action map, no layout to build
    refused_action(hero_env, *DISCRETE_BAD[case], options={"scenario": "crowd"})


@pytest.mark.parametrize("case", sorted(CONTINUOUS_BAD))
def test_a_bad_continuous_action_is_named(case, continuous_env, refused_action):
    refused_action(continuous_env, *CONTINUOUS_BAD[case])


@pytest.mark.parametrize(
    "action", [5, np.int64(5), np.int8(5), np.uint16(5), np.array(5), np.array([5]), [5]]
)
def test_every_integer_form_of_an_action_is_the_same_action(action, crowd_env):
    crowd_env.reset(seed=4)
    ref = crowd_env.step(5)[0]
    crowd_env.reset(seed=4)
    obs = crowd_env.step(action)[0]
    for k in ref:
        np.testing.assert_array_equal(obs[k], ref[k])


@pytest.mark.parametrize(
    ("action", "clipped"),
    [([5.0, -5.0], [1.0, -1.0]), ([1.0, 1.0], [1.0, 1.0]), ([0.3, -2.0], [0.3, -1.0]),
     ([1e30, 0.0], [1.0, 0.0]), (np.array([-7, 0], np.int32), [-1.0, 0.0])],
)  # fmt: skip
def test_a_continuous_action_outside_the_box_acts_as_its_clipped_value(
    action, clipped, continuous_env
):
    """docs/env.md: ``Box(-1, 1, (2,))``, velocity / v_p with its norm clipped to v_p."""
    continuous_env.reset(seed=5)
    obs, reward, *_ = continuous_env.step(action)
    vel = continuous_env.unwrapped.state.robot_vel[0].copy()
    continuous_env.reset(seed=5)
    ref_obs, ref_reward, *_ = continuous_env.step(np.asarray(clipped))
    np.testing.assert_array_equal(vel, continuous_env.unwrapped.state.robot_vel[0])
    assert reward == ref_reward and all(np.array_equal(obs[k], ref_obs[k]) for k in obs)
    v_pref = continuous_env.unwrapped.config.robot.v_pref
    want = np.asarray(clipped) * v_pref
    np.testing.assert_allclose(vel, want * min(1.0, v_pref / np.linalg.norm(want)), atol=1e-12)


@pytest.mark.parametrize(
    ("preset", "actions", "words"),
    [
        ("crowd", np.zeros(2, np.int64), "expected 3 integer(s) in [0, 126), got shape (2,)"),
        ("crowd", np.array([0, 126, 3]), RANGE),
        ("crowd", np.array([0.0, 1.0, 2.0]), INTEGERS),
        ("crowd-continuous", np.zeros(2), "expected shape (3, 2), got (2,)"),
        ("crowd-continuous", np.zeros((3, 3)), "expected shape (3, 2), got (3, 3)"),
        ("crowd-continuous", np.full((3, 2), np.nan), "expected finite numbers"),
    ],
)
def test_bad_vector_actions_are_named(preset, actions, words):
    venv = HeroNavVectorEnv(3, preset)
    venv.reset(seed=0)
    before = venv.state.robot_pos.copy()
    with pytest.raises(ValueError) as err:
        venv.step(actions)
    assert str(err.value).startswith("actions: ") and words in str(err.value), str(err.value)
    np.testing.assert_array_equal(venv.state.robot_pos, before)
    obs, reward, *_ = venv.step(venv.action_space.sample())
    assert np.isfinite(reward).all() and all(np.isfinite(v).all() for v in obs.values())
    venv.close()
