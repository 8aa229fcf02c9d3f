"""Soak test of HERO-Sim: many env steps through the native vector env, counting what must
never happen.

The run is a sequence of chunks of ``--chunk`` vector steps (one episode length by default).
Each chunk takes one cell at random, a scenario and crowd setting:

* ``crowd`` (crowd only, CrowdNav's circle crossing) with 5, 10 or 20 pedestrians;
* ``crowd+env`` on the training layouts (split ``train``, a layout drawn at every reset) with
  up to 20 pedestrians at a density cap of 0.05, 0.1 or 0.2 per m² of free floor
  (``scenario.humans_per_m2``);

and one robot: uniformly random discrete actions, or the shipped HERO-l model of the scenario
(``heronav.policies.hero_checkpoint.shipped_checkpoint``; its env has the observation the model
was trained with). HERO takes milliseconds per step, so it drives a share of the steps only
(``--hero-share``; chunks go to HERO while its steps are below that share). Finished episodes
reset as in training (next-step autoreset).

After every reset and every step it checks the whole batch and counts, separately for states
just after a reset (spawns) and states inside an episode:

* non-finite values (NaN, inf) in the float observation leaves and in the rewards, and float
  leaves outside the observation space's ``[-1e4, 1e4]``;
* exceptions raised by ``step`` or ``reset`` (the vector env is then reset with a new seed);
* pedestrian-pedestrian overlaps deeper than 1 mm (pairs of active pedestrians whose centres
  are closer than ``2 * crowd.radius_m - 1 mm``, the true body; ORCA adds a 0.01 m safety
  margin), counted per pair and step;
* obstacle entries: an active pedestrian whose centre is closer than ``crowd.radius_m - 1 mm``
  to a segment of its layout's obstacle polygons (``Layout.obstacle_segments``, the collision
  geometry; the same test as ``tests/crowd/test_crowd_invariants.py``), per pedestrian and step;
* centres in obstacle cells: an active pedestrian whose centre lies on an obstacle cell of the
  layout's grid (``Layout.occupancy``) or outside the grid.

Findings at spawn come from the episode generator, those inside an episode from the crowd's
motion. It prints the run's figures and a summary table and exits with status 1 when any count
is non-zero (figures of time and memory are printed, never judged).

Memory: at the start of the counted steps and every ``--rss-every`` env steps it reads the
resident memory of the process from ``/proc/self/status``: the total (``VmRSS``), its anonymous
part (``RssAnon``: heap, numba's and torch's allocations, arrays built in the process) and its
file-backed part (``RssFile``: shared libraries and the memory-mapped layout cache), with the
number of distinct training layouts stepped in so far and of *slot-layout pairs*: a slot is a
cell and robot (a vector env of its own, its own observers, its own HERO), a pair one of its
slots and one layout of its pool (open space counts as the one layout of a ``crowd`` cell),
counted when the slot's robot first acts in an env in that layout.

Warm-up is what the process builds once per slot and once per slot and layout; it ends at the
first memory reading at which every slot-layout pair has been stepped. Until then the process
grows by design, not by a leak. The layout cache keeps every layout and its derived data for the
process and memory-maps its disk entries; a vector env loads all of its pool when it is built,
so that part is in the first reading. A slot's first step builds its compiled crowd, which packs
the ORCA obstacles of the whole pool (``heronav.crowd.orca.pack_obstacles``, near 90 MiB of
anonymous memory for the 235 training layouts), and HERO's first decision its model's and
observer's working memory. A layout's first draw in a slot builds, in memory, and keeps each of
the slot's observers' packed window-map grids (``heronav.envs.window_maps.WindowMaps``, 2 to 4
bytes a cell of the layout per observer and pooling factor) and, for HERO, the inflated grid,
components and search grid of the layout at the robot's radius less one cell (its geodesic goal
distance, ``heronav.layouts.routing.goal_distance_field``: 89 MiB over the 6.2 M cells of the
training layouts, not in the disk cache, whose entries hold the 0.3 m radius only). HERO drives
a small share of the steps in 8 envs per slot, a few hundred episodes per slot in a run of 10^6
steps, so without ``--warm-layouts`` its slots do not step in every layout and warm-up does not
end: the summary then says so and gives the growth from the first reading for information only.
Growth after warm-up is the RSS of the last reading less that of the reading at which warm-up
ended, and the peak rise of the readings in between, which the summary compares with the bound
of 50 MB.

``--warm-layouts`` ends warm-up before the counted steps: every slot resets its envs into every
layout of its pool (each env a layout, in blocks of the slot's env count) and takes one step
with its robot in each block, then starts over from a fresh seed. Those resets and steps are
checked and their findings counted as any others, but their steps are not in the step counts;
the first memory reading, at 0 steps, follows them, so the whole counted run is after warm-up.

Infeasible scenes are not counted as failures: a layout too small for a cell's crowd holds as
many pedestrians as fit (``heronav.sim.scenarios.layout_episode``), and the episode runs with
the crowd it got; a reset that raises instead (no room for the crowd on the circle) counts as
an exception.

Run: ``python benchmarks/soak.py [--steps 1000000] [--hero-share 0.05] [--n-env 16]
[--seed 0] [--chunk 50] [--rss-every 100000] [--warm-layouts]``.
"""

from __future__ import annotations

import argparse
import math
import os
import resource
import sys
import time
import traceback
from collections import Counter
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from heronav.envs import HeroNavVectorEnv
from heronav.sim import EnvConfig, crowd_preset

TOL_M = 1e-3
"""Depth below which a contact is not counted (1 mm)."""
BOX_LIMIT = 1e4
"""Bound of the float observation leaves (``heronav.envs.observations``)."""
MAX_INCIDENTS = 10
"""Overlaps and obstacle entries described one by one (the first ones)."""
GROWTH_BOUND_MIB = 50e6 / 2**20
"""Bound of the resident memory's growth after warm-up that the summary compares with (50 MB)."""
OPEN_SPACE = "open space"
"""The layout name of a pair of a ``crowd`` cell (its envs have no layout)."""


@dataclass(frozen=True)
class Cell:
    """A scenario and crowd setting of the soak."""

    label: str
    kind: str  # "crowd" or "crowd+env"
    n_humans: int
    density: float = 0.0  # crowd+env: humans_per_m2

    def config(self) -> EnvConfig:
        if self.kind == "crowd":
            return crowd_preset(self.n_humans)
        return EnvConfig().replace(
            scenario={
                "split": "train",
                "n_humans": self.n_humans,
                "max_humans": max(self.n_humans, 20),
                "humans_per_m2": self.density,
            }
        )


CELLS: tuple[Cell, ...] = (
    Cell("crowd-5", "crowd", 5),
    Cell("crowd-10", "crowd", 10),
    Cell("crowd-20", "crowd", 20),
    Cell("env-0.05/m2", "crowd+env", 20, 0.05),
    Cell("env-0.1/m2", "crowd+env", 20, 0.1),
    Cell("env-0.2/m2", "crowd+env", 20, 0.2),
)
"""The cells a chunk is drawn from."""

POLICIES: tuple[str, ...] = ("random", "hero")


def rss_mib() -> float:
    """Resident memory of this process (MiB): ``/proc/self/statm``, else the peak from
    ``resource``."""
    try:
        with open("/proc/self/statm") as f:
            pages = int(f.read().split()[1])
        return pages * os.sysconf("SC_PAGE_SIZE") / 2**20
    except (OSError, ValueError, IndexError):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def memory_mib() -> tuple[float, float, float]:
    """Resident memory of this process (MiB): the total, its anonymous and its file-backed part
    (``VmRSS``, ``RssAnon``, ``RssFile`` of ``/proc/self/status``); without them, the total of
    :func:`rss_mib` and NaN parts."""
    fields: dict[str, float] = {}
    try:
        with open("/proc/self/status") as f:
            for line in f:
                key, _, value = line.partition(":")
                if key in ("VmRSS", "RssAnon", "RssFile"):
                    fields[key] = int(value.split()[0]) / 1024  # kB
    except (OSError, ValueError, IndexError):
        pass
    if len(fields) < 3:
        return rss_mib(), math.nan, math.nan
    return fields["VmRSS"], fields["RssAnon"], fields["RssFile"]


@njit  # not cached: the script also runs as a module of another name (tests/soak)
def _scan(
    pos, active, layout, radius, tol, segs, seg_off, occ, occ_off, occ_w, occ_h, occ_org, res
):
    """Per env: deep pedestrian overlaps (pairs), their largest depth, obstacle entries
    (pedestrians), their largest depth, and centres on obstacle cells or off the grid."""
    ne, n = active.shape
    out_i = np.zeros((3, ne), dtype=np.int64)
    out_f = np.zeros((2, ne))
    lim_pp = 2.0 * radius - tol
    for e in range(ne):
        for i in range(n):
            if not active[e, i]:
                continue
            for j in range(i + 1, n):
                if not active[e, j]:
                    continue
                dx = pos[e, i, 0] - pos[e, j, 0]
                dy = pos[e, i, 1] - pos[e, j, 1]
                d = np.sqrt(dx * dx + dy * dy)
                if d < lim_pp:
                    out_i[0, e] += 1
                    out_f[0, e] = max(out_f[0, e], 2.0 * radius - d)
        li = layout[e]
        if li < 0:
            continue
        for i in range(n):
            if not active[e, i]:
                continue
            px, py = pos[e, i, 0], pos[e, i, 1]
            best = np.inf
            for s in range(seg_off[li], seg_off[li + 1]):
                ax, ay, bx, by = segs[s, 0], segs[s, 1], segs[s, 2], segs[s, 3]
                vx, vy = bx - ax, by - ay
                ll = vx * vx + vy * vy
                t = 0.0
                if ll > 0.0:
                    t = min(1.0, max(0.0, ((px - ax) * vx + (py - ay) * vy) / ll))
                cx, cy = ax + t * vx - px, ay + t * vy - py
                best = min(best, cx * cx + cy * cy)
            d = np.sqrt(best)
            if d < radius - tol:
                out_i[1, e] += 1
                out_f[1, e] = max(out_f[1, e], radius - d)
            col = int(np.floor((px - occ_org[li, 0]) / res[li]))
            row = int(np.floor((py - occ_org[li, 1]) / res[li]))
            if not (0 <= col < occ_w[li] and 0 <= row < occ_h[li]):
                out_i[2, e] += 1
            elif occ[occ_off[li] + row * occ_w[li] + col]:
                out_i[2, e] += 1
    return out_i, out_f


class Geometry:
    """The obstacle geometry of a vector env's layout pool, packed for :func:`_scan`."""

    def __init__(self, venv: HeroNavVectorEnv) -> None:
        sim = venv.sim
        self.sim = sim
        self.radius = float(venv.config.crowd.radius_m)
        grids, w, h, org, res = [], [], [], [], []
        for li in range(len(sim.layout_names)):
            lay = sim.layout(li)
            occ = np.ascontiguousarray(lay.occupancy, dtype=np.uint8)
            grids.append(occ.ravel())
            h.append(occ.shape[0])
            w.append(occ.shape[1])
            org.append(np.asarray(lay.origin_m, dtype=np.float64))
            res.append(float(lay.resolution_m))
        self.occ = np.concatenate(grids) if grids else np.zeros(1, np.uint8)
        self.occ_off = np.zeros(len(grids) + 1, dtype=np.int64)
        self.occ_off[1:] = np.cumsum([len(g) for g in grids])
        self.occ_w = np.asarray(w or [0], dtype=np.int64)
        self.occ_h = np.asarray(h or [0], dtype=np.int64)
        self.occ_org = np.asarray(org or [[0.0, 0.0]], dtype=np.float64).reshape(-1, 2)
        self.res = np.asarray(res or [1.0], dtype=np.float64)

    def scan(self, state) -> tuple[np.ndarray, np.ndarray]:
        sim = self.sim
        return _scan(
            state.ped_pos,
            state.ped_active,
            state.layout,
            self.radius,
            TOL_M,
            sim.segments,
            sim.segment_offsets,
            self.occ,
            self.occ_off,
            self.occ_w,
            self.occ_h,
            self.occ_org,
            self.res,
        )


CHECKS: tuple[str, ...] = (
    "nonfinite_obs",
    "nonfinite_reward",
    "obs_out_of_space",
    "ped_overlaps",
    "obstacle_entries",
    "centres_in_obstacles",
)
"""Counted per phase: ``reset`` (the state just after a reset) and ``episode``."""
CHECK_LABELS: dict[str, str] = {
    "nonfinite_obs": "non-finite observation values",
    "nonfinite_reward": "non-finite rewards",
    "obs_out_of_space": "observation values outside [-1e4, 1e4]",
    "ped_overlaps": "pedestrian overlaps > 1 mm (pair-steps)",
    "obstacle_entries": "obstacle entries > 1 mm (pedestrian-steps)",
    "centres_in_obstacles": "centres on obstacle cells (pedestrian-steps)",
}


@dataclass(frozen=True)
class MemoryReading:
    """The resident memory at one point of a soak and what the soak had stepped in by then."""

    steps: int  # env steps counted so far (the warm-up pass of ``--warm-layouts`` not included)
    rss_mib: float  # total (VmRSS)
    anon_mib: float  # anonymous (RssAnon)
    file_mib: float  # file-backed (RssFile)
    layouts: int  # distinct layouts of the pools stepped in
    pairs: int  # slot-layout pairs stepped in (see the module)


@dataclass
class SoakReport:
    """What a soak counted."""

    steps: int = 0
    seconds: float = 0.0
    counts: dict[str, Counter] = field(
        default_factory=lambda: {"reset": Counter(), "episode": Counter()}
    )
    exceptions: Counter = field(default_factory=Counter)
    first_tracebacks: list[str] = field(default_factory=list)
    max_overlap_m: float = 0.0
    max_entry_m: float = 0.0
    steps_by: Counter = field(default_factory=Counter)  # (cell label, policy) -> env steps
    episodes_by: Counter = field(default_factory=Counter)
    outcomes: Counter = field(default_factory=Counter)
    memory: list[MemoryReading] = field(default_factory=list)  # the memory readings
    incidents: list[str] = field(default_factory=list)  # the first few geometric findings
    build_s: float = 0.0
    warm_steps: int = 0  # env steps of the warm-up pass (``--warm-layouts``), not in ``steps``
    warm_s: float = 0.0
    memory_built: MemoryReading | None = None  # after building the envs, before the warm-up pass
    pairs_seen: set[tuple[str, str, str]] = field(default_factory=set)  # (cell, robot, layout)
    n_pairs: int = 0  # slot-layout pairs of the run
    n_layouts: int = 0  # distinct layouts of the pools

    @property
    def rss(self) -> list[tuple[int, float]]:
        """``(env steps, MiB)`` of every reading's total."""
        return [(m.steps, m.rss_mib) for m in self.memory]

    @property
    def layouts_seen(self) -> set[str]:
        """The distinct layouts stepped in (open space not counted)."""
        return {name for _, _, name in self.pairs_seen if name != OPEN_SPACE}

    def read_memory(self) -> MemoryReading:
        """A memory reading now, at the current step count (appended to ``memory``)."""
        total, anon, file = memory_mib()
        reading = MemoryReading(
            self.steps, total, anon, file, len(self.layouts_seen), len(self.pairs_seen)
        )
        self.memory.append(reading)
        return reading

    def warm_reading(self) -> MemoryReading | None:
        """The first reading at which every slot-layout pair had been stepped (warm-up over),
        None when warm-up did not end."""
        return next((m for m in self.memory if m.pairs >= self.n_pairs), None)

    def total(self, check: str) -> int:
        return sum(c[check] for c in self.counts.values())

    @property
    def n_exceptions(self) -> int:
        return sum(self.exceptions.values())

    @property
    def failures(self) -> dict[str, int]:
        """Every non-zero count (empty: a clean run)."""
        out = {k: self.total(k) for k in CHECKS if self.total(k)}
        if self.n_exceptions:
            out["exceptions"] = self.n_exceptions
        return out


class _Slot:
    """A vector env of one cell and policy, its geometry and its robot."""

    def __init__(self, cell: Cell, policy: str, n_env: int, seed: int) -> None:
        cfg = cell.config()
        self.hero = None
        if policy == "hero":
            from heronav.policies.hero_checkpoint import shipped_checkpoint
            from heronav.policies.lookahead import HeroPolicy, load_checkpoint

            model, trained, _ = load_checkpoint(shipped_checkpoint(cell.kind, "l"))
            cfg = cfg.replace(observation=trained.observation)
            self.hero = HeroPolicy(model, cfg.replace(reward=trained.reward))
        self.cell, self.policy = cell, policy
        self.venv = HeroNavVectorEnv(n_env, cfg)
        self.geometry = Geometry(self.venv)
        self.n_actions = int(self.venv.single_action_space.n)
        self.seed = seed

    def actions(self, rng: np.random.Generator) -> np.ndarray:
        if self.hero is not None:
            return self.hero.act(self.venv.sim, self.venv.state)
        return rng.integers(0, self.n_actions, self.venv.num_envs)

    @property
    def pool(self) -> tuple[str, ...]:
        """The layouts its envs are drawn in (open space alone for a ``crowd`` cell)."""
        return self.venv.sim.layout_names or (OPEN_SPACE,)

    def pairs(self, layout: np.ndarray) -> set[tuple[str, str, str]]:
        """Its slot-layout pairs of envs in layouts ``layout`` (indices into the pool, -1 open
        space)."""
        names = self.venv.sim.layout_names
        return {
            (self.cell.label, self.policy, names[li] if li >= 0 else OPEN_SPACE)
            for li in np.unique(layout).tolist()
        }


def _check(report: SoakReport, slot: _Slot, obs: dict, reward: np.ndarray | None) -> None:
    state = slot.venv.state
    fresh = state.t == 0
    phases = (("reset", fresh), ("episode", ~fresh))
    bad_obs = np.zeros(len(fresh), dtype=np.int64)
    big_obs = np.zeros(len(fresh), dtype=np.int64)
    for v in obs.values():
        if v.dtype.kind != "f":
            continue
        flat = v.reshape(len(fresh), -1)
        bad_obs += (~np.isfinite(flat)).sum(axis=1)
        big_obs += (np.abs(flat) > BOX_LIMIT).sum(axis=1)
    bad_rew = (
        np.zeros(len(fresh), dtype=np.int64)
        if reward is None
        else (~np.isfinite(reward)).astype(np.int64)
    )
    ints, floats = slot.geometry.scan(state)
    for name, mask in phases:
        c = report.counts[name]
        c["nonfinite_obs"] += int(bad_obs[mask].sum())
        c["obs_out_of_space"] += int(big_obs[mask].sum())
        c["nonfinite_reward"] += int(bad_rew[mask].sum())
        c["ped_overlaps"] += int(ints[0][mask].sum())
        c["obstacle_entries"] += int(ints[1][mask].sum())
        c["centres_in_obstacles"] += int(ints[2][mask].sum())
    for e in np.flatnonzero(ints.any(axis=0)):
        if len(report.incidents) >= MAX_INCIDENTS:
            break
        li = int(state.layout[e])
        where = slot.venv.sim.layout_names[li] if li >= 0 else "open space"
        report.incidents.append(
            f"{slot.cell.label}/{slot.policy} env {e} step {int(state.t[e])} in {where}: "
            f"{int(ints[0, e])} overlaps (deepest {1e3 * floats[0, e]:.2f} mm), "
            f"{int(ints[1, e])} obstacle entries (deepest {1e3 * floats[1, e]:.2f} mm), "
            f"{int(ints[2, e])} centres on obstacle cells"
        )
    report.max_overlap_m = max(report.max_overlap_m, float(floats[0].max(initial=0.0)))
    report.max_entry_m = max(report.max_entry_m, float(floats[1].max(initial=0.0)))


def _exception(report: SoakReport, where: str, exc: BaseException) -> None:
    report.exceptions[f"{where}: {type(exc).__name__}"] += 1
    if len(report.first_tracebacks) < 5:
        report.first_tracebacks.append(
            "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
        )


def _reset(report: SoakReport, slot: _Slot, seed: int) -> bool:
    try:
        obs, _ = slot.venv.reset(seed=seed)
    except Exception as exc:  # counted: the soak goes on with other seeds
        _exception(report, "reset", exc)
        return False
    _check(report, slot, obs, None)
    return True


def _step(
    report: SoakReport, slot: _Slot, rng: np.random.Generator, seeds
) -> tuple[np.ndarray, dict] | None:
    """One checked vector step of ``slot`` with its robot: ``(done, info)``, or None when it
    raised (counted; the env starts over with the next of ``seeds``)."""
    report.pairs_seen |= slot.pairs(slot.venv.state.layout)
    try:
        act = slot.actions(rng)
        obs, reward, term, trunc, info = slot.venv.step(act)
    except Exception as exc:  # counted; the env starts over
        _exception(report, "hero" if slot.policy == "hero" else "step", exc)
        _reset(report, slot, next(seeds) * 64)
        return None
    _check(report, slot, obs, reward)
    return term | trunc, info


def _warm_layouts(
    report: SoakReport, slots: dict[tuple[str, str], _Slot], rng: np.random.Generator, seeds
) -> None:
    """The warm-up pass of ``--warm-layouts``: every slot resets its envs into every layout of
    its pool, one layout an env (the last block wraps round to the first layouts), and steps
    once with its robot per block; then it starts over from a fresh seed."""
    for slot in slots.values():
        n = slot.venv.num_envs
        n_pool = len(slot.venv.sim.layout_names)
        for first in range(0, max(n_pool, 1), n):
            obs = None
            for e in range(n if n_pool else 0):
                options = {"layout": (first + e) % n_pool, "reset_mask": np.arange(n) == e}
                try:
                    obs, _ = slot.venv.reset(options=options)
                except Exception as exc:  # counted; the pass goes on
                    _exception(report, "reset", exc)
            if obs is not None:
                _check(report, slot, obs, None)
            if _step(report, slot, rng, seeds) is not None:
                report.warm_steps += n
        _reset(report, slot, next(seeds) * 64)  # no layout option left for the autoresets


def run_soak(
    steps: int = 1_000_000,
    *,
    hero_share: float = 0.05,
    n_env: int = 16,
    hero_n_env: int = 8,
    seed: int = 0,
    chunk: int = 50,
    rss_every: int = 100_000,
    cells: tuple[Cell, ...] = CELLS,
    warm_layouts: bool = False,
    progress: bool = False,
) -> SoakReport:
    """Run the soak for at least ``steps`` env steps; returns its counts (see the module).
    ``warm_layouts``: the warm-up pass of ``--warm-layouts`` first."""
    report = SoakReport()
    rng = np.random.default_rng(seed)
    t0 = time.perf_counter()
    policies = POLICIES if hero_share > 0 else ("random",)
    slots: dict[tuple[str, str], _Slot] = {}
    seeds = iter(range(seed * 1_000_003, 2**62))
    for cell in cells:
        for pol in policies:
            slot = _Slot(cell, pol, hero_n_env if pol == "hero" else n_env, seed)
            slots[cell.label, pol] = slot
            _reset(report, slot, next(seeds) * 64)
    report.n_pairs = sum(len(slot.pool) for slot in slots.values())
    report.n_layouts = len({name for slot in slots.values() for name in slot.venv.sim.layout_names})
    report.build_s = time.perf_counter() - t0
    if warm_layouts:
        report.memory_built = MemoryReading(0, *memory_mib(), 0, 0)
        if progress:
            print(f"  after building the envs: {_memory_line(report.memory_built)}", flush=True)
        t_warm = time.perf_counter()
        _warm_layouts(report, slots, rng, seeds)
        report.warm_s = time.perf_counter() - t_warm
    report.read_memory()
    t1 = time.perf_counter()
    if progress:
        print(f"  {0:>10,d} steps, {0.0:7.1f} s, {_memory_line(report.memory[-1])}", flush=True)
    next_rss = rss_every
    hero_steps = 0
    while report.steps < steps:
        pol = "hero" if "hero" in policies and hero_steps < hero_share * report.steps else "random"
        cell = cells[int(rng.integers(len(cells)))]
        slot = slots[cell.label, pol]
        for _ in range(chunk):
            stepped = _step(report, slot, rng, seeds)
            if stepped is None:
                continue
            done, info = stepped
            n = slot.venv.num_envs
            report.steps += n
            if pol == "hero":
                hero_steps += n
            report.steps_by[cell.label, pol] += n
            report.episodes_by[cell.label, pol] += int(done.sum())
            for k in info["outcome"][done]:
                report.outcomes[int(k)] += 1
            if report.steps >= next_rss:
                reading = report.read_memory()
                if progress:
                    dt = time.perf_counter() - t1
                    print(
                        f"  {report.steps:>10,d} steps, {dt:7.1f} s, {_memory_line(reading)},"
                        f" failures so far: {report.failures or 'none'}",
                        flush=True,
                    )
                next_rss += rss_every
            if report.steps >= steps:
                break
    report.seconds = time.perf_counter() - t1
    if report.memory[-1].steps != report.steps:
        report.read_memory()
    return report


def _memory_line(m: MemoryReading) -> str:
    return (
        f"RSS {m.rss_mib:.1f} MiB (anon {m.anon_mib:.1f}, file {m.file_mib:.1f}), "
        f"{m.layouts} layouts, {m.pairs} slot-layout pairs"
    )


def memory_summary(report: SoakReport) -> list[str]:
    """The memory readings' table and the growth after warm-up (see the module)."""
    lines = [
        f"{'env steps':>10} {'RSS MiB':>9} {'RssAnon':>9} {'RssFile':>9} "
        f"{'layouts':>9} {'slot-layout pairs':>18}"
    ]
    rows = ([("built", report.memory_built)] if report.memory_built else []) + [
        (f"{m.steps:,d}", m) for m in report.memory
    ]
    for at, m in rows:
        layouts, pairs = f"{m.layouts}/{report.n_layouts}", f"{m.pairs:,d}/{report.n_pairs:,d}"
        lines.append(
            f"{at:>10} {m.rss_mib:9.1f} {m.anon_mib:9.1f} {m.file_mib:9.1f} "
            f"{layouts:>9} {pairs:>18}"
        )
    if report.memory_built:
        lines.append(
            f"(built: after building the envs; the warm-up pass then stepped every slot in every "
            f"layout of its pool: {report.warm_steps:,d} env steps in {report.warm_s:.1f} s, not "
            f"counted in the steps)"
        )
    if not report.memory:
        return lines
    warm, last = report.warm_reading(), report.memory[-1]

    def growth(since: MemoryReading) -> tuple[str, float]:
        """The growth from ``since`` to the last reading, and the peak's rise over it."""
        peak = max(m.rss_mib for m in report.memory if m.steps >= since.steps) - since.rss_mib
        anon, file = last.anon_mib - since.anon_mib, last.file_mib - since.file_mib
        text = (
            f"RSS {last.rss_mib - since.rss_mib:+.1f} MiB (anon {anon:+.1f}, file {file:+.1f}) "
            f"from {since.steps:,d} to {last.steps:,d} steps, peak {peak:+.1f} MiB"
        )
        return text, peak

    rule = (
        "warm-up ends at the first reading at which every slot (cell and robot) had stepped in "
        f"every layout of its pool ({report.n_pairs:,d} slot-layout pairs)"
    )
    if warm is None:
        lines += [
            f"{rule}: not over by the last reading ({last.pairs:,d} pairs stepped), so growth "
            "after warm-up is not measured (--warm-layouts ends it before counting)",
            f"growth from the first reading, warm-up included: {growth(report.memory[0])[0]}",
        ]
    else:
        text, peak = growth(warm)
        verdict = "within" if peak < GROWTH_BOUND_MIB else "over"
        lines += [
            f"{rule}: at {warm.steps:,d} steps",
            f"growth after warm-up: {text}; the peak is {verdict} the bound of 50 MB "
            f"({GROWTH_BOUND_MIB:.1f} MiB)",
        ]
    return lines


def format_report(report: SoakReport) -> str:
    """The figures and the summary table of a run."""
    from heronav.sim.state import OUTCOMES

    lines = [
        f"soak: {report.steps:,d} env steps in {report.seconds:.1f} s "
        f"({report.steps / max(report.seconds, 1e-9):,.0f} steps/s wall; "
        f"{report.build_s:.1f} s building the envs)",
        "",
        f"{'cell':14} {'robot':7} {'env steps':>10} {'episodes':>9}",
    ]
    for (label, pol), n in sorted(report.steps_by.items()):
        lines.append(f"{label:14} {pol:7} {n:10,d} {report.episodes_by[label, pol]:9,d}")
    total_ep = sum(report.outcomes.values())
    out = ", ".join(
        f"{OUTCOMES[k]} {100 * v / max(total_ep, 1):.1f}%"
        for k, v in sorted(report.outcomes.items())
    )
    lines += ["", f"episodes ended: {total_ep:,d} ({out})", ""]
    lines.append(f"{'check':46} {'at reset':>9} {'in episode':>11}")
    for k in CHECKS:
        r, e = report.counts["reset"][k], report.counts["episode"][k]
        lines.append(f"{CHECK_LABELS[k]:46} {r:9,d} {e:11,d}")
    lines.append(f"{'exceptions (step, reset, HERO)':46} {report.n_exceptions:21,d}")
    for k, v in sorted(report.exceptions.items()):
        lines.append(f"  {k}: {v}")
    lines.append(
        f"deepest pedestrian overlap {1e3 * report.max_overlap_m:.2f} mm, deepest obstacle entry "
        f"{1e3 * report.max_entry_m:.2f} mm (counted beyond {1e3 * TOL_M:g} mm)"
    )
    lines += [""] + memory_summary(report)
    if report.incidents:
        lines += ["", "first geometric findings:"] + [f"  {x}" for x in report.incidents]
    if report.first_tracebacks:
        lines += ["", "first exceptions:"] + report.first_tracebacks
    lines.append("")
    lines.append(
        "FAIL: " + ", ".join(f"{k} {v:,d}" for k, v in report.failures.items())
        if report.failures
        else "OK: every count is zero"
    )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1_000_000, help="env steps in all")
    ap.add_argument("--hero-share", type=float, default=0.05, help="share of HERO steps (0: none)")
    ap.add_argument("--n-env", type=int, default=16, help="sub-envs per random-action env")
    ap.add_argument("--hero-n-env", type=int, default=8, help="sub-envs per HERO env")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--chunk", type=int, default=50, help="vector steps per chunk (one cell)")
    ap.add_argument("--rss-every", type=int, default=100_000, help="env steps between RSS reads")
    ap.add_argument(
        "--warm-layouts",
        action="store_true",
        help="step every slot in every layout of its pool before counting (ends warm-up)",
    )
    args = ap.parse_args(argv)
    print(
        f"soak: {args.steps:,d} env steps, HERO share {args.hero_share:g}, seed {args.seed}, "
        f"cells {', '.join(c.label for c in CELLS)}"
        + (", warm-up pass over every layout" if args.warm_layouts else ""),
        flush=True,
    )
    report = run_soak(
        args.steps,
        hero_share=args.hero_share,
        n_env=args.n_env,
        hero_n_env=args.hero_n_env,
        seed=args.seed,
        chunk=args.chunk,
        rss_every=args.rss_every,
        warm_layouts=args.warm_layouts,
        progress=True,
    )
    print(format_report(report), flush=True)
    return 1 if report.failures else 0


if __name__ == "__main__":
    sys.exit(main())
