"""What the lookahead policies (HERO and the graph baselines) share: the 126 actions, the
discount per step, the env's kernel parameters, their own observer, the epsilon-greedy choice
over the action set and the continuous env actions of a choice (paper section 4: the action
set; DESIGN.md "Learning": exploration over the action set)."""

from __future__ import annotations

from typing import Any

import numpy as np

from heronav.envs.observations import Observer
from heronav.sim import (
    OUTCOME_RUNNING,
    OUTCOME_TIMEOUT,
    ActionResults,
    EnvConfig,
    Simulator,
    StepInputs,
    WorldState,
    action_table,
    evaluate_actions,
    kernel_params,
)


def visible_order(mask: np.ndarray) -> np.ndarray:
    """``(E, n)`` each env's visible pedestrian slots first (stable), cut to the most crowded
    view's count (at least one slot): the graphs then have as many nodes as that view, not
    ``max_humans``."""
    order = np.argsort(~mask, axis=1, kind="stable")
    return order[:, : max(int(mask.sum(axis=1).max(initial=0)), 1)]


def action_scale(robot: Any) -> np.ndarray:
    """``(2,)`` the scale of the action parameters of ``robot`` (an
    :class:`~heronav.sim.config.RobotConfig`): ``v_pref`` for both holonomic velocities, the
    speed's ``v_pref`` and the rotation's limit for a unicycle."""
    if robot.kinematics == "holonomic":
        return np.array([robot.v_pref, robot.v_pref])
    return np.array([robot.v_pref, max(robot.rotation_max_rad, 1e-9)])


def nearest_action(table: np.ndarray, params: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """``(E,)`` the action of ``table (A, 2)`` nearest to each of ``params (E, 2)``, distances
    measured after dividing both by ``scale (2,)`` (the expert's demonstrations as indices of
    the action set, for the Q networks' imitation targets)."""
    d = ((table[None] - params[:, None]) / scale) ** 2
    return np.argmin(d.sum(-1), axis=1)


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

    def advance(self, state: WorldState, o: Any) -> Any:
        """Carry the observed state into the policy's memory where it has one (HERO's GRU);
        called where another policy acts for it (an imitation expert). Nothing here."""
        return None

    def transition(
        self,
        sim: Simulator,
        pos: np.ndarray,
        theta: np.ndarray,
        goal: np.ndarray,
        t: np.ndarray,
        q0: np.ndarray,
        q1: np.ndarray,
        active: np.ndarray,
        layout: np.ndarray,
        *,
        timeout_terminal: bool,
    ) -> tuple[ActionResults, np.ndarray]:
        """Every action of ``B`` robots (poses ``pos (B, 2)``, ``theta``, goals, steps ``t``,
        layouts) one step ahead, through the env's transition
        (:func:`heronav.sim.evaluate_actions`), the pedestrians ``active (B, N)`` moving from
        ``q0`` to ``q1 (B, N, 2)``: the results and ``(B, A)`` which steps take no bootstrap
        (a collision or the goal, and the step limit with ``timeout_terminal``)."""
        f64 = np.float64
        b, n = q0.shape[:2]
        out = ActionResults.empty(b, self.table.shape[0])
        c = np.ascontiguousarray
        inp = StepInputs(
            c(pos, f64), c(theta, f64), c(goal, f64), c(t), np.full(b, self.env_cfg.robot.radius_m),
            c(q0, f64), c(q1, f64), np.full((b, n), self.env_cfg.crowd.radius_m), c(active),
            sim.segments, sim.segment_offsets, c(layout),
        )  # fmt: skip
        evaluate_actions(self._par, self.table, inp, out)
        terminal = out.outcome != OUTCOME_RUNNING
        if not timeout_terminal:
            terminal &= out.outcome != OUTCOME_TIMEOUT
        return out, terminal

    def action_index(self, params: np.ndarray) -> np.ndarray:
        """``(E,)`` the action of the set nearest to each of the parameters ``(E, 2)``
        (:func:`nearest_action`)."""
        return nearest_action(self.table, params, action_scale(self.env_cfg.robot))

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
