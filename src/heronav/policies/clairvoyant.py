"""A clairvoyant robot: what the action set can reach when the crowd's future is known.

Pedestrians never see the robot (paper section 4), so an episode's crowd is fixed by its seed:
stepping a copy of the world (and of the env's generator, which only pedestrians draw from)
with the robot standing still gives every pedestrian position of the episode. Knowing them, a
search over the 126 actions (paper section 6.1; :func:`heronav.sim.action_table`) in space and
time finds a collision-free way to the goal within the step limit where one exists. The plan
is then replayed in the env itself, whose outcome is the one counted.

This is a reference for the benchmark, not a policy: no method can see the future, so its
success rate bounds what a method with the same actions could reach in the same episodes. The
search keeps one robot position per 5 cm cell and step, so what it finds is feasible and what
it misses it may have missed: the success rate it reports is a lower bound on the clairvoyant
optimum. It knows the whole layout and the crowd's future, beyond every information set of the
benchmark: it is labelled :data:`INFORMATION` (``clairvoyant``), shown as :data:`DISPLAY_NAME`.

The candidate steps go through the env's own transition (:mod:`heronav.sim.transition`):
:func:`~heronav.sim.robot_motion`, :func:`~heronav.sim.sweep_pedestrians`,
:func:`~heronav.sim.sweep_segments` (where a distance lattice to the segments cannot already
tell that the step is clear or blocked) and :func:`~heronav.sim.step_outcome`; the search's
only own rule is a margin of :data:`MARGIN_M` on the pedestrians and the goal, so that a plan
is not decided by rounding. :func:`heronav.bench.clairvoyant.run` (``python
benchmarks/clairvoyant.py``) runs it on the evaluation episodes of ``heronav eval``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from heronav.layouts import goal_distance_field
from heronav.sim import (
    OUTCOME_COLLISION_HUMAN,
    OUTCOME_COLLISION_OBSTACLE,
    OUTCOME_SUCCESS,
    Simulator,
    WorldState,
    action_table,
    kernel_params,
    pedestrian_futures,
    robot_motion,
    step_outcome,
    sweep_pedestrians,
    sweep_segments,
)
from heronav.sim.collision import point_segment_sq
from heronav.sim.transition import P_DT, P_GOAL_TOL

INFORMATION: str = "clairvoyant"
"""The clairvoyant robot's information set: the whole layout and the crowd's future."""
DISPLAY_NAME: str = "clairvoyant (ceiling)"
"""The name benchmark tables give it (the ceiling of every cell)."""

LATTICE_M = 0.025
"""Spacing of the obstacle distance lattice."""
SAMPLE_M = 0.05
"""Largest spacing of the obstacle samples along a step."""
DEDUP_M = 0.05
"""One robot position is kept per cell of this side and step."""
LATE, BUDGET, TRAPPED = -1, -2, -3
"""The search's codes without a plan: positions survive to the step limit but none reaches the
goal; the state budget ran out; every position is hit before the limit."""
_STATUS = {LATE: "late", BUDGET: "budget", TRAPPED: "trapped"}
MARGIN_M = 1e-9
"""A step passes a pedestrian with at least this clearance and ends at least this far inside
the goal tolerance."""
GEODESIC_SLACK = 1.09
"""The 8-connected grid distance exceeds the true geodesic by at most ~8.2 %; a position whose
grid distance to the goal exceeds the remaining reach times this is pruned."""


@njit(cache=True)
def _distance_lattice(segs, x0, y0, h, w, step):
    """``(h, w)``: distance from lattice point ``(x0 + c step, y0 + r step)`` to the nearest
    segment of ``segs (S, 4)`` (inf without segments)."""
    out = np.full((h, w), np.inf)
    for r in range(h):
        y = y0 + r * step
        for c in range(w):
            x = x0 + c * step
            best = np.inf
            for s in range(segs.shape[0]):
                d2, _ = point_segment_sq(x, y, segs[s, 0], segs[s, 1], segs[s, 2], segs[s, 3])
                if d2 < best:
                    best = d2
            out[r, c] = math.sqrt(best)
    return out


@njit(cache=True)
def _lattice_at(lat, x0, y0, step, x, y):
    """The lattice value nearest to ``(x, y)`` (within half a diagonal of it; -inf outside)."""
    c = int(math.floor((x - x0) / step + 0.5))
    r = int(math.floor((y - y0) / step + 0.5))
    if r < 0 or c < 0 or r >= lat.shape[0] or c >= lat.shape[1]:
        return -np.inf
    return lat[r, c]


class SearchInputs(NamedTuple):
    """What the search of one episode needs (:func:`search_inputs`), passed to the compiled
    search as it is."""

    par: np.ndarray
    """The transition's parameters (:func:`heronav.sim.kernel_params`)."""
    start: np.ndarray
    """``(2,)`` the robot's position now."""
    goal: np.ndarray
    """``(2,)`` its goal."""
    peds: np.ndarray
    """``(T + 1, N, 2)`` the pedestrians from now to the step limit."""
    active: np.ndarray
    """``(T + 1, N)`` bool, the pedestrians present at each step."""
    ped_r: np.ndarray
    """``(N,)`` pedestrian radii."""
    robot_r: float
    table: np.ndarray
    """``(A, 2)`` holonomic action velocities."""
    lattice: np.ndarray
    """``(h, w)`` distance to the nearest obstacle segment at ``lattice_x0 + c step``..."""
    lattice_x0: float
    lattice_y0: float
    lattice_step: float
    segs: np.ndarray
    """``(S, 4)`` the layout's obstacle segments."""
    field: np.ndarray
    """Grid distance to the goal (:func:`heronav.layouts.goal_distance_field`)."""
    field_x0: float
    field_y0: float
    field_res: float
    reach_m: float
    """The farthest one step goes (``v_pref dt``)."""
    field_slack: float
    """How much the goal field may overestimate the true distance (:data:`GEODESIC_SLACK` on
    the grid's geodesic, 1 for the straight line of open space)."""
    dedup_m: float
    sample_m: float
    max_states: int


@njit(cache=True, inline="always")
def _step_code(par, lat, lx0, ly0, lstep, segs, ped_r, active, goal, r_robot, sample_m, t, q0,
               q1, p0x, p0y, p1x, p1y):  # fmt: skip
    """The env's outcome code of the step ``p0 -> p1`` from the search's step ``t``, the
    pedestrians moving from ``q0`` to ``q1`` (those present after the step, as the env's step
    sweeps them; the arrays of :class:`SearchInputs` as locals:
    reading them from the tuple inside this innermost loop costs a reference count each)."""
    length = math.sqrt((p1x - p0x) ** 2 + (p1y - p0y) ** 2)
    ns = max(1, int(math.ceil(length / sample_m)))
    half_diag = 0.5 * math.sqrt(2.0) * lstep
    lowest = np.inf  # the smallest lattice value at ns + 1 points of the step
    for k in range(0, ns + 1):
        f = k / ns
        d = _lattice_at(lat, lx0, ly0, lstep, p0x + f * (p1x - p0x), p0y + f * (p1y - p0y))
        if d < lowest:
            lowest = d
    if lowest + half_diag < r_robot:  # a sample's true clearance is below the radius
        return OUTCOME_COLLISION_OBSTACLE
    d_obst = np.inf  # the lattice shows the step clear (the distance is 1-Lipschitz)
    slack = half_diag + 0.5 * length / ns
    if lowest - slack <= r_robot:
        d_obst, _ = sweep_segments(p0x, p0y, p1x, p1y, r_robot, segs, 0, segs.shape[0])
    d_min, hit, _ = sweep_pedestrians(
        p0x, p0y, p1x, p1y, r_robot + MARGIN_M, q0, q1, ped_r, active[t + 1]
    )
    d_goal = math.sqrt((p1x - goal[0]) ** 2 + (p1y - goal[1]) ** 2) + MARGIN_M
    code, _ = step_outcome(par, t + 1, hit, d_obst, d_goal, d_min)
    return code


@njit(cache=True, nogil=True)
def _search(inp):
    """Breadth-first search over (step, position cell) with known pedestrians.

    Returns ``(steps, actions, alive)``: the plan's length and its action indices, or a code
    without a plan (:data:`LATE`, :data:`BUDGET`, :data:`TRAPPED`), and the number of steps
    some collision-free position survived (``n_steps`` unless every position was hit earlier;
    positions too far from the goal to arrive in time count as surviving)."""
    n_steps = inp.peds.shape[0] - 1
    dt = inp.par[P_DT]
    start, goal, dedup, reach_m = inp.start, inp.goal, inp.dedup_m, inp.reach_m
    max_states = inp.max_states
    pos = np.empty((max_states, 2))
    parent = np.empty(max_states, dtype=np.int64)
    act = np.empty(max_states, dtype=np.int64)
    pos[0, 0] = start[0]
    pos[0, 1] = start[1]
    parent[0] = -1
    act[0] = -1
    lo, hi, n = 0, 1, 1
    gx0 = min(start[0], goal[0]) - reach_m * n_steps - 1.0
    gy0 = min(start[1], goal[1]) - reach_m * n_steps - 1.0
    gw = int((abs(start[0] - goal[0]) + 2 * reach_m * n_steps + 2.0) / dedup) + 1
    gh = int((abs(start[1] - goal[1]) + 2 * reach_m * n_steps + 2.0) / dedup) + 1
    stamp = np.zeros((gh, gw), dtype=np.int32)
    goal_tol = inp.par[P_GOAL_TOL]
    field, f_res = inp.field, inp.field_res
    par, lat, segs, ped_r, active, peds = (
        inp.par,
        inp.lattice,
        inp.segs,
        inp.ped_r,
        inp.active,
        inp.peds,
    )
    lx0, ly0, lstep, r_robot, sample_m = (
        inp.lattice_x0,
        inp.lattice_y0,
        inp.lattice_step,
        inp.robot_r,
        inp.sample_m,
    )
    n_act = inp.table.shape[0]
    vel = np.empty((n_act, 2))  # a holonomic robot's motion does not depend on its heading
    for a in range(n_act):
        vel[a, 0], vel[a, 1], _ = robot_motion(False, 0.0, inp.table[a, 0], inp.table[a, 1])
    for t in range(n_steps):
        left = n_steps - 1 - t  # steps after this one
        q0, q1 = peds[t], peds[t + 1]
        free = False  # some candidate of this step is collision-free
        for s in range(lo, hi):
            p0x = pos[s, 0]
            p0y = pos[s, 1]
            for a in range(n_act):
                p1x = p0x + vel[a, 0] * dt
                p1y = p0y + vel[a, 1] * dt
                code = _step_code(
                    par, lat, lx0, ly0, lstep, segs, ped_r, active, goal, r_robot, sample_m, t,
                    q0, q1, p0x, p0y, p1x, p1y,
                )  # fmt: skip
                if code == OUTCOME_COLLISION_HUMAN or code == OUTCOME_COLLISION_OBSTACLE:
                    continue
                free = True
                if code == OUTCOME_SUCCESS:
                    out = np.empty(t + 1, dtype=np.int64)
                    out[t] = a
                    k = s
                    for m in range(t - 1, -1, -1):
                        out[m] = act[k]
                        k = parent[k]
                    return t + 1, out, t + 1
                # prune what cannot reach the goal in the steps left
                fr = int(math.floor((p1y - inp.field_y0) / f_res))
                fc = int(math.floor((p1x - inp.field_x0) / f_res))
                if fr < 0 or fc < 0 or fr >= field.shape[0] or fc >= field.shape[1]:
                    continue
                dg = field[fr, fc]
                if not dg <= inp.field_slack * (left * reach_m + goal_tol) + 2 * f_res:
                    continue
                cr = int((p1y - gy0) / dedup)
                cc = int((p1x - gx0) / dedup)
                if cr < 0 or cc < 0 or cr >= gh or cc >= gw or stamp[cr, cc] == t + 1:
                    continue
                stamp[cr, cc] = t + 1
                if n >= max_states:
                    return BUDGET, np.empty(0, dtype=np.int64), t
                pos[n, 0] = p1x
                pos[n, 1] = p1y
                parent[n] = s
                act[n] = a
                n += 1
        lo, hi = hi, n
        if lo == hi:  # every position was hit (trapped), or is too far to arrive in time
            if free:
                return LATE, np.empty(0, dtype=np.int64), n_steps
            return TRAPPED, np.empty(0, dtype=np.int64), t
    return LATE, np.empty(0, dtype=np.int64), n_steps


@dataclass
class Plan:
    """A clairvoyant plan: ``actions`` (indices of :func:`heronav.sim.action_table`) reach the
    goal in ``len(actions)`` steps; ``status`` is ``found``, ``trapped`` (every collision-free
    position is hit before the step limit), ``late`` (positions survive to the limit, none at the
    goal) or ``budget``; ``alive_steps``: how long some position stayed collision-free."""

    status: str
    actions: np.ndarray
    alive_steps: int


class LatticeCache:
    """The obstacle distance lattice and segments of each layout, built once per layout."""

    def __init__(self, lattice_m: float = LATTICE_M) -> None:
        self.lattice_m = lattice_m
        self.lattices: dict[str, tuple[np.ndarray, float, float, np.ndarray]] = {}

    def lattice(self, sim: Simulator, li: int) -> tuple[np.ndarray, float, float, np.ndarray]:
        """``(lattice, x0, y0, segments)`` of pool layout ``li``."""
        lay = sim.layout(li)
        if lay.name not in self.lattices:
            segs = np.ascontiguousarray(
                sim.segments[sim.segment_offsets[li] : sim.segment_offsets[li + 1]]
            )
            x_lo, x_hi, y_lo, y_hi = lay.extent_m
            x0, y0 = x_lo - 0.5, y_lo - 0.5
            step = self.lattice_m
            w = int(math.ceil((x_hi - x_lo + 1.0) / step)) + 1
            h = int(math.ceil((y_hi - y_lo + 1.0) / step)) + 1
            lat = _distance_lattice(segs, x0, y0, h, w, step)
            self.lattices[lay.name] = (lat, x0, y0, segs)
        return self.lattices[lay.name]


def search_inputs(
    sim: Simulator,
    state: WorldState,
    e: int,
    peds: np.ndarray,
    active: np.ndarray,
    *,
    cache: LatticeCache | None = None,
    dedup_m: float = DEDUP_M,
    sample_m: float = SAMPLE_M,
    max_states: int = 2_000_000,
) -> SearchInputs:
    """Everything the search of env ``e``'s episode needs; ``peds (T + 1, N, 2)`` and ``active
    (T + 1, N)``: its crowd from now to the step limit (:func:`pedestrian_futures`). In open
    space (``crowd``, ``dataset``) there is no segment, the lattice is a constant clearance and
    the goal field the straight-line distance, over the square the step limit can reach."""
    cfg = sim.cfg
    if cfg.robot.kinematics != "holonomic":
        raise ValueError("clairvoyant search: robot.kinematics must be 'holonomic'")
    if active.ndim == 1:  # one mask for every step (a generated crowd)
        active = np.broadcast_to(active, peds.shape[:2])
    entering = ~active[:-1] & active[1:]  # the replay's pedestrians that enter at t + 1
    if entering.any():  # the env sweeps them from their entry position (a standing start)
        peds = np.array(peds, dtype=np.float64)
        peds[:-1][entering] = peds[1:][entering]
    li = int(state.layout[e])
    cache = cache or LatticeCache()
    reach = float(cfg.robot.v_pref * cfg.dt_s)
    slack = GEODESIC_SLACK
    if li < 0:
        lat, lx0, ly0, segs, lstep, field, origin, res = _open_space(
            state.robot_pos[e], state.robot_goal[e], reach * (peds.shape[0] - 1)
        )
        slack, dedup_m = 1.0, max(dedup_m, OPEN_DEDUP_M)
    else:
        lay = sim.layout(li)
        lat, lx0, ly0, segs = cache.lattice(sim, li)
        lstep = cache.lattice_m
        field = goal_distance_field(lay, state.robot_goal[e], cfg.robot.radius_m)
        origin, res = lay.origin_m, lay.resolution_m
    return SearchInputs(
        par=kernel_params(cfg),
        start=state.robot_pos[e].astype(np.float64),
        goal=state.robot_goal[e].astype(np.float64),
        peds=np.ascontiguousarray(peds, dtype=np.float64),
        active=np.ascontiguousarray(active, dtype=np.bool_),
        ped_r=np.full(peds.shape[1], cfg.crowd.radius_m),
        robot_r=float(cfg.robot.radius_m),
        table=action_table(cfg.robot.v_pref, "holonomic"),
        lattice=lat,
        lattice_x0=float(lx0),
        lattice_y0=float(ly0),
        lattice_step=float(lstep),
        segs=segs,
        field=np.ascontiguousarray(field, dtype=np.float64),
        field_x0=float(origin[0]),
        field_y0=float(origin[1]),
        field_res=float(res),
        reach_m=reach,
        field_slack=float(slack),
        dedup_m=float(dedup_m),
        sample_m=float(sample_m),
        max_states=int(max_states),
    )


OPEN_FIELD_M = 0.05
"""Cell of the straight-line goal field in open space."""
OPEN_DEDUP_M = 0.1
"""In open space one robot position is kept per cell of this side and step: no wall bounds
the reachable area there, and at :data:`DEDUP_M` a 50-step episode keeps ~10^5 positions a
step (docs/decisions.md "Benchmark tables")."""


def _open_space(start: np.ndarray, goal: np.ndarray, reach_m: float):
    """Search inputs of open space around ``start`` and ``goal``: a 1 m lattice of a
    clearance no step meets, no segment, and the straight-line goal distance on a grid that
    covers every position within ``reach_m`` (what the step limit allows) of the start."""
    x0 = min(start[0], goal[0]) - reach_m - 1.0
    y0 = min(start[1], goal[1]) - reach_m - 1.0
    side_x = abs(start[0] - goal[0]) + 2 * reach_m + 2.0
    side_y = abs(start[1] - goal[1]) + 2 * reach_m + 2.0
    lat = np.full((int(side_y) + 2, int(side_x) + 2), 1e9)
    w = int(math.ceil(side_x / OPEN_FIELD_M))
    h = int(math.ceil(side_y / OPEN_FIELD_M))
    cx = x0 + (np.arange(w) + 0.5) * OPEN_FIELD_M
    cy = y0 + (np.arange(h) + 0.5) * OPEN_FIELD_M
    field = np.hypot(cx[None, :] - goal[0], cy[:, None] - goal[1])
    return lat, x0, y0, np.zeros((0, 4)), 1.0, field, (x0, y0), OPEN_FIELD_M


def search(inputs: SearchInputs) -> Plan:
    """The search on :func:`search_inputs` (compiled, without the GIL: threads may share it)."""
    n, acts, alive = _search(inputs)
    return Plan("found" if n > 0 else _STATUS[n], acts, int(alive))


def plan_episode(sim: Simulator, state: WorldState, e: int, rng: np.random.Generator, **kw) -> Plan:
    """Search env ``e``'s episode (from its current step) with the crowd's future known.

    ``rng``: env ``e``'s generator (copied, not drawn from); ``kw``: ``cache`` (the obstacle
    lattices; its ``lattice_m`` sets their spacing), ``dedup_m``, ``sample_m``
    (:data:`DEDUP_M`, :data:`SAMPLE_M`) and ``max_states``."""
    idle = np.random.default_rng(0)  # the other envs' crowds are not read
    gens = [rng if i == e else idle for i in range(state.n_env)]
    peds, active = pedestrian_futures(sim, state, gens, sim.cfg.max_steps - int(state.t[e]))
    return search(search_inputs(sim, state, e, peds[e], active[e], **kw))


class ClairvoyantExpert:
    """An imitation expert that follows clairvoyant plans (``il.expert: clairvoyant``).

    :meth:`begin` plans every env's episode at its start (the state and the env's generators
    just after the resets); :meth:`actions` then returns each env's planned action, and the
    ``fallback`` policy's (the geodesic planner) where no plan was found. Actions are
    continuous, ``velocity / v_pref``, as the classical policies return them.
    """

    name = "clairvoyant"
    information = INFORMATION
    """:data:`INFORMATION`: the whole layout and the crowd's future."""
    display_name = DISPLAY_NAME

    def __init__(self, fallback, *, threads: int = 1) -> None:
        self.fallback = fallback
        self.threads = max(1, int(threads))
        self._cache = LatticeCache()
        self._plans: list[np.ndarray | None] = []
        self._t0 = np.zeros(0, dtype=np.int64)

    def begin(self, sim: Simulator, state: WorldState, rngs: Sequence[np.random.Generator]):
        """Plan the episodes of envs ``0 .. len(rngs) - 1`` from their current step."""
        # the crowd's futures step the shared simulator, once for every env; the searches are
        # compiled without the GIL and may run in threads
        k = len(rngs)
        gens = list(rngs) + [np.random.default_rng(0)] * (state.n_env - k)
        steps = sim.cfg.max_steps - state.t[:k]
        peds, active = pedestrian_futures(sim, state, gens, int(steps.max()))
        inputs = [
            search_inputs(
                sim, state, e, peds[e, : steps[e] + 1], active[e, : steps[e] + 1], cache=self._cache
            )  # fmt: skip
            for e in range(k)
        ]
        if self.threads > 1:
            from concurrent.futures import ThreadPoolExecutor

            with ThreadPoolExecutor(self.threads) as ex:
                found = list(ex.map(search, inputs))
        else:
            found = [search(x) for x in inputs]
        plans = [p.actions if p.status == "found" else None for p in found]
        self._plans = plans + [None] * (state.n_env - len(plans))
        self._t0 = state.t.copy()
        self.table = action_table(sim.cfg.robot.v_pref, "holonomic") / sim.cfg.robot.v_pref

    def actions(self, sim: Simulator, state: WorldState) -> np.ndarray:
        out = np.asarray(self.fallback.actions(sim, state), dtype=np.float64).copy()
        for e, plan in enumerate(self._plans):
            k = int(state.t[e] - self._t0[e])
            if plan is not None and k < len(plan):
                out[e] = self.table[plan[k]]
        return out

    @property
    def found(self) -> int:
        """Plans found at the last :meth:`begin`."""
        return sum(p is not None for p in self._plans)
