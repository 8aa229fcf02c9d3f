"""Gymnasium envs of HERO-Sim (paper sections 3, 4, 6.1): the single env, the native batched
vector env, observations (their window maps: ``window_maps.py``), ``info``, presets and
rendering. Importing this module registers the ids of ``ENV_IDS`` (``HeroNav-v0`` and the named
presets); ``gym.make("heronav.envs:HeroNav-v0")`` imports it for you.
"""

import gymnasium as gym

from heronav.envs.hero_env import RESET_OPTIONS, ActionMap, HeroNavEnv, action_space
from heronav.envs.info import INFO_KEYS
from heronav.envs.observations import Observer, observation_space
from heronav.envs.presets import ENV_IDS, PRESETS, resolve_config
from heronav.envs.vector_env import HeroNavVectorEnv


def register_envs() -> None:
    """Register every id of ``ENV_IDS`` (idempotent)."""
    for env_id, preset in ENV_IDS.items():
        if env_id in gym.registry:
            continue
        gym.register(
            id=env_id,
            entry_point="heronav.envs.hero_env:HeroNavEnv",
            vector_entry_point="heronav.envs.vector_env:HeroNavVectorEnv",
            kwargs={"config": preset},
        )


register_envs()

__all__ = [
    "ENV_IDS",
    "INFO_KEYS",
    "PRESETS",
    "RESET_OPTIONS",
    "ActionMap",
    "HeroNavEnv",
    "HeroNavVectorEnv",
    "Observer",
    "action_space",
    "observation_space",
    "register_envs",
    "resolve_config",
]
