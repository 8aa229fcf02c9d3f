"""A stateful batch of crowds stepped by one compiled call (the simulator's fast path)."""

from __future__ import annotations

import numpy as np

from heronav.crowd.kernel import (
    HEADER,
    advance_packed,
    index_history,
    obstacle_buffer,
    scratch_sizes,
)
from heronav.crowd.obstacles import ObstacleSet
from heronav.crowd.orca import (
    ObstacleBatch,
    _agent_shapes,
    _check_params,
    _env_layout,
    _resolve_obstacles,
    obstacle_range,
    params_array,
    prepare_agents,
    real_array,
)
from heronav.crowd.params import OrcaParams


def _per_agent(name: str, value, positions: tuple[int, ...]) -> np.ndarray:
    """A number or an array of one value per agent (or per env and agent) broadcast to the
    agents of ``positions`` (its shape), or a ValueError naming ``name``."""
    arr = real_array(name, value)
    shape = positions[:-1]
    try:
        return np.broadcast_to(arr, shape)
    except ValueError:
        raise ValueError(
            f"{name}: expected a number or shape {shape} (one per agent of positions "
            f"{positions}), got {arr.shape}"
        ) from None


class Crowd:
    """``E`` crowds of up to ``N`` agents walking toward their goals by ORCA.

    Arrays are validated once here; :meth:`step` is then a single compiled call that, for every
    env, sets each preferred velocity toward the goal (CrowdNav's rule: ``g - p`` scaled down to
    the preferred speed), runs ORCA (with the Nash split when ``responsibility`` is given), the
    contact guard (:mod:`heronav.crowd.contact`), and integrates ``p <- p + v dt``.

    ``positions``, ``velocities`` and ``goals`` are live arrays (shape ``(N, 2)`` for one env,
    ``(E, N, 2)`` for a batch): assign into them (``crowd.goals[...] = g``) to route agents.
    So are ``active`` and ``visible`` (``(N,)``/``(E, N)``), ``responsibility`` (when given) and
    ``env_layout`` (``(E,)``, indices into the sets of an :class:`ObstacleBatch`): a simulator
    can start new episodes, with other crowd sizes and layouts, without rebuilding the crowd.
    """

    def __init__(
        self,
        positions,
        goals,
        *,
        radii=0.3,
        max_speeds=1.0,
        pref_speeds=None,
        velocities=None,
        obstacles: ObstacleSet | ObstacleBatch | None = None,
        params: OrcaParams | None = None,
        responsibility=None,
        active=None,
        visible=None,
        contact_guard: bool = True,
        contact_slack_m: float = 1e-3,
    ) -> None:
        self.params = _check_params(params)
        pos = real_array("positions", positions)
        _agent_shapes(pos.shape, *(None,) * 7)  # positions first: the others' shapes follow
        vel = np.zeros(pos.shape) if velocities is None else velocities
        ag = prepare_agents(
            pos,
            vel,
            np.zeros(pos.shape),
            _per_agent("radii", radii, pos.shape),
            _per_agent("max_speeds", max_speeds, pos.shape),
            responsibility,
            active,
            visible,
            None if pref_speeds is None else _per_agent("pref_speeds", pref_speeds, pos.shape),
        )
        self._single = ag.single
        g = real_array("goals", goals)
        if g.shape != pos.shape or not np.all(np.isfinite(g)):
            raise ValueError(f"goals: expected finite values of shape {pos.shape}, got {g.shape}")
        # one array for the kernel: positions, velocities, goals, preferred and new velocities
        self._state = np.zeros((5,) + ag.pos.shape)
        self._state[0] = ag.pos
        self._state[1] = ag.vel
        self._state[2] = g[None] if self._single else g
        self._pos, self._vel, self._goals, self._pref = self._state[:4]
        self._agent_f = ag.agent_f
        self._flags = ag.flags
        self._alpha = ag.alpha
        self._use_alpha = ag.use_alpha
        batch_obs = _resolve_obstacles(obstacles, ag.n_env)
        self._env_layout = _env_layout(batch_obs, ag.n_env).copy()
        self._n_layouts = len(batch_obs.sets)
        self._packed = batch_obs.packed(
            obstacle_range(self.params, self._agent_f[..., 1], self._agent_f[..., 0])
        )
        self._params_f = params_array(self.params, contact_slack_m)
        self._settings = np.array(
            [self.params.max_neighbors, self._packed.max_cand, bool(contact_guard), 1],
            dtype=np.int64,
        )
        nf, ni = scratch_sizes(self._packed.max_cand, self.params.max_neighbors, self._pos.shape[1])
        self._work_f = np.empty(nf)
        self._work_i = np.empty(ni, dtype=np.int64)
        self._n_steps = 1
        self._nb_order = index_history(*self._pos.shape[:2])
        self._pack_buffers()

    def _pack_buffers(self) -> None:
        """Copy the kernel's arrays into one float and one int buffer (:func:`advance_packed`)
        and re-point the attributes at views of them, so that live edits reach the kernel."""
        pk = self._packed
        obs_buf = obstacle_buffer(pk.range_m, pk.max_cand, pk.kernel_args)
        floats = [self._agent_f, self._alpha, self._params_f, self._work_f]
        ints = [self._env_layout, self._nb_order, self._settings, obs_buf, self._work_i]
        f_off = np.cumsum([0] + [a.size for a in floats])
        i_off = HEADER + np.cumsum([0] + [a.size for a in ints])
        fbuf = np.empty(int(f_off[-1]))
        ibuf = np.empty(int(i_off[-1]), dtype=np.int64)
        views = []
        for arr, o in zip(floats, f_off[:-1], strict=True):
            fbuf[o : o + arr.size] = arr.ravel()
            views.append(fbuf[o : o + arr.size].reshape(arr.shape))
        for arr, o in zip(ints, i_off[:-1], strict=True):
            ibuf[o : o + arr.size] = arr.ravel()
            views.append(ibuf[o : o + arr.size].reshape(arr.shape))
        e, n = self._pos.shape[:2]
        ibuf[:HEADER] = [
            e, n, self._alpha.shape[0], self._alpha.shape[1], int(self._use_alpha),
            *f_off[:4], self._work_f.size,
            *i_off[:4], obs_buf.size, i_off[4], self._work_i.size,
        ]  # fmt: skip
        (self._agent_f, self._alpha, self._params_f, self._work_f,
         self._env_layout, self._nb_order, self._settings, _, self._work_i) = views  # fmt: skip
        self._fbuf = fbuf
        self._ibuf = ibuf

    def _view(self, arr: np.ndarray) -> np.ndarray:
        return arr[0] if self._single else arr

    @property
    def positions(self) -> np.ndarray:
        return self._view(self._pos)

    @property
    def velocities(self) -> np.ndarray:
        return self._view(self._vel)

    @property
    def goals(self) -> np.ndarray:
        return self._view(self._goals)

    @property
    def active(self) -> np.ndarray:
        """Live bool mask of the agents taking part (inactive ones get zero velocity)."""
        return self._view(self._flags[..., 0])

    @property
    def visible(self) -> np.ndarray:
        """Live bool mask of the agents others see (the robot, to pedestrians, is not)."""
        return self._view(self._flags[..., 1])

    @property
    def responsibility(self) -> np.ndarray | None:
        """Live ``alpha`` of the Nash split, or None for classic ORCA."""
        return self._view(self._alpha) if self._use_alpha else None

    @property
    def env_layout(self) -> np.ndarray:
        """Live ``(E,)`` layout index of every env into the obstacle batch's sets."""
        return self._env_layout

    @property
    def max_speeds(self) -> np.ndarray:
        """Live maximum speeds. The obstacles each agent considers were packed for the speeds
        given at construction: raising one above them may leave obstacles out of its range."""
        return self._view(self._agent_f[..., 1])

    @property
    def pref_speeds(self) -> np.ndarray:
        """Live preferred speeds (the preferred velocity is ``g - p`` scaled down to them)."""
        return self._view(self._agent_f[..., 2])

    def step_checked(self, n_steps: int = 1) -> None:
        """:meth:`step` after checking the live arrays (finite state, layout indices in range)."""
        if not np.all(np.isfinite(self._state[:3])):
            raise ValueError("positions, velocities and goals must stay finite")
        if np.any(self._env_layout < 0) or np.any(self._env_layout >= self._n_layouts):
            raise ValueError(f"env_layout: indices must lie in [0, {self._n_layouts})")
        self.step(n_steps)

    @property
    def pref_velocities(self) -> np.ndarray:
        """The preferred velocities of the last step."""
        return self._view(self._pref)

    @property
    def contact_guard(self) -> bool:
        """Whether steps are shortened to prevent contacts (:mod:`heronav.crowd.contact`)."""
        return bool(self._settings[2])

    @contact_guard.setter
    def contact_guard(self, value: bool) -> None:
        self._settings[2] = bool(value)

    def step(self, n_steps: int = 1) -> None:
        """Advance every env by ``n_steps`` time steps (one compiled call)."""
        if n_steps != self._n_steps:
            if (
                isinstance(n_steps, bool)
                or not isinstance(n_steps, int | np.integer)
                or n_steps < 1
            ):
                raise ValueError(f"n_steps: got {n_steps!r}, expected an integer >= 1")
            self._settings[3] = self._n_steps = int(n_steps)
        advance_packed(self._state, self._fbuf, self._ibuf, self._flags)
