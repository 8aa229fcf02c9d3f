"""Env steps per second of HERO-Sim, observations included.

Single env and the batched vector env (E = 16, 64) at 5, 10 and 20 pedestrians, crowd-only
(circle crossing) and in a furnished layout (``procthor/house_100`` by default, ``--layout``
for another; local map on). Random discrete actions; finished episodes reset as in training.
In the layout every episode has exactly the row's crowd: the density cap of ``crowd+env``
(``scenario.humans_per_m2``, which would hold ``house_100``'s 20 m² of free floor to 4
pedestrians) is off here. Time is the CPU time of this thread
(``time.thread_time``: the machine is shared), the median of ``--reps`` runs.

The ``hero`` setting is the registered env as a new user makes it: ``gym.make("HeroNav-v0")``
(Gymnasium's wrappers included) with ``env.action_space.sample()`` actions, a layout of the
235 training layouts drawn at every reset and the preset's crowd (10 pedestrians, capped by the
layout's free floor); E = 16 and 64 are ``gym.make_vec("HeroNav-v0", vectorization_mode=
"vector_entry_point")``, the native vector env on the same preset. Above its row it prints how
long ``gym.make`` and the first reset took and how many layouts the disk cache held then
(``heronav.layouts.cache``: an empty cache builds each layout the first time it is drawn;
``heronav layouts build-cache`` builds them ahead).

Two figures per cell: steps/s with the resets included, and in brackets steps/s of the steps
alone (the time spent in episode resets subtracted; in layouts a reset routes every pedestrian
by geodesic paths, milliseconds each, and random actions end episodes after a few steps).

Below each row: milliseconds of thread CPU time per episode reset (median over the runs). A
setting that cannot be reset (``procthor/house_100`` has no room for 20 pedestrians with the
spawn separation) prints the reason instead of a row. ``--compare-skimage`` runs every
``crowd+env`` cell twice, first with the routing search of scikit-image's ``MCP_Geometric``
(``heronav.layouts.routing_reference.use_skimage_search``: the reference search the compiled
one replicates; same routes) and then the compiled search, and prints the ratios.

Reference: CrowdNav's env (``crowd_sim.py``, Python-RVO2 humans) manages about 2,100 steps/s at
10 humans on one core (``notes/orca.md``, section 7.2); it cannot be run here, so the figure is a
constant.

Run: ``python benchmarks/env_throughput.py [--seconds 1] [--reps 3] [--humans 5 10 20]
[--settings crowd crowd+env hero] [--layout procthor/house_100] [--compare-skimage]`` (one
core: ``taskset -c 0``). To compare commits on a shared machine, run each commit's copy of this
script with its ``src`` first on ``PYTHONPATH``, alternately and more than once
(``docs/env.md``, "Layout resets, second pass").
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym
import numpy as np

from heronav.envs import ENV_IDS, HeroNavEnv, HeroNavVectorEnv, resolve_config
from heronav.layouts.routing_reference import use_skimage_search
from heronav.sim import EnvConfig, crowd_preset

CROWDNAV_10 = 2100.0
"""CrowdNav's env steps/s at 10 humans, one core (notes/orca.md 7.2; not runnable here)."""


def _cfg(kind: str, n: int, layout: str) -> EnvConfig:
    if kind == "crowd":
        return crowd_preset(n)
    return EnvConfig().replace(
        scenario={
            "n_humans": n,
            "max_humans": max(n, 20),
            "humans_per_m2": 0.0,  # exactly n pedestrians (no density cap)
            "layouts": (layout,),
        }
    )


class _ResetClock:
    """Accumulates the thread CPU time spent in a wrapped callable."""

    def __init__(self, fn):
        self.fn, self.total, self.calls = fn, 0.0, 0

    def __call__(self, *args, **kwargs):
        t0 = time.thread_time()
        try:
            return self.fn(*args, **kwargs)
        finally:
            self.total += time.thread_time() - t0
            self.calls += 1

    @property
    def ms(self) -> float:
        return 1e3 * self.total / max(self.calls, 1)


def single(cfg: EnvConfig, seconds: float) -> tuple[float, float, float, int]:
    env = HeroNavEnv(cfg)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(20):  # warm-up (compilation)
        _, _, t, tr, _ = env.step(int(rng.integers(126)))
        if t or tr:
            env.reset()
    reset = _ResetClock(env.reset)
    steps, t0 = 0, time.thread_time()
    while time.thread_time() - t0 < seconds:
        _, _, t, tr, _ = env.step(int(rng.integers(126)))
        steps += 1
        if t or tr:
            reset()
    dt = time.thread_time() - t0
    crowd = int(env.state.ped_active.sum())
    return steps / dt, steps / max(dt - reset.total, 1e-9), reset.ms, crowd


def batched(cfg: EnvConfig, n_env: int, seconds: float) -> tuple[float, float, float, float]:
    venv = HeroNavVectorEnv(n_env, cfg)
    venv.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(10):
        venv.step(rng.integers(0, 126, n_env))
    reset = _ResetClock(venv.sim.reset_env)
    venv.sim.reset_env = reset  # instance attribute: times the autoresets inside step
    calls, t0 = 0, time.thread_time()
    while time.thread_time() - t0 < seconds:
        venv.step(rng.integers(0, 126, n_env))
        calls += 1
    dt = time.thread_time() - t0
    crowd = float(venv.state.ped_active.sum(axis=1).mean())
    return calls * n_env / dt, calls * n_env / max(dt - reset.total, 1e-9), reset.ms, crowd


HERO_ID = "HeroNav-v0"
"""The registered id the ``hero`` setting makes."""
HERO_PRESET = "hero"
"""Its preset (``heronav.envs.ENV_IDS``)."""


def hero_single(env: gym.Env, seconds: float) -> tuple[float, float, float, float]:
    """:func:`single` on a made env (``gym.make``), with its action space's random actions."""
    for _ in range(20):
        _, _, t, tr, _ = env.step(env.action_space.sample())
        if t or tr:
            env.reset()
    reset = _ResetClock(env.reset)
    steps, t0 = 0, time.thread_time()
    while time.thread_time() - t0 < seconds:
        _, _, t, tr, _ = env.step(env.action_space.sample())
        steps += 1
        if t or tr:
            reset()
    dt = time.thread_time() - t0
    crowd = float(env.unwrapped.state.ped_active.sum())
    return steps / dt, steps / max(dt - reset.total, 1e-9), reset.ms, crowd


def hero_batched(venv, seconds: float) -> tuple[float, float, float, float]:
    """:func:`batched` on a made vector env (``gym.make_vec``), random actions."""
    n_env = venv.num_envs
    sim = venv.unwrapped.sim
    for _ in range(10):
        venv.step(venv.action_space.sample())
    reset = _ResetClock(sim.reset_env)
    sim.reset_env = reset
    calls, t0 = 0, time.thread_time()
    try:
        while time.thread_time() - t0 < seconds:
            venv.step(venv.action_space.sample())
            calls += 1
    finally:
        del sim.reset_env
    dt = time.thread_time() - t0
    crowd = float(venv.unwrapped.state.ped_active.sum(axis=1).mean())
    return calls * n_env / dt, calls * n_env / max(dt - reset.total, 1e-9), reset.ms, crowd


def _hero_cells(reps: int, seconds: float) -> list[tuple[float, ...]]:
    """The ``hero`` row: ``gym.make`` single env, then ``gym.make_vec`` at E = 16 and 64;
    prints the first reset's time (and the layout cache it found) before."""
    from heronav.sim.world import layout_pool

    names = layout_pool(resolve_config(HERO_PRESET))
    try:
        from heronav.layouts import cache
    except ImportError:  # code before the layout cache (comparisons across commits)
        where = "no layout cache in this code"
    else:
        on_disk = sum(cache.entry_path(n).is_file() for n in names)
        where = (
            f"{on_disk} of the pool's {len(names)} layouts in the disk cache {cache.cache_dir()}"
        )
    t0 = time.perf_counter()
    env = gym.make(HERO_ID)
    t1 = time.perf_counter()
    env.reset(seed=0)
    t2 = time.perf_counter()
    env.action_space.seed(0)
    print(
        f"{HERO_ID}: gym.make {t1 - t0:.2f} s, first reset {t2 - t1:.2f} s (wall time; {where})",
        flush=True,
    )
    assert ENV_IDS[HERO_ID] == HERO_PRESET
    cells = [_median_of(reps, lambda: hero_single(env, seconds))]
    for n_env in (16, 64):
        venv = gym.make_vec(HERO_ID, num_envs=n_env, vectorization_mode="vector_entry_point")
        venv.reset(seed=0)
        venv.action_space.seed(0)
        cells.append(_median_of(reps, lambda v=venv: hero_batched(v, seconds)))
    return cells


def _median_of(reps: int, run) -> tuple[float, ...]:
    """:func:`_median` of ``reps`` calls of ``run()``."""
    runs = [run() for _ in range(reps)]
    return (*(statistics.median(r[k] for r in runs) for k in range(3)), min(r[3] for r in runs))


def _median(reps: int, fn, *args) -> tuple[float, ...]:
    """Medians of steps/s, steps/s without resets and ms per reset; the smallest final crowd."""
    runs = [fn(*args) for _ in range(reps)]
    return (*(statistics.median(r[k] for r in runs) for k in range(3)), min(r[3] for r in runs))


def _cells(cfg: EnvConfig, reps: int, seconds: float) -> list[tuple[float, ...]]:
    return [
        _median(reps, single, cfg, seconds),
        _median(reps, batched, cfg, 16, seconds),
        _median(reps, batched, cfg, 64, seconds),
    ]


def _print(label: str, n: int, cells: list[tuple[float, ...]], capped: bool = False) -> None:
    row = " ".join(f"{a:8.0f} ({b:7.0f})" for a, b, _, _ in cells)
    print(f"{label:10} {n:6d} {row}")
    ms = " ".join(f"{c:15.2f} ms" for _, _, c, _ in cells)
    print(f"{'':10} {'':6} {ms}  per reset", flush=True)
    if capped:  # the crowd is capped by each layout's free floor
        crowd = " ".join(f"{m:18.1f}" for *_, m in cells)
        print(f"{'':10} {'':6} {crowd}  pedestrians at the end (capped by the floor area)")
    elif any(m < n for *_, m in cells):  # a layout too small for the crowd holds fewer
        crowd = " ".join(f"{m:18.1f}" for *_, m in cells)
        print(f"{'':10} {'':6} {crowd}  pedestrians at the end (fewer than {n})", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=1.0, help="CPU seconds per run")
    ap.add_argument("--reps", type=int, default=3, help="runs per cell (median reported)")
    ap.add_argument("--humans", type=int, nargs="+", default=[5, 10, 20])
    ap.add_argument(
        "--settings",
        nargs="+",
        choices=("crowd", "crowd+env", "hero"),
        default=["crowd", "crowd+env", "hero"],
    )
    ap.add_argument(
        "--layout", default="procthor/house_100", help="crowd+env: the furnished layout"
    )
    ap.add_argument(
        "--compare-skimage",
        action="store_true",
        help="crowd+env: also run with scikit-image's MCP search (the reference) and print ratios",
    )
    args = ap.parse_args()
    print(f"env steps/s (thread CPU time, median of {args.reps}); in brackets: resets excluded")
    if "crowd+env" in args.settings:
        print(f"crowd+env: {args.layout}, exactly the row's crowd (no density cap)")
    print(f"{'setting':10} {'humans':>6} {'single':>18} {'E=16':>18} {'E=64':>18}")
    for kind in args.settings:
        if kind == "hero":
            cells = _hero_cells(args.reps, args.seconds)
            _print("hero", resolve_config(HERO_PRESET).scenario.n_humans, cells, capped=True)
            continue
        for n in args.humans:
            cfg = _cfg(kind, n, args.layout)
            before = None
            try:
                if kind == "crowd+env" and args.compare_skimage:
                    with use_skimage_search():
                        before = _cells(cfg, args.reps, args.seconds)
                    _print("skimage", n, before)
                cells = _cells(cfg, args.reps, args.seconds)
            except ValueError as e:  # e.g. house_100 has no room for 20 spawn-separated bodies
                print(f"{kind:10} {n:6d} cannot reset: {e}", flush=True)
                continue
            _print(kind, n, cells)
            if before is not None:
                ratio = " ".join(
                    f"{a / a0:7.2f}x ({b / b0:6.2f}x)"
                    for (a, b, *_), (a0, b0, *_) in zip(cells, before, strict=True)
                )
                print(f"{'':10} {'':6} {ratio}  compiled / skimage")
            if n == 10 and kind == "crowd":
                ratio = " ".join(f"{a / CROWDNAV_10:17.1f}x" for a, *_ in cells)
                print(f"{'':10} {'':6} {ratio}  vs CrowdNav's {CROWDNAV_10:,.0f} steps/s")


if __name__ == "__main__":
    main()
