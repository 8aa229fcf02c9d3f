"""Stable-Baselines3 trains on the registered envs as they are (``gymnasium.make`` ids, dict
observations, ``MultiInputPolicy``): its env checker accepts them, PPO and DQN learn a few
thousand steps with finite returns, and a saved model loads and predicts the same actions."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest

import heronav.envs  # noqa: F401  (registers the ids)

sb3 = pytest.importorskip("stable_baselines3")
from stable_baselines3.common.env_checker import check_env  # noqa: E402
from stable_baselines3.common.evaluation import evaluate_policy  # noqa: E402
from stable_baselines3.common.monitor import Monitor  # noqa: E402

CROWD_ID = "HeroNav-Crowd-v0"
"""CrowdNav's circle crossing, no map (discrete actions)."""
HERO_ID = "HeroNav-v0"
"""Crowd+env on the training layouts, local map on (discrete actions)."""


@pytest.fixture(autouse=True)
def _one_torch_thread():
    """One intra-op thread: the nets are small and the test machine is shared."""
    import torch

    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


def _env(env_id: str, seed: int = 0) -> gym.Env:
    env = Monitor(gym.make(env_id))
    env.reset(seed=seed)
    env.action_space.seed(seed)
    return env


def _observations(env_id: str, n: int = 6) -> list[dict[str, np.ndarray]]:
    env = gym.make(env_id)
    out = []
    for k in range(n):
        obs, _ = env.reset(seed=1000 + k)
        out.append(obs)
    env.close()
    return out


def _check_trained(model, cls, env_id: str, tmp_path) -> None:
    """Finite training and evaluation returns; save, load, same deterministic actions."""
    returns = [ep["r"] for ep in model.ep_info_buffer]
    assert returns, "no episode finished during training"
    assert np.isfinite(returns).all(), returns
    mean, std = evaluate_policy(model, _env(env_id, seed=7), n_eval_episodes=3)
    assert np.isfinite(mean) and np.isfinite(std)
    path = tmp_path / f"{cls.__name__.lower()}.zip"
    model.save(path)
    loaded = cls.load(path, device="cpu")
    for obs in _observations(env_id):
        a, _ = model.predict(obs, deterministic=True)
        b, _ = loaded.predict(obs, deterministic=True)
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("env_id", [CROWD_ID, HERO_ID, "HeroNav-Crowd-Continuous-v0"])
def test_sb3_env_checker_accepts_the_env(env_id):
    """SB3's checker passes. Its warnings are heuristics on 3-D leaves (``humans (20, 9, 2)``
    float32 and ``local_map (16, 64, 64)`` uint8 in [0, 1] "look like images"); SB3's
    ``is_image_space`` wants uint8 in [0, 255], so ``MultiInputPolicy`` flattens both."""
    env = gym.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(env.unwrapped, warn=True)
    env.close()


def test_ppo_learns_on_the_crowd_env(tmp_path):
    from stable_baselines3 import PPO

    model = PPO(
        "MultiInputPolicy",
        _env(CROWD_ID),
        n_steps=256,
        batch_size=64,
        n_epochs=2,
        seed=0,
        device="cpu",
    )
    model.learn(total_timesteps=2048)
    _check_trained(model, PPO, CROWD_ID, tmp_path)


def test_ppo_learns_on_the_hero_env(tmp_path):
    """Crowd+env with its local map. ``MultiInputPolicy`` flattens the 16 x 64 x 64 map into
    65,536 inputs (not an SB3 image space: uint8 in [0, 1], not [0, 255]), so the default
    64-64 MLPs spend most of the time in their first layers: 16 units here."""
    from stable_baselines3 import PPO

    model = PPO(
        "MultiInputPolicy",
        _env(HERO_ID),
        n_steps=256,
        batch_size=64,
        n_epochs=2,
        policy_kwargs={"net_arch": [16]},
        seed=0,
        device="cpu",
    )
    model.learn(total_timesteps=1024)
    _check_trained(model, PPO, HERO_ID, tmp_path)


def test_dqn_learns_on_the_discrete_crowd_env(tmp_path):
    from stable_baselines3 import DQN

    model = DQN(
        "MultiInputPolicy",
        _env(CROWD_ID),
        buffer_size=5_000,
        learning_starts=256,
        train_freq=4,
        batch_size=32,
        target_update_interval=250,
        seed=0,
        device="cpu",
    )
    model.learn(total_timesteps=2048)
    _check_trained(model, DQN, CROWD_ID, tmp_path)
