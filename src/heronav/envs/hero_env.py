"""The HERO-Sim Gymnasium env (paper sections 3, 4, 6.1; DESIGN.md): a thin wrapper over the
pure transition of :mod:`heronav.sim` that maps actions and observations only.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from heronav.envs.info import Kinematics, batch_info, env_info, step_info
from heronav.envs.observations import Observer, observation_space
from heronav.envs.presets import resolve_config
from heronav.sim import (
    EnvConfig,
    Simulator,
    WorldState,
    action_table,
    continuous_to_params,
)

RESET_OPTIONS: tuple[str, ...] = ("layout", "n_humans", "scenario", "crowd_rule")
"""Keys accepted in ``reset(options=...)``."""


def action_space(cfg: EnvConfig) -> spaces.Space:
    """``Discrete(126)`` or a ``Box(-1, 1, (2,))`` (velocity, or speed and rotation)."""
    if cfg.action == "discrete":
        return spaces.Discrete(action_table().shape[0])
    return spaces.Box(-1.0, 1.0, (2,), np.float32)


class ActionMap:
    """Actions -> the transition's action parameters (:mod:`heronav.sim.actions`)."""

    def __init__(self, cfg: EnvConfig) -> None:
        self.cfg = cfg
        r = cfg.robot
        self.table = action_table(r.v_pref, r.kinematics, r.rotation_max_rad)

    def __call__(self, actions: np.ndarray) -> np.ndarray:
        r = self.cfg.robot
        if self.cfg.action == "discrete":
            return self.table[np.asarray(actions, dtype=np.int64).reshape(-1)]
        a = np.asarray(actions, dtype=np.float64).reshape(-1, 2)
        return continuous_to_params(a, r.v_pref, r.kinematics, r.rotation_max_rad)


def check_options(options: dict[str, Any] | None) -> dict[str, Any]:
    """Validate ``reset`` options; a wrong key names the allowed ones."""
    options = dict(options or {})
    bad = sorted(set(options) - set(RESET_OPTIONS))
    if bad:
        raise ValueError(f"reset options: unknown key(s) {bad}; allowed: {list(RESET_OPTIONS)}")
    if options.get("scenario") not in (None, "crowd", "crowd+env"):
        raise ValueError(f"reset options: scenario {options['scenario']!r} not in crowd, crowd+env")
    return options


class HeroNavEnv(gym.Env):
    """HERO-Sim point navigation among pedestrians in furnished layouts (or open space).

    Observation and action spaces, reward (Eq. 2), termination and ``info``: ``docs/env.md``.

    Args:
        config: an ``EnvConfig``, a dict, a preset name (``heronav.envs.PRESETS``) or a YAML path.
        render_mode: None or ``"rgb_array"``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(
        self,
        config: EnvConfig | dict | str | Path | None = None,
        *,
        render_mode: str | None = None,
    ) -> None:
        self.config = resolve_config(config)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode: {render_mode!r} is not None or 'rgb_array'")
        self.render_mode = render_mode
        self._sims: dict[tuple[str, str], tuple[Simulator, Observer]] = {}
        self.sim, self.observer = self._simulator(self.config)
        self.observation_space = observation_space(self.config)
        self.action_space = action_space(self.config)
        self._actions = ActionMap(self.config)
        self._kin = Kinematics(1)
        self.state: WorldState = self.sim.new_state()
        self._last_info: dict[str, Any] = {}
        self.trajectory: list[WorldState] = []

    def _simulator(self, cfg: EnvConfig) -> tuple[Simulator, Observer]:
        key = (cfg.scenario.kind, cfg.scenario.crowd_rule)
        if key not in self._sims:
            sim = Simulator(cfg, 1)
            self._sims[key] = (sim, Observer(sim))
        return self._sims[key]

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start an episode. ``options``: ``layout`` (name or pool index), ``n_humans``,
        ``scenario`` (``crowd`` or ``crowd+env``), ``crowd_rule``; all draws from ``np_random``."""
        super().reset(seed=seed)
        options = check_options(options)
        cfg = self.config
        if "scenario" in options or "crowd_rule" in options:
            cfg = cfg.replace(
                scenario={
                    "kind": options.get("scenario", cfg.scenario.kind),
                    "crowd_rule": options.get("crowd_rule", cfg.scenario.crowd_rule),
                }
            )
        self.sim, self.observer = self._simulator(cfg)
        self.state = self.sim.new_state()
        self.sim.reset_env(
            self.state,
            0,
            self.np_random,
            layout=options.get("layout"),
            n_humans=options.get("n_humans"),
        )
        self.observer.reset_env(self.state, 0)
        self._kin.reset_env(0)
        self.trajectory = [self.state.copy()]
        obs = self.observer.observe(self.state)
        info = env_info(batch_info(self.sim.cfg, self.state, self.observer.n_visible))
        self._last_info = info
        return {k: v[0] for k, v in obs.items()}, info

    def step(self, action):
        """One step of ``dt_s``; returns ``(obs, reward, terminated, truncated, info)``."""
        sim = self.sim
        self.state, ev = sim.step(self.state, self._actions(action), [self.np_random], inplace=True)
        jerk = self._kin.update(self.state.robot_vel, sim.cfg.dt_s)
        obs = self.observer.observe(self.state)
        info = step_info(sim.cfg, self.state, self.observer.n_visible[0], ev, jerk[0])
        self._last_info = info
        if self.render_mode is not None:
            self.trajectory.append(self.state.copy())
        return (
            {k: v[0] for k, v in obs.items()},
            float(ev.reward[0]),
            bool(ev.terminated[0]),
            bool(ev.truncated[0]),
            info,
        )

    def render(self) -> np.ndarray | None:
        """An RGB frame of the current state (``render_mode="rgb_array"``)."""
        if self.render_mode is None:
            return None
        from heronav.envs.render import draw_frame

        return draw_frame(self.sim, self.trajectory or [self.state], info=self._last_info)
