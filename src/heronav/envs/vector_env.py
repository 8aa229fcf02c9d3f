"""A native batched HERO-Sim vector env on the batched transition (Gymnasium 1.x vector API,
next-step autoreset): one compiled crowd call and one collision call step every sub-env.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from heronav.envs.hero_env import ActionMap, action_space, check_options
from heronav.envs.info import INFO_KEYS, Kinematics, batch_info
from heronav.envs.observations import Observer, observation_space
from heronav.envs.presets import resolve_config
from heronav.sim import EnvConfig, Simulator


class HeroNavVectorEnv(VectorEnv):
    """``num_envs`` HERO-Sim envs stepped as one batch.

    Equals ``num_envs`` :class:`~heronav.envs.HeroNavEnv` seeded alike: sub-env ``i`` has its own
    generator (``reset(seed=s)`` seeds sub-env ``i`` with ``s + i``, or give a list of seeds), and
    a finished sub-env is reset on the following ``step`` call, whose action for it is ignored
    (``AutoresetMode.NEXT_STEP``); that call returns the first observation, reward 0 and
    ``terminated = truncated = False`` for it.

    Args:
        num_envs: number of sub-envs.
        config: as :class:`~heronav.envs.HeroNavEnv`.
        render_mode: None or ``"rgb_array"`` (frames of sub-env 0).
    """

    metadata = {"render_modes": ["rgb_array"], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 16,
        config: EnvConfig | dict | str | Path | None = None,
        *,
        render_mode: str | None = None,
    ) -> None:
        self.config = resolve_config(config)
        self.num_envs = int(num_envs)
        self.render_mode = render_mode
        self.sim = Simulator(self.config, self.num_envs)
        self.observer = Observer(self.sim)
        self.single_observation_space = observation_space(self.config)
        self.single_action_space = action_space(self.config)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._actions = ActionMap(self.config, self.num_envs)
        self._kin = Kinematics(self.num_envs)
        self.state = self.sim.new_state()
        self._rngs: list[np.random.Generator] = []
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._options: dict[str, Any] = {}
        self._mask_keys = tuple("_" + k for k in INFO_KEYS)

    @property
    def np_random_list(self) -> list[np.random.Generator]:
        """The sub-envs' generators."""
        return self._rngs

    def _reset_one(self, e: int) -> None:
        self.sim.reset_env(
            self.state,
            e,
            self._rngs[e],
            layout=self._options.get("layout"),
            n_humans=self._options.get("n_humans"),
        )
        self.observer.reset_env(self.state, e)
        self._kin.reset_env(e)

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ):
        """Reset the sub-envs (all, or those of ``options["reset_mask"]``)."""
        options = dict(options or {})
        mask = np.asarray(options.pop("reset_mask", np.ones(self.num_envs, dtype=bool)))
        options = check_options(options)
        if "scenario" in options or "crowd_rule" in options:
            raise ValueError("reset options: the vector env's scenario is fixed by its config")
        self._options = options
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed: expected {self.num_envs} seeds, got {len(seeds)}")
        if not self._rngs:
            self._rngs = [seeding.np_random(s)[0] for s in seeds]
        else:
            for i, s in enumerate(seeds):
                if s is not None:
                    self._rngs[i] = seeding.np_random(s)[0]
        for e in np.flatnonzero(mask):
            self._reset_one(int(e))
        self._autoreset[mask] = False
        obs = self.observer.observe(self.state)
        info = batch_info(self.config, self.state, self.observer.n_visible)
        return obs, self._vector_info(info)

    def _vector_info(self, info: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        ones = np.ones(self.num_envs, dtype=bool)
        info.update(dict.fromkeys(self._mask_keys, ones))
        return info

    def step(self, actions):
        """Step every sub-env; sub-envs that finished on the previous call are reset instead."""
        params = self._actions(actions)
        reset_now = self._autoreset.copy()
        params[reset_now] = 0.0
        # Sub-envs due for a reset start their new episode now; the batched step then runs
        # over them too (one call for all) but their rows are restored from the fresh episode
        # and they draw from a throwaway generator, so each sub-env's own generator sees
        # exactly the draws of a single env.
        fresh_rows = {}
        for e in np.flatnonzero(reset_now):
            self._reset_one(int(e))
            fresh_rows[int(e)] = self.state.take(int(e))
        rngs = (
            [
                seeding.np_random(0)[0] if reset_now[e] else self._rngs[e]
                for e in range(self.num_envs)
            ]
            if fresh_rows
            else self._rngs
        )
        self.state, ev = self.sim.step(self.state, params, rngs, inplace=True)
        jerk = self._kin.update(self.state.robot_vel, self.config.dt_s)
        for e, row in fresh_rows.items():
            self.state.put(e, row)
            self._kin.reset_env(e)
        # The observation first: it counts the visible pedestrians of this state for the info.
        obs = self.observer.observe(self.state)
        info = batch_info(self.config, self.state, self.observer.n_visible, ev, jerk)
        reward = ev.reward.copy()
        term = ev.terminated.copy()
        trunc = ev.truncated.copy()
        if fresh_rows:
            fresh = batch_info(self.config, self.state, self.observer.n_visible)
            for k in info:
                info[k] = np.where(reset_now, fresh[k], info[k])
            reward[reset_now] = 0.0
            term[reset_now] = False
            trunc[reset_now] = False
        self._autoreset = term | trunc
        return obs, reward, term, trunc, self._vector_info(info)

    def render(self):
        """A frame of sub-env 0."""
        if self.render_mode is None:
            return None
        from heronav.envs.render import draw_frame

        return draw_frame(self.sim, [self.state.take(0)], env_index=0)
