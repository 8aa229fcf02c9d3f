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
    """Actions -> the transition's action parameters (:mod:`heronav.sim.actions`).

    Args:
        cfg: the env's config.
        n_env: how many actions each call takes (one per sub-env).

    A call checks the actions and raises ``ValueError`` naming them: a discrete action is an
    integer in ``[0, 126)`` (``n_env`` of them, in any shape); continuous actions are finite
    numbers, ``n_env`` rows of 2. A continuous component outside ``[-1, 1]`` is clipped to it
    (and a holonomic velocity's norm to ``v_pref``), as :func:`heronav.sim.continuous_to_params`
    documents.
    """

    def __init__(self, cfg: EnvConfig, n_env: int = 1) -> None:
        self.cfg = cfg
        self.n_env = n_env
        r = cfg.robot
        self.table = action_table(r.v_pref, r.kinematics, r.rotation_max_rad)

    def __call__(self, actions: np.ndarray) -> np.ndarray:
        r = self.cfg.robot
        what = "action" if self.n_env == 1 else "actions"
        try:
            a = np.asarray(actions)
        except ValueError as err:  # a ragged sequence
            raise ValueError(f"{what}: not an array ({err})") from None
        if self.cfg.action == "discrete":
            k = len(self.table)
            if a.dtype == np.bool_ or not np.issubdtype(a.dtype, np.integer):
                raise ValueError(
                    f"{what}: expected integers in [0, {k}) (Discrete({k})), got "
                    f"{_shown(actions)} of dtype {a.dtype}"
                )
            if a.size != self.n_env:
                raise ValueError(
                    f"{what}: expected {self.n_env} integer(s) in [0, {k}), got shape {a.shape}"
                )
            idx = a.reshape(-1)
            if np.any((idx < 0) | (idx >= k)):
                raise ValueError(f"{what}: {_shown(actions)} outside [0, {k}) (Discrete({k}))")
            return self.table[idx]
        if a.dtype == np.bool_ or not (
            np.issubdtype(a.dtype, np.integer) or np.issubdtype(a.dtype, np.floating)
        ):
            raise ValueError(
                f"{what}: expected real numbers (Box(-1, 1, (2,))), got {_shown(actions)} "
                f"of dtype {a.dtype}"
            )
        if a.ndim == 0 or a.shape[-1] != 2 or a.size != 2 * self.n_env:
            want = "(2,)" if self.n_env == 1 else f"({self.n_env}, 2)"
            raise ValueError(f"{what}: expected shape {want}, got {a.shape}")
        a = a.astype(np.float64).reshape(-1, 2)
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{what}: expected finite numbers, got {_shown(actions)}")
        return continuous_to_params(a, r.v_pref, r.kinematics, r.rotation_max_rad)


def _shown(value: Any) -> str:
    """A short one-line ``repr`` of an action for an error message."""
    text = " ".join(repr(value).split())
    return text if len(text) <= 80 else text[:77] + "..."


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
