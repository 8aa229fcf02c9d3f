"""HERO policy performance: decision time, training throughput, time to SR 0.95.

Prints:

* the decision time of the one-step lookahead (126 actions, 10 visible pedestrians, the
  64 x 64 local map's window, one env, one core), split into its parts, for the exact-warp
  and the learned next map, median and fastest repetition; the target is at most 5 ms; and
  beside it the decision of each graph baseline (RGL, SG-D3QN, IR-RE3; -l and -g) on the
  same state;
* batched decisions of the shipped HERO-l over 16 envs (10 pedestrians) in ``crowd`` and
  ``crowd+env``: observation and prediction, the transition of every action with the
  candidates' inputs, the whole lookahead, and the evaluation loop with its env steps and
  resets, per env step;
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

from heronav.evaluation import evaluate
from heronav.evaluation.seeds import episode_seeds
from heronav.policies.lookahead import (
    HeroConfig,
    HeroModel,
    HeroPolicy,
    load_checkpoint,
    shipped_checkpoint,
)
from heronav.sim import EnvConfig, Simulator, crowd_preset
from heronav.train.config import ILConfig, PolicyTrainConfig, RLConfig
from heronav.train.trainer import Trainer


def _ten_visible_state(cfg: EnvConfig):
    """One env of ``procthor/house_100`` with exactly 10 pedestrians visible, on a ring of 1.5 m
    around the robot."""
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
    return sim, st


_TEN_CFG = EnvConfig(
    action="discrete",
    scenario={"layouts": ["procthor/house_100"], "n_humans": 20, "max_humans": 20},
)


def _ten_visible(next_map: str, reps: int, search_depth: int = 1) -> dict[str, float]:
    cfg = _TEN_CFG
    sim, st = _ten_visible_state(cfg)
    torch.manual_seed(0)
    pol = HeroPolicy(HeroModel(HeroConfig(next_map=next_map), cfg), cfg, search_depth=search_depth)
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


def _graph_decision(method: str, map_source: str, reps: int) -> dict[str, float]:
    """A graph baseline's decision on the same state as :func:`_ten_visible` (untrained weights:
    the cost does not depend on them), median and fastest repetition, ms."""
    from heronav.policies.graph_policy import GraphConfig, GraphModel, GraphPolicy

    cfg = _TEN_CFG.replace(observation={"cumulative_map": map_source == "cumulative"})
    sim, st = _ten_visible_state(cfg)
    torch.manual_seed(0)
    pol = GraphPolicy(GraphModel(GraphConfig(method=method, map_source=map_source), cfg), cfg)
    assert int(pol.observe(sim, st).mask.sum()) == 10
    for _ in range(10):  # warm-up
        pol.act(sim, st)
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        pol.act(sim, st)
        times.append(time.perf_counter() - t0)
    return {"total": float(np.median(times)) * 1e3, "total (min)": float(np.min(times)) * 1e3}


def _shipped(kind: str) -> tuple[HeroPolicy, EnvConfig]:
    """The shipped HERO-l of ``kind`` at 10 pedestrians (crowd+env: the test layouts)."""
    cfg = crowd_preset(10) if kind == "crowd" else EnvConfig(scenario={"split": "test"})
    cfg = cfg.replace(scenario={"n_humans": 10})
    model, trained, _ = load_checkpoint(shipped_checkpoint(kind, "l"))
    cfg = cfg.replace(observation=trained.observation)
    return HeroPolicy(model, cfg.replace(reward=trained.reward)), cfg


def _batched(kind: str, reps: int, episodes: int) -> dict[str, float]:
    """Per env step, ms: the parts of one decision of 16 envs just after their resets, and the
    evaluation loop (decisions, env steps and resets) over ``episodes`` test episodes."""
    pol, cfg = _shipped(kind)
    sim = Simulator(cfg.replace(action="discrete"), 16)
    st = sim.new_state()
    for e in range(16):
        sim.reset_env(st, e, np.random.default_rng(e), layout=e if sim.layout_names else None)
    parts: dict[str, list[float]] = {"observe": [], "transition+candidates": [], "q_values": []}
    for r in range(reps + 5):  # the first five warm up
        t0 = time.perf_counter()
        o = pol.observe(sim, st)
        t1 = time.perf_counter()
        pol.candidates(st, o, pol.lookahead(sim, st, o))
        t2 = time.perf_counter()
        pol.q_values(sim, st, o)
        t3 = time.perf_counter()
        if r >= 5:
            for k, dt in zip(parts, (t1 - t0, t2 - t1, t3 - t2), strict=True):
                parts[k].append(dt * 1e3 / 16)
    out = {k: float(np.median(v)) for k, v in parts.items()}
    evaluate(pol, cfg, episode_seeds("test", 16), n_env=16)  # warm-up: layouts, compilation
    t0 = time.perf_counter()
    rows = evaluate(pol, cfg, episode_seeds("test", episodes, 16), n_env=16, first_episode=16)
    out["eval loop"] = (time.perf_counter() - t0) * 1e3 / sum(r["steps"] for r in rows)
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
    ap.add_argument("--episodes", type=int, default=48, help="eval-loop episodes per scenario")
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
    t = _ten_visible("exact", args.reps, search_depth=2)
    parts = ", ".join(f"{k} {v:.2f}" for k, v in t.items())
    print(f"  HERO+ (search depth 2, width 4), next map exact: {parts}")
    for method in ("rgl", "sg-d3qn", "ir-re3"):
        for ms in ("local", "cumulative"):
            t = _graph_decision(method, ms, args.reps)
            parts = ", ".join(f"{k} {v:.2f}" for k, v in t.items())
            print(f"  {method:7s} {ms:10s}: {parts}   (observation, search and choice)")
    print(
        "batched decisions (16 envs, shipped HERO-l, 10 pedestrians, 1 thread), ms per env step"
        " (q_values: the whole decision after observe; eval loop: resets and env steps included):"
    )
    for kind in ("crowd", "crowd+env"):
        t = _batched(kind, args.reps, args.episodes)
        print(f"  {kind:9s}: " + ", ".join(f"{k} {v:.2f}" for k, v in t.items()))
    sps, ups = _training_throughput(args.rounds)
    print(f"training throughput (crowd, 16 envs, 1 thread): {sps:,.0f} env steps/s collected, "
          f"{ups:.1f} gradient steps/s (batch 64)")  # fmt: skip
    if args.log:
        print(_time_to_sr(args.log, 0.95))


if __name__ == "__main__":
    main()
