"""Env steps per second of HERO-Sim, observations included (issue #4).

Single env and the batched vector env (E = 16, 64) at 5, 10 and 20 pedestrians, crowd-only
(circle crossing) and in a furnished layout (``procthor/house_100``, local map on). Random
discrete actions; finished episodes reset as in training (included in the time). Reference in
the notes: CrowdNav's env manages about 2,100 steps/s at 10 humans (notes/orca.md, 7.2).

Run: ``python benchmarks/env_throughput.py [--seconds 2]`` (one core: ``taskset -c 0``).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from heronav.envs import HeroNavEnv, HeroNavVectorEnv
from heronav.sim import EnvConfig, crowd_preset

CROWDNAV_10 = 2100.0


def _cfg(kind: str, n: int) -> EnvConfig:
    if kind == "crowd":
        return crowd_preset(n)
    return EnvConfig().replace(scenario={"n_humans": n, "max_humans": max(n, 20)})


def single(cfg: EnvConfig, seconds: float) -> float:
    env = HeroNavEnv(cfg)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(20):  # warm-up (compilation)
        _, _, t, tr, _ = env.step(int(rng.integers(126)))
        if t or tr:
            env.reset()
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        _, _, t, tr, _ = env.step(int(rng.integers(126)))
        steps += 1
        if t or tr:
            env.reset()
    return steps / (time.perf_counter() - t0)


def batched(cfg: EnvConfig, n_env: int, seconds: float) -> float:
    venv = HeroNavVectorEnv(n_env, cfg)
    venv.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(10):
        venv.step(rng.integers(0, 126, n_env))
    calls, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        venv.step(rng.integers(0, 126, n_env))
        calls += 1
    return calls * n_env / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=2.0)
    ap.add_argument("--humans", type=int, nargs="+", default=[5, 10, 20])
    args = ap.parse_args()
    print(f"{'setting':10} {'humans':>6} {'single':>10} {'E=16':>10} {'E=64':>10}  (env steps/s)")
    for kind in ("crowd", "crowd+env"):
        for n in args.humans:
            cfg = _cfg(kind, n)
            s = single(cfg, args.seconds)
            b16 = batched(cfg, 16, args.seconds)
            b64 = batched(cfg, 64, args.seconds)
            print(f"{kind:10} {n:6d} {s:10.0f} {b16:10.0f} {b64:10.0f}", flush=True)
            if n == 10 and kind == "crowd":
                print(
                    f"{'':10} {'':6} {s / CROWDNAV_10:9.1f}x {b16 / CROWDNAV_10:9.1f}x "
                    f"{b64 / CROWDNAV_10:9.1f}x  vs CrowdNav's ~2,100 steps/s at 10 humans"
                )


if __name__ == "__main__":
    main()
