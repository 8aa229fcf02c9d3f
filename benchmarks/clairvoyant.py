"""How far a robot that knows the crowd's future gets in the evaluation episodes.

Run: ``python benchmarks/clairvoyant.py [--episodes 1000] [--seed 0] [--humans N]
[--humans-per-m2 D] [--out rows.csv]`` (the test episodes of ``heronav eval --scenario crowd+env``
by default; ``--seeds val`` for the validation ones). Prints the success rate of the replayed
plans with its Wilson 95 % interval, by layout source, and the episodes with no plan found.
See :mod:`heronav.policies.clairvoyant` for the search and what its figure bounds.
"""

from __future__ import annotations

import argparse
import csv
import io
import time
from collections import Counter
from pathlib import Path

import numpy as np

from heronav.bench.clairvoyant import run
from heronav.common.files import write_atomic
from heronav.evaluation.metrics import wilson_interval
from heronav.evaluation.seeds import episode_seeds
from heronav.policies.clairvoyant import DEDUP_M, LATTICE_M, SAMPLE_M
from heronav.sim import EnvConfig


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=1000)
    p.add_argument("--seed", type=int, default=0, help="first episode index")
    p.add_argument("--seeds", choices=["test", "val"], default="test")
    p.add_argument("--humans", type=int, default=None, help="scenario.n_humans")
    p.add_argument("--humans-per-m2", type=float, default=None, help="scenario.humans_per_m2")
    p.add_argument("--lattice", type=float, default=LATTICE_M, help="obstacle lattice (m)")
    p.add_argument("--dedup", type=float, default=DEDUP_M, help="position cell per step (m)")
    p.add_argument("--sample", type=float, default=SAMPLE_M, help="obstacle sample spacing (m)")
    p.add_argument("--out", default=None, help="write the per-episode rows to this CSV")
    args = p.parse_args()
    scen: dict = {"split": args.seeds}
    if args.humans is not None:
        scen["n_humans"] = args.humans
    if args.humans_per_m2 is not None:
        scen["humans_per_m2"] = args.humans_per_m2
    cfg = EnvConfig().replace(scenario=scen)
    seeds = episode_seeds(args.seeds, args.episodes, args.seed)
    t0 = time.process_time()
    rows = run(
        cfg, seeds, first_episode=args.seed, progress=True, lattice_m=args.lattice,
        dedup_m=args.dedup, sample_m=args.sample,
    )  # fmt: skip
    cpu = time.process_time() - t0
    n = len(rows)
    ok = sum(r["outcome"] == "success" for r in rows)
    lo, hi = wilson_interval(ok, n)
    print(f"clairvoyant ({args.seeds} episodes {args.seed}..{args.seed + n - 1}, "
          f"lattice {args.lattice} m, dedup {args.dedup} m, samples {args.sample} m)")  # fmt: skip
    print(f"  SR {ok / n:.3f} [{lo:.3f}, {hi:.3f}] over {n} episodes; "
          f"{cpu / n:.2f} s CPU per episode")  # fmt: skip
    print("  plans:", dict(Counter(r["status"] for r in rows)),
          "replays:", dict(Counter(r["outcome"] for r in rows)))  # fmt: skip
    for src in sorted({r["layout"].split("/")[0] for r in rows}):
        sub = [r for r in rows if r["layout"].startswith(src + "/")]
        k = sum(r["outcome"] == "success" for r in sub)
        print(f"  {src}: SR {k / len(sub):.3f} over {len(sub)} episodes")
    found = [r["planned_steps"] for r in rows if r["status"] == "found"]
    if found:
        print(f"  plan length: mean {np.mean(found):.1f} steps, median {np.median(found):.0f}")
    if args.out:
        buf = io.StringIO(newline="")
        w = csv.DictWriter(buf, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
        write_atomic(Path(args.out), buf.getvalue())


if __name__ == "__main__":
    main()
