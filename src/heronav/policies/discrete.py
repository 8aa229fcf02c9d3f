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
from heronav.sim.actions import N_HEADINGS, N_SPEEDS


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


def turn_state(state: WorldState, turns: np.ndarray) -> WorldState:
    """A copy of ``state`` with env ``e``'s world turned about the origin by ``turns[e]`` steps
    of the action set's headings (``2 pi / 25`` each): positions, velocities, goals, waypoints,
    histories and the heading. An open world turned so is the same world, with each action
    ``(speed, heading h)`` of the original the action ``(speed, h - turns)`` of the turned."""
    out = state.copy()
    ang = -2 * np.pi / N_HEADINGS * np.asarray(turns, np.float64)
    c, s = np.cos(ang), np.sin(ang)
    for name in ("robot_pos", "robot_vel", "robot_goal", "ped_pos", "ped_vel", "ped_goal",
                 "ped_wp", "ped_hist"):  # fmt: skip
        v = getattr(out, name)
        shape = (-1,) + (1,) * (v.ndim - 2)
        cc, ss = c.reshape(shape), s.reshape(shape)
        x, y = v[..., 0].copy(), v[..., 1].copy()
        v[..., 0] = cc * x - ss * y
        v[..., 1] = ss * x + cc * y
    th = out.robot_theta + ang
    out.robot_theta = np.arctan2(np.sin(th), np.cos(th))  # in (-pi, pi], as the env keeps it
    return out


def turn_actions(q: np.ndarray, turns: np.ndarray) -> np.ndarray:
    """Scores ``(E, 126)`` of a turned world (:func:`turn_state`) as the original world's:
    the heading axis of each speed rolled by ``turns`` (stop stays first)."""
    out = q.copy()
    e = q.shape[0]
    grid = q[:, 1:].reshape(e, N_SPEEDS, N_HEADINGS)
    idx = (np.arange(N_HEADINGS)[None, :] - np.asarray(turns)[:, None]) % N_HEADINGS
    out[:, 1:] = np.take_along_axis(grid, idx[:, None, :], axis=2).reshape(e, -1)
    return out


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
        self.frame = np.zeros(0)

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

    def episode_frames(self, state: WorldState) -> np.ndarray:
        """``(E,)`` each env's episode frame (radians), set at an episode's start (``t = 0``)
        and kept through it (:attr:`frame`): in open space (no layout: a turned open world is
        the same world) the start-to-goal direction less 90 degrees, so that the episode in
        that frame goes straight ahead (+y), as every episode of the crowd setting does
        (CrowdNav's go from ``(0, -r)`` to ``(0, r)``, where the frame is exactly 0); in a
        layout 0. The learned policies were trained on those episodes and read some inputs in
        world axes (HERO's map channel, the graph baselines' action indices), so they read
        them in this frame (``docs/decisions.md`` "Open-space frame"). An env first seen
        mid-episode keeps 0 until its next episode."""
        e = state.n_env
        if self.frame.shape[0] != e:
            self.frame = np.zeros(e)
        start = state.t == 0
        if start.any():
            g = state.robot_goal[start] - state.robot_pos[start]
            turn = np.arctan2(g[:, 1], g[:, 0]) - np.pi / 2
            self.frame[start] = np.where(state.layout[start] < 0, turn, 0.0)
        return self.frame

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

    def heading_turns(self, state: WorldState) -> np.ndarray:
        """``(E,)`` the episode frames (:meth:`episode_frames`) in whole steps of the action
        set's headings (``2 pi / 25``; 0 for unicycle kinematics, whose actions turn with the
        robot): a world turned by such a step maps every action onto another of the set."""
        frame = self.episode_frames(state)
        if self.env_cfg.robot.kinematics != "holonomic":
            return np.zeros(frame.shape, np.int64)
        return np.rint(frame / (2 * np.pi / N_HEADINGS)).astype(np.int64) % N_HEADINGS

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
