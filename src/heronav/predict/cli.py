"""``heronav predict train|eval``: train and score the STGCN trajectory predictor.

Imports of torch and of the predictor happen inside the handlers, so that building the
``heronav`` parser stays light.
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path
from typing import TYPE_CHECKING

from heronav.common.errors import UserInputError, command, nonnegative_int, positive_int, user_input

if TYPE_CHECKING:
    from heronav.predict.config import PredictorTrainConfig
    from heronav.predict.datasets import DatasetSource
    from heronav.predict.windows import TrajectoryWindows

DEFAULT_RUNS = "runs/predict"


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``predict`` parser with its ``train`` and ``eval`` subcommands."""
    p = subparsers.add_parser("predict", help="STGCN pedestrian trajectory predictor")
    sub = p.add_subparsers(dest="predict_command", metavar="ACTION")
    p.set_defaults(func=lambda args: (p.print_help(), 0)[1])

    t = sub.add_parser("train", help="train leave-one-out models (resumes from checkpoints)")
    t.add_argument("--dataset", default="eth_ucy", help="trajectory source: eth_ucy or sim")
    t.add_argument(
        "--test-scene",
        default="all",
        help="eth_ucy: held-out scene or 'all' (one run each); sim: crowd, layouts or 'all' "
        "(one run on both)",
    )
    t.add_argument(
        "--epochs", type=positive_int, default=None, help="override PredictorTrainConfig.epochs"
    )
    t.add_argument(
        "--seed", type=nonnegative_int, default=None, help="override PredictorTrainConfig.seed"
    )
    t.add_argument("--config", default=None, help="YAML file of PredictorTrainConfig fields")
    t.add_argument("--out", default=DEFAULT_RUNS, help="runs root; a run is OUT/DATASET/SCENE")
    t.add_argument(
        "--ship", action="store_true", help="copy each run's best.pt into the package weights"
    )
    t.add_argument("--no-progress", action="store_true", help="no progress bars")
    t.set_defaults(func=_train)

    e = sub.add_parser("eval", help="ADE/FDE per scene: best-of-K, most likely, const. velocity")
    e.add_argument("--dataset", default="eth_ucy", help="eth_ucy or sim")
    e.add_argument(
        "--test-scene", default="all", help="eth_ucy: eth ... zara2; sim: crowd, layouts; or all"
    )
    e.add_argument("--samples", type=positive_int, default=20, help="K of best-of-K")
    e.add_argument("--seed", type=int, default=0, help="sampling seed")
    e.add_argument(
        "--weights",
        default=None,
        help="a .pt file, or a folder with SCENE/best.pt or DATASET_SCENE.pt files (sim: all/"
        "best.pt or sim.pt); the shipped weights by default. A model trained at another step "
        "than the data is scored on the test windows resampled to its step",
    )
    e.add_argument("--shared-noise", action="store_true", help="one noise draw per trajectory")
    e.add_argument("--json", action="store_true", help="print one JSON object")
    e.set_defaults(func=_eval)


@command
def _train(args: argparse.Namespace) -> int:
    from heronav.predict.config import PredictorTrainConfig
    from heronav.predict.datasets import get_source, training_runs
    from heronav.predict.predictor import weights_dir
    from heronav.predict.train import train

    with user_input():  # unknown dataset or scene
        source = get_source(args.dataset)
        scenes = training_runs(source, args.test_scene)
    cfg = PredictorTrainConfig.from_yaml(args.config) if args.config else PredictorTrainConfig()
    overrides = {"epochs": args.epochs, "seed": args.seed}
    cfg = cfg.replace(**{k: v for k, v in overrides.items() if v is not None})
    m = cfg.model
    for scene in scenes:
        run = Path(args.out) / source.name / scene
        _check_run_config(run, cfg)
        tr = source.load(scene, "train", obs_len=m.obs_len, pred_len=m.pred_len)
        va = source.load(scene, "val", obs_len=m.obs_len, pred_len=m.pred_len)
        print(f"{source.name}/{scene}: {len(tr)} train windows, {len(va)} val windows -> {run}")
        train(
            tr,
            va,
            cfg,
            run,
            progress=not args.no_progress,
            meta={"dataset": source.name, "test_scene": scene, "dt_s": source.dt_s},
        )
        if args.ship:
            one = source.one_model and scene == "all"
            dst = weights_dir() / (f"{source.name}.pt" if one else f"{source.name}_{scene}.pt")
            shutil.copyfile(run / "best.pt", dst)
            print(f"shipped {run / 'best.pt'} -> {dst}")
    return 0


def _check_run_config(run: Path, cfg: PredictorTrainConfig) -> None:
    """A run folder that holds another config is the user's mistake (as ``train`` finds, but
    before any data is loaded)."""
    from heronav.predict.config import PredictorTrainConfig

    path = run / "config.yaml"
    if path.is_file() and PredictorTrainConfig.from_yaml(path) != cfg:
        raise UserInputError(
            f"{path}: the run folder holds a different config; use a new --out folder"
        )


def _weights_for(args: argparse.Namespace, source: DatasetSource, scene: str) -> Path:
    from heronav.predict.predictor import weights_path

    dataset, one = source.name, source.one_model
    if args.weights is None:
        with user_input():  # shipped weights missing
            return weights_path(dataset if one else scene, dataset)
    root = Path(args.weights)
    if root.suffix == ".pt":
        if not root.is_file():
            raise UserInputError(f"--weights {root}: no such file")
        return root
    cands = [root / scene / "best.pt", root / f"{dataset}_{scene}.pt"]
    if one:
        cands = [root / "all" / "best.pt", root / f"{dataset}.pt", *cands]
    for cand in cands:
        if cand.exists():
            return cand
    raise UserInputError(
        f"--weights {root}: no weights for {dataset}/{scene} (expected one of "
        f"{[str(c) for c in cands]})"
    )


def _test_windows(
    source: DatasetSource, scene: str, obs_len: int, pred_len: int, dt_s: float, quiet: bool
) -> TrajectoryWindows:
    """Test windows of ``scene`` at the model's step ``dt_s`` (resampled if the data's differs).

    The simulator's tracks are regenerated at ``dt_s``; other sources' windows are resampled,
    which works when the model's step is the shorter (their windows then span long enough).
    """
    from heronav.predict import sim_dataset
    from heronav.predict.windows import resample_windows

    if abs(dt_s - source.dt_s) < 1e-9:
        return source.load(scene, "test", obs_len=obs_len, pred_len=pred_len)
    if not quiet:
        print(f"note: {source.name}/{scene} resampled from {source.dt_s} s to the model's {dt_s} s")
    if source.name == "sim":
        cfg = sim_dataset.SimDataConfig(dt_s=dt_s)
        return sim_dataset.load_split(scene, "test", obs_len=obs_len, pred_len=pred_len, config=cfg)
    seq = obs_len + pred_len
    full = source.load(scene, "test", obs_len=1, pred_len=seq - 1)
    return resample_windows(full, source.dt_s, dt_s, obs_len, pred_len)


@command
def _eval(args: argparse.Namespace) -> int:
    from heronav.predict.datasets import get_source, resolve_scenes
    from heronav.predict.evaluate import evaluate
    from heronav.predict.train import load_meta, load_weights

    with user_input():  # unknown dataset or scene
        source = get_source(args.dataset)
        scenes = resolve_scenes(source, args.test_scene)
    results = {}
    for scene in scenes:
        path = _weights_for(args, source, scene)
        model = load_weights(path)
        dt_s = float(load_meta(path).get("dt_s", source.dt_s))
        c = model.config
        with user_input():  # test windows the model's step cannot be resampled to
            test = _test_windows(source, scene, c.obs_len, c.pred_len, dt_s, args.json)
        results[scene] = evaluate(
            model,
            test,
            num_samples=args.samples,
            seed=args.seed,
            shared_noise=args.shared_noise,
        ).to_dict()
    keys = ("ade", "fde", "ade_ml", "fde_ml", "ade_cv", "fde_cv")
    avg = {k: sum(r[k] for r in results.values()) / len(results) for k in keys}
    if args.json:
        print(json.dumps({**avg, "samples": args.samples, "scenes": results}))
        return 0
    k = args.samples
    print(f"{source.name}, best-of-{k} (min ADE / min FDE per pedestrian), metres")
    head = f"{'scene':8} {'windows':>7} {'peds':>6}  {'best-of-' + str(k):>12}  "
    print(head + f"{'most likely':>12}  {'const. vel.':>12}")
    for scene, r in results.items():
        print(
            f"{scene:8} {r['windows']:7d} {r['pedestrians']:6d}  "
            f"{r['ade']:5.2f} / {r['fde']:4.2f}  {r['ade_ml']:5.2f} / {r['fde_ml']:4.2f}  "
            f"{r['ade_cv']:5.2f} / {r['fde_cv']:4.2f}"
        )
    print(
        f"{'average':8} {'':7} {'':6}  {avg['ade']:5.2f} / {avg['fde']:4.2f}  "
        f"{avg['ade_ml']:5.2f} / {avg['fde_ml']:4.2f}  {avg['ade_cv']:5.2f} / {avg['fde_cv']:4.2f}"
    )
    return 0
