"""``heronav train``: imitation + RL training of HERO or a graph baseline (``heronav.cli``).

Torch and the trainer are imported inside the handler so that building the parser stays light.
"""

from __future__ import annotations

import argparse
import errno
import json
from pathlib import Path

from heronav.common.errors import command, nonnegative_int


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
    p.set_defaults(func=run_train)


@command
def run_train(args: argparse.Namespace) -> int:
    """Train; print the last validation summary as JSON (an input error: one line, status 2)."""
    from heronav.train.config import PolicyTrainConfig
    from heronav.train.trainer import Trainer

    path = Path(args.config)
    if not path.is_file():
        raise FileNotFoundError(
            errno.ENOENT, "no such file (--config: a PolicyTrainConfig YAML)", str(path)
        )
    cfg = PolicyTrainConfig.from_yaml(path)
    if args.seed is not None:
        cfg = cfg.replace(seed=args.seed)
    out = Path(args.out) if args.out else Path("runs/hero") / f"{path.stem}-s{cfg.seed}"
    summary = Trainer(cfg, out).run(resume=args.resume, progress=not args.no_progress)
    if summary is not None:
        keys = ("sr", "cp", "co", "timeout", "ar", "episodes")
        print(json.dumps({k: summary[k] for k in keys}))
    print(f"run directory: {out} (best.pt, checkpoints/, last.pt, log.csv, tb/)")
    return 0
