"""Env steps per second of HERO-Sim, observations included (issue #4).

Single env and the batched vector env (E = 16, 64) at 5, 10 and 20 pedestrians, crowd-only
(circle crossing) and in a furnished layout (``procthor/house_100``, local map on). Random
discrete actions; finished episodes reset as in training. Time is the CPU time of this thread
(``time.thread_time``: the machine is shared), the median of ``--reps`` runs.

Two figures per cell: steps/s with the resets included, and in brackets steps/s of the steps
alone (the time spent in episode resets subtracted; in layouts a reset routes every pedestrian
by geodesic paths, milliseconds each, and random actions end episodes after a few steps).

Reference: CrowdNav's env (``crowd_sim.py``, Python-RVO2 humans) manages about 2,100 steps/s at
10 humans on one core (``notes/orca.md``, section 7.2); it cannot be run here, so the figure is a
constant.

Run: ``python benchmarks/env_throughput.py [--seconds 1] [--reps 3]`` (one core:
``taskset -c 0``).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from heronav.envs import HeroNavEnv, HeroNavVectorEnv
from heronav.sim import EnvConfig, crowd_preset

CROWDNAV_10 = 2100.0
"""CrowdNav's env steps/s at 10 humans, one core (notes/orca.md 7.2; not runnable here)."""


def _cfg(kind: str, n: int) -> EnvConfig:
    if kind == "crowd":
        return crowd_preset(n)
    return EnvConfig().replace(scenario={"n_humans": n, "max_humans": max(n, 20)})


class _ResetClock:
    """Accumulates the thread CPU time spent in a wrapped callable."""

    def __init__(self, fn):
        self.fn, self.total = fn, 0.0

    def __call__(self, *args, **kwargs):
        t0 = time.thread_time()
        try:
            return self.fn(*args, **kwargs)
        finally:
            self.total += time.thread_time() - t0


def single(cfg: EnvConfig, seconds: float) -> tuple[float, float]:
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
    return steps / dt, steps / max(dt - reset.total, 1e-9)


def batched(cfg: EnvConfig, n_env: int, seconds: float) -> tuple[float, float]:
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
    return calls * n_env / dt, calls * n_env / max(dt - reset.total, 1e-9)


def _median(reps: int, fn, *args) -> tuple[float, float]:
    runs = [fn(*args) for _ in range(reps)]
    return statistics.median(r[0] for r in runs), statistics.median(r[1] for r in runs)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=1.0, help="CPU seconds per run")
    ap.add_argument("--reps", type=int, default=3, help="runs per cell (median reported)")
    ap.add_argument("--humans", type=int, nargs="+", default=[5, 10, 20])
    args = ap.parse_args()
    print(f"env steps/s (thread CPU time, median of {args.reps}); in brackets: resets excluded")
    print(f"{'setting':10} {'humans':>6} {'single':>18} {'E=16':>18} {'E=64':>18}")
    for kind in ("crowd", "crowd+env"):
        for n in args.humans:
            cfg = _cfg(kind, n)
            cells = [
                _median(args.reps, single, cfg, args.seconds),
                _median(args.reps, batched, cfg, 16, args.seconds),
                _median(args.reps, batched, cfg, 64, args.seconds),
            ]
            row = " ".join(f"{a:8.0f} ({b:7.0f})" for a, b in cells)
            print(f"{kind:10} {n:6d} {row}", flush=True)
            if n == 10 and kind == "crowd":
                ratio = " ".join(f"{a / CROWDNAV_10:17.1f}x" for a, _ in cells)
                print(f"{'':10} {'':6} {ratio}  vs CrowdNav's {CROWDNAV_10:,.0f} steps/s")


if __name__ == "__main__":
    main()
