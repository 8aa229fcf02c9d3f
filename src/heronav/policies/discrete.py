"""What the lookahead policies (HERO and the graph baselines) share: the 126 actions, the
discount per step, the env's kernel parameters, their own observer, the epsilon-greedy choice
over the action set and the continuous env actions of a choice (paper section 4: the action
set; DESIGN.md "Learning": exploration over the action set)."""

from __future__ import annotations

from typing import Any

import numpy as np

from heronav.envs.observations import Observer
from heronav.sim import EnvConfig, Simulator, WorldState, action_table, kernel_params


class ActionSetPolicy:
    """A policy scoring the action set of ``E`` envs at once (:meth:`q_values`, the subclass's)
    and choosing by :meth:`act` (indices) or :meth:`actions` (continuous env actions, the
    evaluation runner's protocol)."""

    def __init__(self, env_cfg: EnvConfig) -> None:
        self.env_cfg = env_cfg
        rb = env_cfg.robot
        self.table = action_table(rb.v_pref, rb.kinematics, rb.rotation_max_rad)
        self.gamma_step = env_cfg.reward.gamma ** (env_cfg.dt_s * rb.v_pref)
        self._par = kernel_params(env_cfg)
        self._observer: Observer | None = None
        self._sim: Simulator | None = None
        self.last_q: np.ndarray | None = None

    def observer(self, sim: Simulator) -> Observer:
        """The policy's own observer of ``sim`` (the env's observation model)."""
        if self._sim is not sim:
            self._sim, self._observer = sim, Observer(sim)
        assert self._observer is not None
        return self._observer

    def _observation(self, sim: Simulator, state: WorldState) -> dict[str, np.ndarray]:
        """The env's observation of every env (an episode's first step resets its env's
        observer state, e.g. the cumulative map)."""
        ob = self.observer(sim)
        for e in np.flatnonzero(state.t == 0):
            ob.reset_env(state, int(e))
        return ob.observe(state)

    def observe(self, sim: Simulator, state: WorldState) -> Any:
        """What a decision reads (the subclass's)."""
        raise NotImplementedError

    def q_values(self, sim: Simulator, state: WorldState, o: Any) -> np.ndarray:
        """``(E, A)`` scores of every action (``-inf``: not to be chosen)."""
        raise NotImplementedError

    def explore_mask(self, q: np.ndarray) -> np.ndarray | None:
        """``(E, A)`` the actions exploration draws from, or None for all of them."""
        return None

    def act(
        self,
        sim: Simulator,
        state: WorldState,
        *,
        epsilon: float = 0.0,
        rng: np.random.Generator | None = None,
        observed: Any = None,
    ) -> np.ndarray:
        """``(E,)`` action indices: the argmax of :meth:`q_values`, or with probability
        ``epsilon`` a uniformly random action (of :meth:`explore_mask`'s, where it has one)."""
        o = observed if observed is not None else self.observe(sim, state)
        q = self.q_values(sim, state, o)
        self.last_q = q
        act = np.argmax(q, axis=1)
        if epsilon > 0:
            if rng is None:
                raise ValueError("rng: epsilon-greedy needs a generator")
            explore = rng.random(state.n_env) < epsilon
            allowed = self.explore_mask(q)
            if allowed is not None:  # uniform over the actions left in
                k = (rng.random(state.n_env) * allowed.sum(axis=1)).astype(np.int64)
                rand = np.argmax(np.cumsum(allowed, axis=1) > k[:, None], axis=1)
            else:
                rand = rng.integers(0, q.shape[1], state.n_env)
            act = np.where(explore, rand, act)
        return act

    def actions(self, sim: Simulator, state: WorldState) -> np.ndarray:
        """Continuous env actions (``[-1, 1]^2``) equal to the chosen discrete actions."""
        params = self.table[self.act(sim, state)]
        rb = self.env_cfg.robot
        if rb.kinematics == "holonomic":
            return params / rb.v_pref
        return np.stack(
            (params[:, 0] / rb.v_pref * 2.0 - 1.0, params[:, 1] / rb.rotation_max_rad), axis=1
        )


__all__ = ["ActionSetPolicy"]
