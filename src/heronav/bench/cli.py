"""``heronav eval`` and ``heronav render`` (registered by ``heronav.cli``)."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from heronav.common.errors import nonnegative_int, positive_int
from heronav.policies.orca_star import PLANNER_HORIZON_OBST_S
from heronav.sim import EnvConfig, crowd_preset, dataset_preset
from heronav.train.choice import CHOICE_EPISODES


def _config(args: argparse.Namespace) -> EnvConfig:
    layouts_dir = getattr(args, "layouts", None)
    if layouts_dir is not None and args.scenario in ("crowd", "dataset"):
        raise SystemExit(
            f"--layouts: runs crowd+env in the folder's layouts; drop --scenario {args.scenario}"
        )
    if layouts_dir is not None and args.split:
        raise SystemExit("--layouts: the folder's layouts replace the split; drop --split")
    if getattr(args, "config", None):
        cfg = EnvConfig.from_yaml(args.config)
        if layouts_dir is not None and cfg.scenario.kind == "crowd":
            raise SystemExit(f"--layouts: {args.config} is a 'crowd' config (no layouts)")
    elif layouts_dir is not None:
        cfg = EnvConfig()
    elif args.scenario == "crowd+env":
        cfg = EnvConfig().replace(scenario={"split": _split(args)})
    elif args.scenario == "dataset":
        cfg = dataset_preset(args.scene or "all", _split(args))
    else:
        cfg = crowd_preset(5, args.crowd_rule)
    if layouts_dir is not None:
        from heronav.layouts import load_layout, user_layout_names

        try:  # every file is read now (and cached), so a bad one stops the run before it starts
            names = user_layout_names(layouts_dir)
            for name in names:
                load_layout(name)
        except ValueError as err:
            raise SystemExit(f"--layouts: {err}") from None
        cfg = cfg.replace(scenario={"kind": "crowd+env", "split": "", "layouts": names})
    if args.humans is not None:
        cfg = cfg.replace(
            scenario={
                "n_humans": args.humans,
                "max_humans": max(args.humans, cfg.scenario.max_humans),
            }
        )
    if getattr(args, "humans_per_m2", None) is not None:
        cfg = cfg.replace(scenario={"humans_per_m2": args.humans_per_m2})
    if getattr(args, "max_steps", None):
        cfg = cfg.replace(max_steps=args.max_steps)
    if args.scene is not None:
        if cfg.scenario.kind != "dataset":
            raise SystemExit("--scene: only with --scenario dataset (or a 'dataset' --config)")
        cfg = cfg.replace(scenario={"scene": args.scene})
    return cfg.replace(action="continuous")


def _split(args: argparse.Namespace) -> str:
    """The layouts' split: ``--split``, else those of the episode seeds (validation seeds in
    validation layouts, so that choosing a checkpoint never sees the test layouts)."""
    if args.split:
        return args.split
    return "val" if getattr(args, "seeds", "test") == "val" else "test"


def _add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--policy", choices=["orca", "planner", "hero", "rgl", "sg-d3qn", "ir-re3"],
                   default="orca")  # fmt: skip
    p.add_argument("--checkpoint", default=None,
                   help="a learned policy's checkpoint (default: the shipped model)")  # fmt: skip
    p.add_argument("--variant", choices=["l", "g"], default="l",
                   help="learned, no --checkpoint: the shipped -l or -g model")  # fmt: skip
    p.add_argument("--scenario", choices=["crowd", "crowd+env", "dataset"], default=None,
                   help="open space (crowd, the default), layouts (crowd+env) or the ETH/UCY "
                        "recordings replayed (dataset)")  # fmt: skip
    p.add_argument("--scene", choices=["eth", "hotel", "univ", "zara1", "zara2", "all"],
                   default=None,
                   help="dataset: the scene (default all: episode k in scene k mod 5)")  # fmt: skip
    p.add_argument("--crowd-rule", choices=["circle_crossing", "square_crossing"],
                   default="circle_crossing")  # fmt: skip
    p.add_argument("--split", choices=["train", "val", "test"], default=None,
                   help="crowd+env: layouts of this split; dataset: this part of each scene's "
                        "leave-one-scene-out split (default: val with --seeds val, else "
                        "test)")  # fmt: skip
    p.add_argument("--layouts", default=None, metavar="DIR",
                   help="crowd+env in the user's layouts of DIR instead of a split: R2V plans "
                        "(.txt), ProcTHOR houses (.json), semantic maps (.npy with a <stem>.yaml "
                        "holding resolution_m); see docs/layouts.md")  # fmt: skip
    p.add_argument("--humans", type=nonnegative_int, default=None,
                   help="crowd size (crowd+env: capped by --humans-per-m2)")  # fmt: skip
    p.add_argument("--humans-per-m2", type=float, default=None,
                   help="crowd+env: crowd cap per m² of free floor (default 0.2; 0: exactly "
                        "--humans)")  # fmt: skip
    p.add_argument("--max-steps", type=positive_int, default=None, help="truncation (default 50)")
    p.add_argument(
        "--responsibility",
        type=float,
        default=1.0,
        help="the robot's ORCA share (1: ORCA*, 0.5: CrowdNav's ORCA robot)",
    )
    p.add_argument(
        "--time-horizon-obst",
        type=float,
        default=None,
        help="orca/planner: the robot's obstacle horizon in s (default: the pedestrians' for "
        f"orca, as CrowdNav's robot; {PLANNER_HORIZON_OBST_S:g} for planner)",
    )
    p.add_argument("--config", default=None, help="an EnvConfig YAML (overrides --scenario)")
    p.add_argument(
        "--true-futures",
        action="store_true",
        help="hero, diagnostic: the pedestrians' true next positions instead of the STGCN's "
        "predictions (a reference; the robot cannot see them)",
    )
    p.add_argument(
        "--search-depth",
        type=positive_int,
        default=1,
        help="hero: decide by a search this many steps deep (HERO+ from 2; 1: the paper's "
        "one-step lookahead)",
    )
    p.add_argument(
        "--search-width",
        type=positive_int,
        default=4,
        help="hero, --search-depth 2 or more: actions expanded at the first level (halved per "
        "level below)",
    )


def register(subparsers: Any) -> None:
    """Add ``eval`` and ``render`` to the ``heronav`` command line."""
    p = subparsers.add_parser("eval", help="evaluate a classical policy on the test seeds")
    _add_common(p)
    p.add_argument("--episodes", type=positive_int, default=500)
    p.add_argument("--seed", type=nonnegative_int, default=0, help="first episode index")
    p.add_argument("--seeds", choices=["test", "val"], default="test",
                   help="episode seed list: the test seeds, or the validation seeds (choosing "
                        "among checkpoints without looking at the test seeds)")  # fmt: skip
    p.add_argument("--envs", type=positive_int, default=16, help="sub-envs stepped together")
    _add_runner(p)
    p.add_argument("--out", default=None, help="directory for episodes.csv, config.yaml, summary")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run_eval)

    r = subparsers.add_parser("render", help="record one episode as GIF/MP4 and a figure")
    _add_common(r)
    r.add_argument("--seed", type=nonnegative_int, default=0,
                   help="test episode index: the episode of that index in `heronav eval`'s "
                        "table (its seed and, in layouts, its layout)")  # fmt: skip
    r.add_argument("--out", default="episode.gif", help=".gif or .mp4; a .png figure beside it")
    r.add_argument("--fps", type=positive_int, default=4)
    r.set_defaults(func=run_render)

    b = subparsers.add_parser("bench", help="the benchmark: protocol v2 tables")
    bsub = b.add_subparsers(dest="bench_command", metavar="BENCH_COMMAND")
    t = bsub.add_parser("tables", help="regenerate Tables 1-3 from checkpoints (protocol v2)")
    t.add_argument("--table", choices=["1", "2", "3", "all"], default="all")
    t.add_argument("--episodes", type=positive_int, default=None,
                   help="test episodes per cell (default: the protocol's 1,000)")  # fmt: skip
    _add_runner(t)
    t.add_argument("--out", default="results", help="folder for tables.md, cells.csv, ...")
    t.add_argument("--force", action="store_true", help="recompute cached cells")
    t.add_argument("--methods", nargs="+", default=None,
                   help="only these methods (e.g. ORCA* HERO-k ceiling; default: all)")  # fmt: skip
    t.add_argument("--runs", default=None,
                   help="training runs: <config>-s<seed>/best.pt (default runs/hero)")  # fmt: skip
    t.add_argument("--choose-episodes", type=nonnegative_int, default=CHOICE_EPISODES,
                   help="validation episodes per seed that choose each learned method's "
                        "shipped-slot seed among the runs (0: no new choice)")  # fmt: skip
    t.set_defaults(func=run_tables)
    f = bsub.add_parser(
        "failures", help="a method's failed episodes by cause, against the clairvoyant robot"
    )
    f.add_argument("--table", choices=["1", "2", "3", "all"], default="all")
    f.add_argument("--episodes", type=positive_int, default=None,
                   help="test episodes per cell (default: the protocol's 1,000)")  # fmt: skip
    _add_runner(f)
    f.add_argument("--methods", nargs="+", required=True,
                   help="methods to split (the ceiling is added), e.g. HERO-k ORCA*")  # fmt: skip
    f.add_argument("--runs", default=None,
                   help="training runs: <config>-s<seed>/best.pt (default runs/hero)")  # fmt: skip
    f.add_argument("--out", default="results", help="folder for failures.md, failures.csv")
    f.set_defaults(func=run_failures)
    b.set_defaults(func=lambda args: b.print_help() or 0)

    d = subparsers.add_parser("demo", help="shipped models and baselines on the crowd test seeds")
    d.add_argument("--episodes", type=positive_int, default=100)
    d.add_argument("--env-episodes", type=positive_int, default=16,
                   help="episodes in the furnished test homes (crowd+env)")  # fmt: skip
    d.add_argument("--out", default="demo", help="directory for the recorded HERO episode")
    d.set_defaults(func=run_demo)


def _add_runner(p: argparse.ArgumentParser) -> None:
    from heronav.bench.runners import BACKENDS, CHUNK_EPISODES

    p.add_argument("--backend", choices=list(BACKENDS), default="serial",
                   help="serial, a process pool, or Ray tasks over episode chunks")  # fmt: skip
    p.add_argument("--workers", type=positive_int, default=1, help="processes / local Ray CPUs")
    p.add_argument("--ray-address", default=None,
                   help="ray: join this cluster (default: start Ray on this machine)")  # fmt: skip
    p.add_argument("--chunk", type=positive_int, default=CHUNK_EPISODES,
                   help="episodes per chunk (the unit of work of every backend)")  # fmt: skip


def run_tables(args: argparse.Namespace) -> int:
    """``heronav bench tables``: compute (or read from the cache) and write the tables."""
    from heronav.bench import tables
    from heronav.bench.protocol import EPISODES

    which = [1, 2, 3] if args.table == "all" else [int(args.table)]
    episodes = EPISODES if args.episodes is None else int(args.episodes)
    results = tables.compute(
        which,
        episodes=episodes,
        backend=args.backend,
        workers=args.workers,
        chunk=args.chunk,
        force=args.force,
        ray_address=args.ray_address,
        runs_dir=args.runs,
        choose_episodes=args.choose_episodes,
        only=args.methods,
    )
    arguments = {"table": args.table, "episodes": episodes, "backend": args.backend,
                 "workers": args.workers, "chunk": args.chunk, "methods": args.methods}  # fmt: skip
    for path in tables.write(results, Path(args.out), arguments):
        print(f"wrote {path}")
    cached = sum(r.source == "cache" for r in results)
    computed = sum(r.source == "computed" for r in results)
    print(f"runs: {computed} computed, {cached} from the cache")
    return 0


def run_failures(args: argparse.Namespace) -> int:
    """``heronav bench failures``: the tables' rows of the methods and the ceiling (from the
    cache or computed), each failure's cause and the ceiling's outcome in the same episode."""
    from heronav.bench import failures, tables
    from heronav.bench.protocol import EPISODES

    which = [1, 2, 3] if args.table == "all" else [int(args.table)]
    results = tables.compute(
        which,
        episodes=EPISODES if args.episodes is None else int(args.episodes),
        backend=args.backend,
        workers=args.workers,
        chunk=args.chunk,
        ray_address=args.ray_address,
        runs_dir=args.runs,
        only=[*args.methods, "ceiling"],
    )
    records = failures.breakdown(results)
    print(failures.markdown(records), end="")
    for path in failures.write(records, Path(args.out)):
        print(f"wrote {path}")
    return 0


def _method(args: argparse.Namespace, cfg: EnvConfig):
    """The method of ``--policy`` as a :class:`heronav.bench.runners.MethodSpec`."""
    from heronav.bench.runners import MethodSpec

    if args.policy == "hero":
        from heronav.policies.lookahead import shipped_checkpoint

        path = args.checkpoint or shipped_checkpoint(cfg.scenario.kind, args.variant)
        opts = (("true_futures", True),) if args.true_futures else ()
        if args.search_depth > 1:
            opts += (("search_depth", args.search_depth), ("search_width", args.search_width))
        return MethodSpec("hero", checkpoint=str(path), options=opts)
    if args.search_depth > 1:
        raise SystemExit("--search-depth: only for --policy hero")
    if args.policy in ("rgl", "sg-d3qn", "ir-re3"):
        if args.true_futures:
            raise SystemExit("--true-futures: only for --policy hero")
        from heronav.policies.graph_checkpoint import shipped_graph_checkpoint

        path = args.checkpoint or shipped_graph_checkpoint(
            args.policy, cfg.scenario.kind, args.variant
        )
        return MethodSpec(args.policy, checkpoint=str(path))
    if args.true_futures:
        raise SystemExit("--true-futures: only for --policy hero")
    opts = [("responsibility", args.responsibility)]
    if args.time_horizon_obst is not None:
        opts.append(("time_horizon_obst", args.time_horizon_obst))
    return MethodSpec(args.policy, options=tuple(opts))


def _policy(args: argparse.Namespace, cfg: EnvConfig):
    """The policy and the env config to run it in (a HERO model keeps its observation)."""
    return _method(args, cfg).build(cfg)


def run_eval(args: argparse.Namespace) -> int:
    """Evaluate; print the table (or JSON); write rows and the resolved config to ``--out``."""
    from heronav.bench.runners import run_episodes
    from heronav.evaluation import format_table, summarize, write_rows

    cfg = _config(args)
    method = _method(args, cfg)
    # the env config of the run (a HERO model's observation); a bad checkpoint fails here
    run_cfg = method.build(cfg)[1] if method.checkpoint is not None else cfg
    bar = None
    if not args.json:
        from tqdm import tqdm

        bar = tqdm(total=args.episodes, desc=f"eval {args.policy}", unit="ep")
    try:
        rows = run_episodes(
            method,
            cfg,
            args.seeds,
            args.seed,
            args.episodes,
            backend=args.backend,
            workers=args.workers,
            chunk=args.chunk,
            n_env=args.envs,
            ray_address=args.ray_address,
            on_chunk=None if bar is None else bar.update,
        )
    finally:
        if bar is not None:
            bar.close()
    cfg = run_cfg
    s = summarize(rows)
    if args.out:
        out = Path(args.out)
        write_rows(rows, out / "episodes.csv")
        cfg.to_yaml(out / "config.yaml")
        (out / "summary.json").write_text(json.dumps(_clean(s), indent=1))
    if args.json:
        keys = ("sr", "co", "cp", "timeout", "as", "ar", "episodes", "sr_low", "sr_high")
        print(json.dumps({k: _clean(s[k]) for k in keys}))
    else:
        name = args.policy
        if name == "hero" and args.search_depth > 1:
            name = f"hero+ (search depth {args.search_depth}, width {args.search_width})"
        print(format_table(s, f"{name} / {cfg.scenario.kind} / {cfg.scenario.n_humans} humans"))
    return 0


def _clean(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def run_render(args: argparse.Namespace) -> int:
    """Record one test episode of the policy: the animation and a Fig. 1 style figure."""
    from heronav.evaluation.seeds import episode_seeds

    if args.true_futures:
        raise SystemExit("--true-futures: heronav eval only")
    pol, cfg = _policy(args, _config(args))
    seed = episode_seeds("test", 1, args.seed)[0]
    print(_render(pol, cfg, seed, args.out, args.fps, args.policy, episode=args.seed))
    return 0


def _render(
    pol: Any,
    cfg: EnvConfig,
    seed: int,
    out: str | Path,
    fps: int,
    name: str,
    *,
    episode: int = 0,
) -> str:
    """Record the episode of ``seed``; in layouts on the layout that
    :func:`heronav.evaluation.evaluate` gives episode ``episode`` of a run."""
    from heronav.envs import HeroNavEnv
    from heronav.envs.render import record, run_episode, trajectory_figure
    from heronav.evaluation.runner import episode_layout
    from heronav.sim import OUTCOMES

    env = HeroNavEnv(cfg, render_mode="rgb_array")
    layout = episode_layout(episode, len(env.sim.layout_names))
    options = None if layout is None else {"layout": layout}
    states, infos = run_episode(
        env,
        lambda env, obs: pol.actions(env.sim, env.state)[0].astype(np.float32),
        seed=seed,
        options=options,
    )
    path = record(env.sim, states, infos, out, fps=fps)
    outcome = OUTCOMES[int(infos[-1]["outcome"])]
    fig = trajectory_figure(
        env.sim, states, path.with_suffix(".png"), title=f"{name}, seed {seed}: {outcome}"
    )
    return f"wrote {path} and {fig} ({len(states) - 1} steps, {outcome})"


def run_demo(args: argparse.Namespace) -> int:
    """The main job on the shipped defaults: ORCA*, the geodesic planner and the shipped HERO
    model on CrowdNav's crowd test episodes, one table each, and a recorded HERO episode; then
    the planner and the shipped crowd+env HERO model in the furnished test homes (the protocol's
    headline density), their tables, and a recorded episode with its layout figure."""
    from heronav.evaluation import evaluate, format_table, summarize
    from heronav.evaluation.seeds import episode_seeds
    from heronav.policies import make_policy
    from heronav.policies.lookahead import HeroPolicy, load_checkpoint, shipped_checkpoint

    cfg = crowd_preset(5).replace(action="continuous")
    seeds = episode_seeds("test", args.episodes)
    model, trained, _ = load_checkpoint(shipped_checkpoint("crowd", "l"))
    hero = HeroPolicy(model, cfg.replace(reward=trained.reward))
    out = Path(args.out)
    for name, pol in (
        ("ORCA*", make_policy("orca")),
        ("planner", make_policy("planner")),
        ("HERO-l", hero),
    ):
        rows = evaluate(pol, cfg, seeds, n_env=16, progress=True)
        print(format_table(summarize(rows), f"{name} / crowd / 5 humans / test seeds"))
    print(_render(hero, cfg, seeds[0], out / "hero-crowd.gif", 4, "HERO-l"))
    from heronav.bench.protocol import HEADLINE_DENSITY, Cell, cell_config
    from heronav.bench.runners import MethodSpec

    env_cfg = cell_config(Cell("crowd+env", HEADLINE_DENSITY)).replace(action="continuous")
    env_seeds = episode_seeds("test", args.env_episodes)
    spec = MethodSpec("hero", checkpoint=str(shipped_checkpoint("crowd+env", "l")))
    hero_env, run_cfg = spec.build(env_cfg)
    where = f"crowd+env / {HEADLINE_DENSITY} per m2 / test homes"
    for name, pol, c in (("planner", make_policy("planner"), env_cfg),
                         (hero_env.display_name, hero_env, run_cfg)):  # fmt: skip
        rows = evaluate(pol, c, env_seeds, n_env=16, progress=True)
        print(format_table(summarize(rows), f"{name} / {where}"))
    k = min(4, len(env_seeds) - 1)  # the README's episode
    print(_render(hero_env, run_cfg, env_seeds[k], out / "hero-env.gif", 4,
                  hero_env.display_name, episode=k))  # fmt: skip
    return 0
