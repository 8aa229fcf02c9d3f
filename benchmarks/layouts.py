"""Layouts performance: build and cache-load time per layout, local-map time, path-query time.

Run: ``python benchmarks/layouts.py [--all]`` (default: every ProcTHOR house and 30 R2V plans).
Reference in the same run: a plain numpy one-hot + reshape-max local map (the obvious way), and
path queries with scikit-image's ``MCP_Geometric`` (``routing_reference.use_skimage_search``: the
reference search the compiled one replicates, same paths).

The cache rows (``heronav.layouts.cache``, in a temporary folder) time, per layout, building it
from its source files with the derived data its resets read (``cache.prepare``) and writing the
entry, then loading it back in a fresh process state (the in-process cache emptied: reading,
checksums, the derived tables restored), with the entries' sizes.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import tempfile
import time

import numpy as np

from heronav.layouts import (
    NUM_CATEGORIES,
    CumulativeMap,
    geodesic_path,
    layout_names,
    local_map,
    sample_start_goal,
)
from heronav.layouts.procthor import load_procthor
from heronav.layouts.r2v import load_r2v
from heronav.layouts.routing_reference import use_skimage_search


def _naive_local_map(lay, pose, _padded={}):  # noqa: B006 (a deliberate cache)
    c0, r0 = np.floor((pose - lay.origin_m) / lay.resolution_m - 64 + 0.5).astype(int)
    if lay.name not in _padded:
        _padded[lay.name] = np.pad(lay.semantic, 130, constant_values=1)
    sem = _padded[lay.name]
    crop = sem[r0 + 130 : r0 + 258, c0 + 130 : c0 + 258]
    onehot = crop[None] == np.arange(NUM_CATEGORIES)[:, None, None]
    return onehot.reshape(NUM_CATEGORIES, 64, 2, 64, 2).max(axis=(2, 4)).astype(np.uint8)


def _cache_rows(names: list[str]) -> None:
    """Build + write, then load, every layout of ``names`` in a temporary layout cache."""
    from heronav.layouts import cache
    from heronav.layouts.registry import load_layout

    with tempfile.TemporaryDirectory() as tmp:
        old = os.environ.get(cache.ENV_VAR)
        os.environ[cache.ENV_VAR] = tmp
        try:
            cache.clear_memory()
            built, loaded, sizes = {}, {}, {}
            for name in names:
                t = time.perf_counter()
                load_layout(name)
                built[name] = time.perf_counter() - t
                sizes[name] = cache.entry_path(name).stat().st_size
            cache.clear_memory()
            for name in names:
                t = time.perf_counter()
                load_layout(name)
                loaded[name] = time.perf_counter() - t
        finally:
            cache.clear_memory()
            if old is None:
                del os.environ[cache.ENV_VAR]
            else:
                os.environ[cache.ENV_VAR] = old
    for src in ("procthor", "r2v"):
        b = np.array([t for n, t in built.items() if n.startswith(src)]) * 1e3
        v = np.array([t for n, t in loaded.items() if n.startswith(src)]) * 1e3
        mb = np.array([x for n, x in sizes.items() if n.startswith(src)]) / 1e6
        print(
            f"cache {src:8s} build+write mean {b.mean():6.1f} ms  load mean {v.mean():5.2f} ms"
            f"  median {np.median(v):5.2f} ms  max {v.max():5.2f} ms  entry {mb.mean():4.2f} MB"
            f" (max {mb.max():4.2f})"
        )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--all", action="store_true", help="all 300 R2V plans")
    args = ap.parse_args()
    r2v = layout_names("r2v")
    names = layout_names("procthor") + (r2v if args.all else r2v[::10])
    loads = {}
    layouts = {}
    for name in names:
        t = time.perf_counter()
        lay = load_procthor(name) if name.startswith("procthor") else load_r2v(name)
        loads[name] = time.perf_counter() - t
        layouts[name] = lay
    for src in ("procthor", "r2v"):
        v = np.array([t for n, t in loads.items() if n.startswith(src)]) * 1e3
        print(
            f"load {src:8s} n={len(v):3d}  mean {v.mean():6.1f} ms  median {np.median(v):6.1f} ms"
            f"  max {v.max():6.1f} ms"
        )
    _cache_rows(names)
    lay = layouts["procthor/houses_20/house_3"]
    rng = np.random.default_rng(0)
    poses = [sample_start_goal(lay, rng, 0.3)[0] for _ in range(50)]
    for label, fn in (
        ("local_map world-aligned", lambda p: local_map(lay, p)),
        ("local_map heading-aligned", lambda p: local_map(lay, p, 0.7)),
        ("reference numpy one-hot+max", lambda p: _naive_local_map(lay, p)),
    ):
        t = time.perf_counter()
        for _ in range(40):
            for p in poses:
                fn(p)
        print(f"{label:30s} {(time.perf_counter() - t) / 2000 * 1e6:7.1f} us")
    cm = CumulativeMap(lay)
    t = time.perf_counter()
    for _ in range(40):
        for p in poses:
            cm.observe(p)
            cm.view(p)
    print(f"{'cumulative observe+view':30s} {(time.perf_counter() - t) / 2000 * 1e6:7.1f} us")
    for name in ("procthor/houses_20/house_3", "procthor/hallway/house_4", r2v[0]):
        lay = layouts[name]
        rng = np.random.default_rng(1)
        pairs = [sample_start_goal(lay, rng, 0.3, 2.0) for _ in range(20)]
        geodesic_path(lay, pairs[0][0], pairs[0][1])  # load the compiled search untimed
        times = {}
        for label, ctx in (("skimage", use_skimage_search), ("compiled", contextlib.nullcontext)):
            with ctx():
                t = time.perf_counter()
                for s, g, _ in pairs:
                    geodesic_path(lay, s, g)
                dt = (time.perf_counter() - t) / len(pairs) * 1e3
                rng = np.random.default_rng(1)
                t = time.perf_counter()
                for _ in range(20):
                    sample_start_goal(lay, rng, 0.3, 2.0)
                times[label] = dt, (time.perf_counter() - t) / 20 * 1e3
        (dt0, ds0), (dt, ds) = times["skimage"], times["compiled"]
        print(
            f"path query {name:40s} {lay.shape} geodesic_path {dt:6.2f} ms"
            f" (skimage MCP {dt0:6.2f}, {dt0 / dt:4.1f}x)"
            f"  sample_start_goal {ds:6.2f} ms (skimage MCP {ds0:6.2f}, {ds0 / ds:4.1f}x)"
        )


if __name__ == "__main__":
    main()
