"""HERO policy performance: decision time, training throughput, time to SR 0.95 (issue 6).

Prints:

* the decision time of the one-step lookahead (126 actions, 10 visible pedestrians, the
  64 x 64 local map's window, one env, one core), split into its parts, for the exact-warp
  and the learned next map, median and fastest repetition; the target is at most 5 ms;
* training throughput on ``crowd``: env steps per second of collection (16 envs, epsilon 0.5)
  and gradient steps per second (batch 64), one core;
* with ``--log RUN/log.csv``: the wall time at which a training run's validation SR first
  reached 0.95 (target: under 30 minutes on 2 cores).

    python benchmarks/policy.py [--reps 30] [--log runs/hero/hero-l-crowd-s0/log.csv]
"""

from __future__ import annotations

import argparse
import csv
import tempfile
import time

import numpy as np
import torch

from heronav.policies.lookahead import HeroConfig, HeroModel, HeroPolicy
from heronav.sim import EnvConfig, Simulator, crowd_preset
from heronav.train.config import ILConfig, PolicyTrainConfig, RLConfig
from heronav.train.trainer import Trainer


def _ten_visible(next_map: str, reps: int) -> dict[str, float]:
    cfg = EnvConfig(
        action="discrete",
        scenario={"layouts": ["procthor/house_100"], "n_humans": 20, "max_humans": 20},
    )
    sim = Simulator(cfg, 1)
    st = sim.new_state()
    rng = np.random.default_rng(0)
    sim.reset_env(st, 0, rng)
    # Exactly 10 visible: keep the 10 nearest pedestrians, move them inside the window.
    d = np.linalg.norm(st.ped_pos[0] - st.robot_pos[0], axis=1)
    order = np.argsort(d)
    st.ped_active[0] = False
    st.ped_active[0, order[:10]] = True
    ang = np.linspace(0, 2 * np.pi, 10, endpoint=False)
    ring = st.robot_pos[0] + np.stack([np.cos(ang), np.sin(ang)], 1) * 1.5
    st.ped_pos[0, order[:10]] = ring
    st.ped_hist[0, order[:10]] = ring[:, None]
    torch.manual_seed(0)
    pol = HeroPolicy(HeroModel(HeroConfig(next_map=next_map), cfg), cfg)
    o = pol.observe(sim, st)
    assert int(o.current.mask.sum()) == 10, int(o.current.mask.sum())
    for _ in range(30):  # warm-up: compilation, allocator, caches
        pol.act(sim, st)
    parts: dict[str, list[float]] = {"observe+predict": [], "network": [], "total": []}
    for _ in range(reps):
        t0 = time.perf_counter()
        o = pol.observe(sim, st)
        t1 = time.perf_counter()
        pol.q_values(sim, st, o)
        t2 = time.perf_counter()
        parts["observe+predict"].append(t1 - t0)
        parts["network"].append(t2 - t1)
        parts["total"].append(t2 - t0)
    out = {k: float(np.median(v)) * 1e3 for k, v in parts.items()}
    out["total (min)"] = float(np.min(parts["total"])) * 1e3
    return out


def _training_throughput(rounds: int) -> tuple[float, float]:
    env = crowd_preset(5).replace(action="discrete")
    cfg = PolicyTrainConfig(
        env=env,
        il=ILConfig(episodes=0, updates=0),
        rl=RLConfig(episodes=16 * rounds, n_env=16, buffer=20_000),
        threads=1,
    )
    with tempfile.TemporaryDirectory() as tmp:
        tr = Trainer(cfg, tmp)
        tr.collect(tr._seeds("rl", 0, 16), epsilon=0.5)  # warm-up (compilation)
        t0 = time.perf_counter()
        steps = 0
        for r in range(rounds):
            steps += tr.collect(tr._seeds("rl", 16 * (r + 1), 16), epsilon=0.5)["steps"]
        t1 = time.perf_counter()
        tr.model.train()
        n_up = 50
        for _ in range(n_up):
            tr.update("rl")
        t2 = time.perf_counter()
    return steps / (t1 - t0), n_up / (t2 - t1)


def _time_to_sr(log: str, target: float) -> str:
    with open(log, newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["phase"] == "val"]
    for r in rows:
        if float(r["sr"]) >= target:
            return (
                f"validation SR {float(r['sr']):.3f} >= {target} at {float(r['wall_s']) / 60:.1f} "
                f"min ({r['episodes']} RL episodes)"
            )
    best = max((float(r["sr"]) for r in rows), default=float("nan"))
    return f"validation SR never reached {target} (best {best:.3f} over {len(rows)} validations)"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=30)
    ap.add_argument("--rounds", type=int, default=3, help="collection rounds for throughput")
    ap.add_argument("--log", default=None, help="a training run's log.csv")
    args = ap.parse_args()
    torch.set_num_threads(1)
    print(
        "decision time (1 env, 126 actions, 10 visible pedestrians, 1 thread), median ms "
        "(and the fastest repetition, less exposed to a shared machine's noise):"
    )
    for nm in ("exact", "learned"):
        t = _ten_visible(nm, args.reps)
        parts = ", ".join(f"{k} {v:.2f}" for k, v in t.items())
        print(f"  next map {nm:8s}: {parts}   (target total <= 5 ms)")
    sps, ups = _training_throughput(args.rounds)
    print(f"training throughput (crowd, 16 envs, 1 thread): {sps:,.0f} env steps/s collected, "
          f"{ups:.1f} gradient steps/s (batch 64)")  # fmt: skip
    if args.log:
        print(_time_to_sr(args.log, 0.95))


if __name__ == "__main__":
    main()
