"""The Gymnasium contract of every registered id, determinism, and vector == single envs."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import heronav.envs
from heronav.envs import ENV_IDS, INFO_KEYS, HeroNavEnv, HeroNavVectorEnv
from heronav.sim import EnvConfig

FAST = EnvConfig().replace(scenario={"n_humans": 6})


@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
def test_check_env_without_warnings(env_id):
    env = gym.make(env_id)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)
    assert [str(w.message) for w in caught] == []
    env.close()


def _rollout(env, seed, n=60, options=None):
    obs, info = env.reset(seed=seed, options=options)
    rng = np.random.default_rng(0)
    out = [(obs, info)]
    for _ in range(n):
        obs, r, term, trunc, info = env.step(env.action_space.sample() * 0 + rng.integers(126))
        out.append((obs, r, term, trunc, info))
        if term or trunc:
            obs, info = env.reset()
            out.append((obs, info))
    return out


def _equal(a, b):
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    if isinstance(a, tuple | list):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b, strict=True))
    return np.array_equal(np.asarray(a), np.asarray(b))


@pytest.mark.parametrize("config", ["crowd", FAST])
def test_same_seed_same_rollout(config):
    a = _rollout(HeroNavEnv(config), 123)
    b = _rollout(HeroNavEnv(config), 123)
    assert _equal(a, b)
    c = _rollout(HeroNavEnv(config), 124)
    assert not _equal(a, c)


def test_info_is_flat_primitive_with_the_same_keys_every_step():
    env = HeroNavEnv("crowd")
    _, info = env.reset(seed=1)
    assert tuple(info) == INFO_KEYS
    for _ in range(60):
        _, _, term, trunc, info = env.step(1 + 4 * 25 + 6)
        assert tuple(info) == INFO_KEYS
        assert all(type(v) in (bool, int, float) for v in info.values())
        if term or trunc:
            break
    assert info["outcome"] in (1, 2, 3, 4)
    assert info["is_success"] == (info["outcome"] == 1)


def test_observation_window_and_padding():
    env = HeroNavEnv(FAST.replace(observation={"velocities": True}))
    obs, _ = env.reset(seed=5)
    assert obs["local_map"].shape == (16, 64, 64) and obs["local_map"].dtype == np.uint8
    assert obs["humans"].shape == (20, 9, 2)
    st = env.state
    d = np.abs(st.ped_pos[0] - st.robot_pos[0])
    inside = st.ped_active[0] & (d <= 3.2).all(axis=1)
    assert np.array_equal(obs["humans_mask"].astype(bool), inside)
    assert np.all(obs["humans"][~inside] == 0) and np.all(obs["humans_velocity"][~inside] == 0)
    assert obs["humans_mask"][6:].sum() == 0  # padded slots


def test_reset_options_choose_layout_crowd_size_and_scenario():
    env = HeroNavEnv(FAST)
    _, info = env.reset(seed=0, options={"n_humans": 3})
    assert info["n_humans"] == 3
    _, info = env.reset(seed=0, options={"scenario": "crowd", "n_humans": 4})
    assert info["n_humans"] == 4 and info["layout"] == -1
    assert np.allclose(env.state.robot_pos[0], [0, -4]) and np.allclose(
        env.state.robot_goal[0], [0, 4]
    )
    with pytest.raises(ValueError, match="allowed"):
        env.reset(seed=0, options={"humans": 3})


@pytest.mark.parametrize("config", ["crowd", FAST])
def test_vector_env_equals_single_envs(config):
    n, steps = 3, 70
    seeds = [11, 12, 13]
    venv = HeroNavVectorEnv(n, config)
    envs = [HeroNavEnv(config) for _ in range(n)]
    vobs, _ = venv.reset(seed=seeds)
    sobs = [e.reset(seed=s)[0] for e, s in zip(envs, seeds, strict=True)]
    for i, o in enumerate(sobs):
        assert all(np.array_equal(vobs[k][i], o[k]) for k in o)
    rng = np.random.default_rng(1)
    pending = [False] * n
    for _ in range(steps):
        acts = rng.integers(0, 126, n)
        vobs, vr, vt, vtr, vinfo = venv.step(acts)
        for i, env in enumerate(envs):
            if pending[i]:
                o, inf = env.reset()
                r, t, tr = 0.0, False, False
                pending[i] = False
            else:
                o, r, t, tr, inf = env.step(int(acts[i]))
                pending[i] = t or tr
            for k in o:
                assert np.array_equal(vobs[k][i], o[k]), k
            assert vr[i] == r and vt[i] == t and vtr[i] == tr
            assert all(vinfo[k][i] == inf[k] for k in INFO_KEYS)


def test_make_vec_uses_the_native_vector_env():
    venv = gym.make_vec("HeroNav-Crowd-v0", num_envs=4, vectorization_mode="vector_entry_point")
    assert isinstance(venv.unwrapped, heronav.envs.HeroNavVectorEnv)
    obs, _ = venv.reset(seed=0)
    assert obs["robot"].shape == (4, 8)


def test_shipped_yaml_configs_equal_the_presets():
    from pathlib import Path

    from heronav.envs import PRESETS

    root = Path(__file__).resolve().parents[2] / "configs"
    for name, cfg in PRESETS.items():
        assert EnvConfig.from_yaml(root / f"env_{name.replace('-', '_')}.yaml") == cfg
