"""``benchmarks/env_throughput.py`` measures the crowds its rows name (issue #4)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from heronav.envs import HeroNavVectorEnv

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "env_throughput.py"


def _script():
    spec = importlib.util.spec_from_file_location("env_throughput", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("n", [5, 10])
def test_layout_rows_hold_the_crowd_they_name(n):
    """The crowd+env default caps ``house_100`` (20 m² of free floor) at 4 pedestrians; the
    benchmark's layout rows switch the cap off, so a row of ``n`` steps ``n`` pedestrians."""
    cfg = _script()._cfg("crowd+env", n, "procthor/house_100")
    venv = HeroNavVectorEnv(4, cfg)
    venv.reset(seed=0)
    assert venv.sim.layout_names == ("procthor/house_100",)
    assert venv.state.ped_active.sum(axis=1).tolist() == [n] * 4


def test_crowd_rows_hold_the_crowd_they_name():
    cfg = _script()._cfg("crowd", 10, "procthor/house_100")
    venv = HeroNavVectorEnv(2, cfg)
    venv.reset(seed=0)
    assert venv.state.ped_active.sum(axis=1).tolist() == [10, 10]
    assert (venv.state.layout == -1).all()


def test_the_hero_row_makes_the_registered_env_and_its_native_vector_env():
    import gymnasium as gym

    mod = _script()
    assert mod.HERO_ID == "HeroNav-v0" and mod.ENV_IDS[mod.HERO_ID] == mod.HERO_PRESET
    assert mod.resolve_config(mod.HERO_PRESET).scenario.split == "train"
    env = gym.make("HeroNav-House-v0")  # the same functions on a one-layout preset
    env.reset(seed=0)
    env.action_space.seed(0)
    rate, alone, ms, crowd = mod.hero_single(env, 0.05)
    assert rate > 0 and alone >= rate and ms >= 0 and 0 < crowd <= 10
    venv = gym.make_vec("HeroNav-House-v0", num_envs=2, vectorization_mode="vector_entry_point")
    assert isinstance(venv.unwrapped, HeroNavVectorEnv)
    venv.reset(seed=0)
    rate, alone, ms, crowd = mod.hero_batched(venv, 0.05)
    assert rate > 0 and alone >= rate and 0 < crowd <= 10
    assert "reset_env" not in vars(venv.unwrapped.sim)  # the timing wrapper is removed
