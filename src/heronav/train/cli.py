"""``heronav train``: imitation + RL training of HERO or a graph baseline (``heronav.cli``).

Torch and the trainer are imported inside the handler so that building the parser stays light.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from heronav.common.errors import command, nonnegative_int, positive_int
from heronav.train.choice import CHOICE_EPISODES


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``train`` parser."""
    p = subparsers.add_parser("train", help="train HERO or a graph baseline (imitation, then RL)")
    p.add_argument("--config", required=True, help="PolicyTrainConfig YAML (configs/hero-*.yaml)")
    p.add_argument("--out", default=None, help="run directory (default runs/hero/<config name>)")
    p.add_argument(
        "--seed", type=nonnegative_int, default=None, help="override PolicyTrainConfig.seed"
    )
    p.add_argument("--resume", action="store_true", help="continue from OUT/resume")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--device", choices=["auto", "cpu", "cuda"], default=None,
                   help="override PolicyTrainConfig.device")  # fmt: skip
    p.set_defaults(func=run_train)

    s = subparsers.add_parser(
        "sweep", help="every (config, seed) training run, resumable, serially / processes / Ray"
    )
    s.add_argument("--config", nargs="+", required=True, help="PolicyTrainConfig YAMLs")
    s.add_argument("--seeds", nargs="+", type=nonnegative_int, default=[0, 1, 2])
    s.add_argument("--out", default=None,
                   help="runs root: OUT/<config name>-s<seed> (default runs/hero)")  # fmt: skip
    s.add_argument("--backend", choices=["serial", "process", "ray"], default="serial")
    s.add_argument("--workers", type=positive_int, default=1,
                   help="runs at once (processes, or the local Ray instance's CPUs)")  # fmt: skip
    s.add_argument("--ray-address", default=None, help="ray: join this cluster")
    s.add_argument("--retries", type=nonnegative_int, default=3,
                   help="reruns (resumed) of a run whose worker died")  # fmt: skip
    s.add_argument("--gpus", type=float, default=0.0, help="ray: GPUs per run")
    s.add_argument("--device", choices=["auto", "cpu", "cuda"], default=None,
                   help="override every config's device")  # fmt: skip
    s.add_argument("--status", action="store_true", help="print the progress view and exit")
    s.add_argument("--choose", action="store_true",
                   help="after training: choose each config's seed for the shipped slot on "
                        "validation episodes (OUT/<config name>-choice.json)")  # fmt: skip
    s.add_argument("--choose-episodes", type=positive_int, default=CHOICE_EPISODES,
                   help="validation episodes per seed for --choose")  # fmt: skip
    s.add_argument("--ship", action="store_true",
                   help="with --choose: copy each chosen best.pt into the package's weights "
                        "(<config name>.pt, recorded in weights/shipped.json)")  # fmt: skip
    s.set_defaults(func=run_sweep)


@command
def run_train(args: argparse.Namespace) -> int:
    """Train; print the last validation summary as JSON (an input error: one line, status 2)."""
    from heronav.train.config import RUNS_DIR, run_config, run_dir
    from heronav.train.trainer import Trainer

    cfg = run_config(args.config, seed=args.seed, device=args.device)
    out = Path(args.out) if args.out else run_dir(RUNS_DIR, args.config, cfg.seed)
    summary = Trainer(cfg, out).run(resume=args.resume, progress=not args.no_progress)
    if summary is not None:
        keys = ("sr", "cp", "co", "timeout", "ar", "episodes")
        print(json.dumps({k: summary[k] for k in keys}))
    print(f"run directory: {out} (best.pt, checkpoints/, last.pt, log.csv, tb/)")
    return 0


@command
def run_sweep(args: argparse.Namespace) -> int:
    """Run (or continue) a sweep, or print its progress view (``--status``)."""
    from heronav.train.config import RUNS_DIR
    from heronav.train.sweep import format_status, plan, status, sweep

    if args.ship and not args.choose:
        raise SystemExit("--ship: only with --choose (the seed to ship is the choice's)")
    runs = plan(args.config, args.seeds, args.out or RUNS_DIR, device=args.device)
    if args.status:
        print(format_status(status(runs)))
        return 0
    sweep(runs, backend=args.backend, workers=args.workers, ray_address=args.ray_address,
          retries=args.retries, gpus=args.gpus)  # fmt: skip
    if args.choose:
        from heronav.train.choice import choose, ship

        for config in args.config:
            picked = choose(config, args.seeds, args.out or RUNS_DIR, backend=args.backend,
                            workers=args.workers, ray_address=args.ray_address,
                            episodes=args.choose_episodes)  # fmt: skip
            if args.ship:
                print(f"shipped {ship(picked)}")
    return 0
