"""``heronav layouts list``, ``heronav layouts show`` and ``heronav layouts build-cache``."""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from heronav.common.errors import command, nonnegative_int, positive_float, positive_int, user_input


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``layouts`` command with its ``list``, ``show`` and ``build-cache`` subcommands."""
    p = subparsers.add_parser("layouts", help="list and draw the shipped layouts")
    sub = p.add_subparsers(dest="layouts_command", metavar="ACTION")
    p.set_defaults(func=lambda args: (p.print_help(), 0)[1])

    ls = sub.add_parser("list", help="name, source, free area, objects, split of every layout")
    ls.add_argument("--source", choices=("procthor", "r2v"), help="only this source")
    ls.add_argument("--split", choices=("train", "val", "test"), help="only this split")
    ls.set_defaults(func=_list)

    show = sub.add_parser("show", help="draw a layout with polygons, attractors and paths")
    which = show.add_mutually_exclusive_group(required=True)
    which.add_argument("name", nargs="?", help="a shipped layout name")
    which.add_argument("--r2v", metavar="FILE", help="an R2V annotation file")
    which.add_argument("--semantic", metavar="FILE", help="a .npy semantic map")
    show.add_argument(
        "--resolution", type=positive_float, default=0.05, help="--semantic cell side [m]"
    )
    show.add_argument("--px-per-m", type=positive_float, default=None, help="--r2v image scale")
    show.add_argument(
        "--paths", type=nonnegative_int, default=6, help="number of sample geodesic paths"
    )
    show.add_argument("--seed", type=int, default=0, help="seed of the sample paths")
    show.add_argument("--out", required=True, metavar="FILE.png", help="output PNG")
    show.set_defaults(func=_show)

    build = sub.add_parser(
        "build-cache",
        help="build the layout cache ahead (what the first resets would otherwise build)",
    )
    build.add_argument("--source", choices=("procthor", "r2v"), help="only this source")
    build.add_argument("--split", choices=("train", "val", "test"), help="only this split")
    build.add_argument(
        "--workers", type=positive_int, default=1, help="processes building in parallel (default 1)"
    )
    build.set_defaults(func=_build_cache)


@command
def _list(args: argparse.Namespace) -> int:
    from heronav.layouts.registry import catalog, layout_names, split_of

    cat = catalog()
    print(f"{'name':42s} {'source':8s} {'area_m2':>8s} {'objects':>7s} split")
    for name in layout_names(args.source):
        split = split_of(name)
        if args.split and split != args.split:
            continue
        c = cat[name]
        print(f"{name:42s} {c['source']:8s} {c['area_m2']:8.1f} {c['objects']:7d} {split}")
    return 0


@command
def _show(args: argparse.Namespace) -> int:
    from heronav.layouts.attractors import attractors
    from heronav.layouts.r2v import load_r2v_file
    from heronav.layouts.registry import load_layout
    from heronav.layouts.render import render_layout
    from heronav.layouts.routing import geodesic_path
    from heronav.layouts.sampling import sample_start_goal
    from heronav.layouts.semantic_maps import load_semantic_map

    with user_input():  # the loaders' ValueErrors name the file or the layout
        if args.r2v:
            lay = load_r2v_file(args.r2v, px_per_m=args.px_per_m)
        elif args.semantic:
            lay = load_semantic_map(args.semantic, args.resolution)
        else:
            lay = load_layout(args.name)
    rng = np.random.default_rng(args.seed)
    paths = []
    for _ in range(args.paths):
        try:
            s, g, _ = sample_start_goal(lay, rng, 0.3, 2.0)
        except ValueError:
            break
        paths.append(geodesic_path(lay, s, g))
    out = render_layout(lay, args.out, attractor_xy=attractors(lay).positions, paths=paths)
    print(out)
    return 0


def _warm(name: str) -> tuple[str, bool, float]:
    """Bring layout ``name`` and its ORCA obstacles into the disk cache, as the env loads
    them (a ``Simulator`` of the default config over this layout); returns ``(name, built,
    seconds)``. The simulator is the layer above: imported here, in the command."""
    from heronav.layouts import cache
    from heronav.layouts.registry import source_files
    from heronav.sim import EnvConfig, Simulator

    t0 = time.perf_counter()
    built = not cache.on_disk(name, source_files(name))
    cfg = EnvConfig().replace(scenario={"split": "", "max_layouts": 0, "layouts": (name,)})
    Simulator(cfg, 1).layout(0)
    return name, built, time.perf_counter() - t0


@command
def _build_cache(args: argparse.Namespace) -> int:
    from heronav.layouts.cache import cache_dir
    from heronav.layouts.registry import layout_names, splits

    names = layout_names(args.source)
    if args.split:
        names = [n for n in names if n in set(splits()[args.split])]
    workers = max(1, min(int(args.workers), len(names) or 1, os.cpu_count() or 1))
    print(f"layout cache: {cache_dir()}, {len(names)} layouts, {workers} worker(s)", flush=True)
    t0 = time.perf_counter()
    if workers == 1:
        results = map(_warm, names)
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        ctx = multiprocessing.get_context("spawn")
        pool = ProcessPoolExecutor(workers, mp_context=ctx)
        results = pool.map(_warm, names)
    n_built = 0
    for i, (_, built, _) in enumerate(results, 1):
        n_built += built
        if i % 25 == 0 or i == len(names):
            print(f"{i:4d} / {len(names)} ({time.perf_counter() - t0:.1f} s)", flush=True)
    if workers > 1:
        pool.shutdown()
    dt = time.perf_counter() - t0
    print(f"built {n_built}, already cached {len(names) - n_built}, in {dt:.1f} s")
    return 0
