"""Hypothesis arrays given to the env's ``step`` and to the crowd API: a finite continuous action
acts as its clipped value, a non-finite one is refused before the state moves; a non-finite
value anywhere in the crowd's arrays is refused naming its argument, never propagated."""

from datetime import timedelta

import numpy as np
import pytest

from heronav.crowd import orca_velocities

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from hypothesis.extra import numpy as hnp  # noqa: E402

FUZZ = settings(
    max_examples=40,
    deadline=timedelta(seconds=10),  # a hang, not a slow machine
    derandomize=True,  # the same corpus on every run
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],  # module-scoped envs
)


def _step_from_seed(env, action, seed: int = 5):
    env.reset(seed=seed)
    obs, reward, *_ = env.step(action)
    return obs, reward, env.unwrapped.state.robot_vel[0].copy()


@FUZZ
@given(
    action=hnp.arrays(
        st.sampled_from([np.float16, np.float32, np.float64, np.int32]),
        (2,),
        elements=st.floats(-1e4, 1e4, allow_nan=False, width=16),
    )
)
def test_a_finite_continuous_action_acts_as_its_clipped_value(action, continuous_env):
    obs, reward, vel = _step_from_seed(continuous_env, action)
    clipped = np.clip(action.astype(np.float64), -1.0, 1.0)
    ref_obs, ref_reward, ref_vel = _step_from_seed(continuous_env, clipped)
    np.testing.assert_array_equal(vel, ref_vel)
    assert reward == ref_reward
    for k in obs:
        assert np.isfinite(obs[k]).all()
        np.testing.assert_array_equal(obs[k], ref_obs[k])
    v_pref = continuous_env.unwrapped.config.robot.v_pref
    assert np.linalg.norm(vel) <= v_pref * (1 + 1e-12)  # the norm is clipped to v_pref


@FUZZ
@given(
    action=hnp.arrays(
        st.sampled_from([np.float16, np.float32, np.float64]),
        (2,),
        elements=st.one_of(st.floats(-2, 2, width=16), st.sampled_from([np.nan, np.inf, -np.inf])),
    ).filter(lambda a: not np.isfinite(a).all())
)
def test_a_non_finite_continuous_action_never_reaches_the_state(
    action, continuous_env, refused_action
):
    refused_action(continuous_env, action, "expected finite numbers")


ARGS = ("positions", "velocities", "pref_velocities", "radii", "max_speeds")


@settings(FUZZ, max_examples=50)
@given(arg=st.sampled_from(ARGS), n=st.integers(1, 6), batch=st.booleans(), data=st.data())
def test_a_non_finite_crowd_value_anywhere_is_refused_naming_its_argument(arg, n, batch, data):
    lead = (2, n) if batch else (n,)
    pos = data.draw(
        hnp.arrays(np.float64, (*lead, 2), elements=st.floats(-5, 5)), label="positions"
    )
    pos = pos + 3.0 * np.arange(n)[:, None]  # agents apart: every case is a well-posed one
    args = [pos, np.zeros((*lead, 2)), np.zeros((*lead, 2)), np.full(lead, 0.3), np.ones(lead)]
    k = ARGS.index(arg)
    spoiled = args[k].copy()
    flat = spoiled.reshape(-1)
    flat[data.draw(st.integers(0, flat.size - 1), label="at")] = data.draw(
        st.sampled_from([np.nan, np.inf, -np.inf]), label="value"
    )
    args[k] = spoiled
    with pytest.raises(ValueError) as err:
        orca_velocities(*args, None)
    msg = str(err.value)
    assert msg.startswith(f"{arg}: expected finite"), msg
    # the same call with a good value there is fine and finite
    args[k] = np.where(np.isfinite(spoiled), spoiled, 0.3 if arg in ("radii", "max_speeds") else 0)
    assert np.isfinite(orca_velocities(*args, None)).all()
