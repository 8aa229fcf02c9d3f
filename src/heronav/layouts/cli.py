"""``heronav layouts list`` and ``heronav layouts show`` (issue #3, item 6)."""

from __future__ import annotations

import argparse
import sys

import numpy as np


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``layouts`` command with its ``list`` and ``show`` subcommands."""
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
    show.add_argument("--resolution", type=float, default=0.05, help="--semantic cell side [m]")
    show.add_argument("--px-per-m", type=float, default=None, help="--r2v image scale")
    show.add_argument("--paths", type=int, default=6, help="number of sample geodesic paths")
    show.add_argument("--seed", type=int, default=0, help="seed of the sample paths")
    show.add_argument("--out", required=True, metavar="FILE.png", help="output PNG")
    show.set_defaults(func=_show)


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


def _show(args: argparse.Namespace) -> int:
    from heronav.layouts.attractors import attractors
    from heronav.layouts.r2v import load_r2v_file
    from heronav.layouts.registry import load_layout
    from heronav.layouts.render import render_layout
    from heronav.layouts.routing import geodesic_path
    from heronav.layouts.sampling import sample_start_goal
    from heronav.layouts.semantic_maps import load_semantic_map

    try:
        if args.r2v:
            lay = load_r2v_file(args.r2v, px_per_m=args.px_per_m)
        elif args.semantic:
            lay = load_semantic_map(args.semantic, args.resolution)
        else:
            lay = load_layout(args.name)
    except (ValueError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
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
