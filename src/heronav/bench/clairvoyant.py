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
optimum.

Checks per candidate step ``p0 -> p1`` (straight motion over ``dt``, as the env moves):

* pedestrians: the env's own swept test (closest approach of the relative motion to the sum of
  radii, ``heronav.sim.collision.sweep_collisions``);
* obstacles: the env's own test, the step against every obstacle segment of the layout
  (``_segment_segment``), where a distance lattice to the segments (2.5 cm; sampled every 5 cm
  or less along the step; the distance is 1-Lipschitz) cannot already tell that the step is
  clear or blocked;
* the goal: within ``goal_tolerance_m`` at the end of the step (the env's rule), step limit
  included.

``python benchmarks/clairvoyant.py`` runs it on the evaluation episodes of ``heronav eval``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

from heronav.envs import HeroNavVectorEnv
from heronav.layouts import goal_distance_field
from heronav.sim import (
    OUTCOMES,
    EnvConfig,
    Simulator,
    WorldState,
    action_table,
    pedestrian_futures,
)
from heronav.sim.collision import _point_segment_sq, _segment_segment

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
_IDLE = np.random.default_rng(0)
"""Generator for the envs whose crowd is not asked for (each env draws from its own only)."""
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
                d2, _ = _point_segment_sq(x, y, segs[s, 0], segs[s, 1], segs[s, 2], segs[s, 3])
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


@njit(cache=True, nogil=True)
def _search(
    start,
    goal,
    peds,
    active,
    vel,
    dt,
    r_robot,
    r_ped,
    goal_tol,
    lat,
    lat_x0,
    lat_y0,
    lat_step,
    segs,
    field,
    f_x0,
    f_y0,
    f_res,
    reach_m,
    dedup,
    sample_m,
    max_states,
):
    """Breadth-first search over (step, position cell) with known pedestrians.

    Returns ``(steps, actions, alive)``: the plan's length and its action indices, or a code
    without a plan (:data:`LATE`, :data:`BUDGET`, :data:`TRAPPED`), and the number of steps
    some collision-free position survived (``n_steps`` unless every position was hit earlier;
    positions too far from the goal to arrive in time count as surviving)."""
    n_steps = peds.shape[0] - 1
    n_act = vel.shape[0]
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
    half_diag = 0.5 * math.sqrt(2.0) * lat_step
    rad = r_robot + r_ped
    for t in range(n_steps):
        left = n_steps - 1 - t  # steps after this one
        free = False  # some candidate of this step is collision-free
        for s in range(lo, hi):
            p0x = pos[s, 0]
            p0y = pos[s, 1]
            for a in range(n_act):
                p1x = p0x + vel[a, 0] * dt
                p1y = p0y + vel[a, 1] * dt
                # obstacles: the lattice along the step decides clear and blocked cases; the
                # env's exact test (the step against every segment) the rest
                length = math.sqrt((p1x - p0x) ** 2 + (p1y - p0y) ** 2)
                ns = max(1, int(math.ceil(length / sample_m)))
                slack = half_diag + 0.5 * length / ns
                lowest = np.inf
                for k in range(0, ns + 1):
                    f = k / ns
                    d = _lattice_at(
                        lat, lat_x0, lat_y0, lat_step, p0x + f * (p1x - p0x),
                        p0y + f * (p1y - p0y),
                    )  # fmt: skip
                    if d < lowest:
                        lowest = d
                if lowest + half_diag < r_robot:
                    continue  # a sample's true clearance is below the radius
                if lowest - slack <= r_robot:
                    dob = np.inf
                    for g in range(segs.shape[0]):
                        d, _ = _segment_segment(
                            p0x, p0y, p1x, p1y, segs[g, 0], segs[g, 1], segs[g, 2], segs[g, 3]
                        )
                        if d < dob:
                            dob = d
                    if dob - r_robot < 0.0:
                        continue
                ok = True
                # pedestrians: the env's swept test
                for i in range(peds.shape[1]):
                    if not active[i]:
                        continue
                    d2, _ = _point_segment_sq(
                        0.0, 0.0, peds[t, i, 0] - p0x, peds[t, i, 1] - p0y,
                        peds[t + 1, i, 0] - p1x, peds[t + 1, i, 1] - p1y,
                    )  # fmt: skip
                    if math.sqrt(d2) - rad < 1e-9:
                        ok = False
                        break
                if not ok:
                    continue
                free = True
                if math.sqrt((p1x - goal[0]) ** 2 + (p1y - goal[1]) ** 2) < goal_tol - 1e-9:
                    out = np.empty(t + 1, dtype=np.int64)
                    out[t] = a
                    k = s
                    for m in range(t - 1, -1, -1):
                        out[m] = act[k]
                        k = parent[k]
                    return t + 1, out, t + 1
                # prune what cannot reach the goal in the steps left
                fr = int(math.floor((p1y - f_y0) / f_res))
                fc = int(math.floor((p1x - f_x0) / f_res))
                if fr < 0 or fc < 0 or fr >= field.shape[0] or fc >= field.shape[1]:
                    continue
                dg = field[fr, fc]
                if not dg <= GEODESIC_SLACK * (left * reach_m + goal_tol) + 2 * f_res:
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


class _LayoutCache:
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
    cache: _LayoutCache | None = None,
    dedup_m: float = DEDUP_M,
    sample_m: float = SAMPLE_M,
    max_states: int = 2_000_000,
) -> tuple:
    """Everything the search of env ``e``'s episode needs, as the arguments of :func:`search`;
    ``peds (T + 1, N, 2)`` and ``active (N,)``: its crowd from now to the step limit
    (:func:`pedestrian_futures`)."""
    cfg = sim.cfg
    if cfg.robot.kinematics != "holonomic":
        raise ValueError("clairvoyant search: robot.kinematics must be 'holonomic'")
    li = int(state.layout[e])
    if li < 0:
        raise ValueError("clairvoyant search: the episode has no layout (crowd+env only)")
    cache = cache or _LayoutCache()
    lay = sim.layout(li)
    lat, lx0, ly0, segs = cache.lattice(sim, li)
    field = goal_distance_field(lay, state.robot_goal[e], cfg.robot.radius_m)
    return (
        state.robot_pos[e].astype(np.float64),
        state.robot_goal[e].astype(np.float64),
        np.ascontiguousarray(peds, dtype=np.float64),
        active.astype(np.bool_),
        action_table(cfg.robot.v_pref, "holonomic"),
        cfg.dt_s,
        cfg.robot.radius_m,
        cfg.crowd.radius_m,
        cfg.robot.goal_tolerance_m,
        lat,
        lx0,
        ly0,
        cache.lattice_m,
        segs,
        np.ascontiguousarray(field, dtype=np.float64),
        float(lay.origin_m[0]),
        float(lay.origin_m[1]),
        float(lay.resolution_m),
        cfg.robot.v_pref * cfg.dt_s,
        dedup_m,
        sample_m,
        max_states,
    )


def search(inputs: tuple) -> Plan:
    """The search on :func:`search_inputs` (compiled, without the GIL: threads may share it)."""
    n, acts, alive = _search(*inputs)
    return Plan("found" if n > 0 else _STATUS[n], acts, int(alive))


def plan_episode(sim: Simulator, state: WorldState, e: int, rng: np.random.Generator, **kw) -> Plan:
    """Search env ``e``'s episode (from its current step) with the crowd's future known.

    ``rng``: env ``e``'s generator (copied, not drawn from); ``kw``: ``cache`` (the obstacle
    lattices; its ``lattice_m`` sets their spacing), ``dedup_m``, ``sample_m``
    (:data:`DEDUP_M`, :data:`SAMPLE_M`) and ``max_states``."""
    gens = [rng if i == e else _IDLE for i in range(state.n_env)]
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

    def __init__(self, fallback, *, threads: int = 1) -> None:
        self.fallback = fallback
        self.threads = max(1, int(threads))
        self._cache = _LayoutCache()
        self._plans: list[np.ndarray | None] = []
        self._t0 = np.zeros(0, dtype=np.int64)

    def begin(self, sim: Simulator, state: WorldState, rngs: Sequence[np.random.Generator]):
        """Plan the episodes of envs ``0 .. len(rngs) - 1`` from their current step."""
        # the crowd's futures step the shared simulator, once for every env; the searches are
        # compiled without the GIL and may run in threads
        k = len(rngs)
        gens = list(rngs) + [_IDLE] * (state.n_env - k)
        steps = sim.cfg.max_steps - state.t[:k]
        peds, active = pedestrian_futures(sim, state, gens, int(steps.max()))
        inputs = [
            search_inputs(sim, state, e, peds[e, : steps[e] + 1], active[e], cache=self._cache)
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


def run(
    cfg: EnvConfig,
    seeds: Sequence[int],
    *,
    first_episode: int = 0,
    progress: bool = False,
    lattice_m: float = LATTICE_M,
    dedup_m: float = DEDUP_M,
    sample_m: float = SAMPLE_M,
) -> list[dict[str, Any]]:
    """Plan and replay the evaluation episodes ``first_episode + k`` (seed ``seeds[k]``, layout
    ``(first_episode + k) mod L``, as :func:`heronav.bench.evaluate`). One row per episode:
    ``episode, seed, layout, status, planned_steps, alive_steps, outcome, steps``; ``outcome``
    is the env's at the end of the replay of a found plan, else ``not found``. ``lattice_m``,
    ``dedup_m`` and ``sample_m``: :data:`LATTICE_M`, :data:`DEDUP_M`, :data:`SAMPLE_M`."""
    from heronav.bench.runner import episode_layout

    cfg = cfg.replace(action="discrete")
    venv = HeroNavVectorEnv(1, cfg)
    n_layouts = len(venv.sim.layout_names)
    cache = _LayoutCache(lattice_m)
    rows = []
    it = range(len(seeds))
    if progress:
        from tqdm import tqdm

        it = tqdm(it, desc="clairvoyant", unit="ep")
    venv.reset(seed=[None], options={"reset_mask": np.zeros(1, dtype=bool)})
    for k in it:
        opts: dict[str, Any] = {"reset_mask": np.ones(1, dtype=bool)}
        layout = episode_layout(first_episode + k, n_layouts)
        if layout is not None:
            opts["layout"] = layout
        venv.reset(seed=[int(seeds[k])], options=opts)
        name = venv.sim.layout_names[int(venv.state.layout[0])]
        plan = plan_episode(
            venv.sim,
            venv.state,
            0,
            venv.np_random_list[0],
            cache=cache,
            dedup_m=dedup_m,
            sample_m=sample_m,
        )
        outcome, steps = "not found", 0
        for a in plan.actions:
            _, _, term, trunc, info = venv.step(np.array([a]))
            steps += 1
            if term[0] or trunc[0]:
                outcome = OUTCOMES[int(info["outcome"][0])]
                break
        else:
            if plan.status == "found":
                outcome = "running"  # the replay did not end where the plan did
        rows.append(
            {
                "episode": first_episode + k,
                "seed": int(seeds[k]),
                "layout": name,
                "status": plan.status,
                "planned_steps": len(plan.actions),
                "alive_steps": plan.alive_steps,
                "outcome": outcome,
                "steps": steps,
            }
        )
    return rows
