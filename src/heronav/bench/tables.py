"""``heronav bench tables``: the paper's Tables 1-3 under protocol v2, from checkpoints.

For every table, cell (setting and density, :mod:`heronav.bench.protocol`) and run of every
method (:mod:`heronav.bench.methods`), the per-episode rows come from the results cache
(:mod:`heronav.bench.cells`) or are computed by a runner (:mod:`heronav.bench.runners`) and
stored at once. From the rows:

- SR with its Wilson 95% interval, CO, CP, timeout, AS, AR; SR / ceiling, the ceiling being the
  clairvoyant robot's SR on the same episodes;
- for every run with a HERO run of the same suffix, the exact McNemar p of their successes,
  paired over the same episodes (two-sided, binomial over the discordant pairs);
- per learned method, the mean over its seeds.

Written to the output folder: ``tables.md``, ``cells.csv`` (one row per cell and run; the same
bytes for every runner), ``tables.json`` (package version, protocol hash, checkpoints' SHA-256,
seeds, episode ranges, what came from the cache) and one figure per table
(``table<N>.png``: SR with its interval per method and cell, the ceiling beside each group).
"""

from __future__ import annotations

import csv
import io
import json
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from heronav.bench import cells as cache
from heronav.bench.methods import SEEDS, Method, Run, methods
from heronav.bench.protocol import (
    EPISODES,
    SPLIT,
    Cell,
    cell_config,
    protocol_hash,
    table_cells,
)
from heronav.bench.runners import CHUNK_EPISODES, Chunk, MethodSpec, run_episodes
from heronav.common.errors import UserInputError
from heronav.common.files import write_atomic
from heronav.evaluation.metrics import summarize
from heronav.train.config import run_dir

CSV_COLUMNS: tuple[str, ...] = (
    "table",
    "setting",
    "density",
    "method",
    "seed",
    "chosen",
    "status",
    "episodes",
    "sr",
    "sr_low",
    "sr_high",
    "co",
    "cp",
    "timeout",
    "as",
    "ar",
    "sr_over_ceiling",
    "mcnemar_p",
    "vs",
    "checkpoint_sha256",
    "missing",
)
"""Columns of ``cells.csv``."""


def mcnemar_p(a: Sequence[bool], b: Sequence[bool]) -> float:
    """Exact two-sided McNemar p of paired successes ``a`` and ``b`` (same episodes): the
    binomial(n = discordant pairs, 1/2) probability of a split at least as uneven."""
    if len(a) != len(b):
        raise ValueError(f"mcnemar_p: {len(a)} and {len(b)} episodes are not paired")
    n01 = sum(1 for x, y in zip(a, b, strict=True) if x and not y)
    n10 = sum(1 for x, y in zip(a, b, strict=True) if y and not x)
    n = n01 + n10
    if n == 0:
        return 1.0
    k = min(n01, n10)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2**n
    return min(1.0, 2.0 * tail)


@dataclass
class RunResult:
    """One run of a method in one cell."""

    table: int
    cell: Cell
    method: Method
    run: Run
    rows: list[dict[str, Any]] | None = None
    source: str = "missing"  # "cache", "computed" or "missing"
    seconds: float = 0.0
    summary: dict[str, Any] = field(default_factory=dict)
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def successes(self) -> list[bool]:
        return [r["outcome"] == "success" for r in self.rows or []]


def _progress(total: int, desc: str, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="ep", leave=True)


def compute(
    tables: Sequence[int],
    *,
    episodes: int = EPISODES,
    start: int = 0,
    backend: str = "serial",
    workers: int = 1,
    chunk: int = CHUNK_EPISODES,
    n_env: int = 16,
    force: bool = False,
    ray_address: str | None = None,
    runs_dir: str | Path | None = None,
    only: Sequence[str] | None = None,
    progress: bool = True,
    choose_episodes: int = 0,
    log=print,
) -> list[RunResult]:
    """Every run of every cell of ``tables``, from the cache or computed (``force``: always
    computed). A cell is computed once even where two tables share it. ``only``: keep the
    methods whose name (``HERO``), name and suffix (``HERO-k``) or label is listed.
    ``choose_episodes``: first choose the seed of each learned method's shipped slot among its
    runs under ``runs_dir`` on that many validation episodes (:func:`heronav.train.choice.
    choose`; 0: the choice files already there, else the shipped models' seeds)."""
    if only is not None:
        _check_methods(only, tables, runs_dir)
    results: list[RunResult] = []
    memo: dict[str, tuple[list[dict[str, Any]], str, float]] = {}
    kw = {} if runs_dir is None else {"runs_dir": runs_dir}
    if choose_episodes:
        _choose_seeds(tables, kw, only, choose_episodes, backend, workers, log)
    for t in tables:
        for cell in table_cells(t):
            if not cell.available:
                none = Method(cell.setting, "", False, ())
                results.append(RunResult(t, cell, none, Run(None, None)))
                continue
            for m in methods(cell.setting, table=t, **kw):
                if only is not None and not _names(m) & set(only):
                    continue
                for run in m.runs:
                    res = RunResult(t, cell, m, run)
                    results.append(res)
                    if run.spec is None:
                        continue
                    key = cache.cell_key(run.spec, cell, start, episodes, chunk=chunk, n_env=n_env)
                    res.extra["checkpoint_sha256"] = cache.checkpoint_digest(run.spec) or ""
                    if key in memo:
                        res.rows, res.source, res.seconds = memo[key]
                        continue
                    name = f"{cell.label} {m.label}" + ("" if run.seed is None else f" s{run.seed}")
                    res.rows, res.source, res.seconds = _run_cached(
                        run.spec, cell, name, start, episodes, force=force, progress=progress,
                        log=log, backend=backend, workers=workers, chunk=chunk, n_env=n_env,
                        ray_address=ray_address,
                    )  # fmt: skip
                    memo[key] = (res.rows, res.source, res.seconds)
    _score(results)
    return results


def _choose_seeds(tables, kw, only, episodes: int, backend: str, workers: int, log) -> None:
    """:func:`heronav.train.choice.choose` for every learned method of ``tables`` with a trained
    run under the runs directory (its scores are cached beside the checkpoints)."""
    from heronav.train.choice import choose
    from heronav.train.config import RUNS_DIR

    root = Path(kw.get("runs_dir", RUNS_DIR))
    done: set[str] = set()
    for m in _available_methods(tables, kw):
        if not m.config or m.config in done or (only and not _names(m) & set(only)):
            continue
        done.add(m.config)
        trained = [r for r in m.runs if r.seed is not None and
                   (run_dir(root, m.config, r.seed) / "best.pt").is_file()]  # fmt: skip
        if trained:
            choose(f"configs/{m.config}.yaml", list(SEEDS), root, episodes=episodes,
                   backend=backend, workers=workers, echo=log)  # fmt: skip


def _available_methods(tables: Sequence[int], kw: dict[str, Any]):
    """Every method of every available cell of ``tables`` (:func:`methods`; ``kw``: its
    ``runs_dir``), table by table and cell by cell."""
    for t in tables:
        for cell in table_cells(t):
            if cell.available:
                yield from methods(cell.setting, table=t, **kw)


def _run_cached(
    spec: MethodSpec,
    cell: Cell,
    name: str,
    start: int,
    episodes: int,
    *,
    force: bool,
    progress: bool,
    log,
    chunk: int,
    n_env: int,
    **runner: Any,
) -> tuple[list[dict[str, Any]], str, float]:
    """A run's rows, chunk by chunk from the cache or computed and stored as each chunk
    finishes (so a killed run loses at most its chunks in flight); ``(rows, source, s)``."""

    def key(c: Chunk) -> str:
        return cache.cell_key(spec, cell, c.start, c.n, chunk=chunk, n_env=n_env)

    fresh = 0

    def store(c: Chunk, rows: list[dict[str, Any]]) -> None:
        nonlocal fresh
        fresh += c.n
        cache.store(key(c), rows, {"run": name, "episodes": [c.start, c.n]})

    bar = _progress(episodes, name, progress)
    t0 = time.perf_counter()
    try:
        rows = run_episodes(
            spec, cell_config(cell), SPLIT, start, episodes, chunk=chunk, n_env=n_env,
            on_chunk=None if bar is None else bar.update,
            cached=None if force else (lambda c: cache.load(key(c))), store=store, **runner,
        )  # fmt: skip
    finally:
        if bar is not None:
            bar.close()
    seconds = time.perf_counter() - t0
    if fresh == 0:
        log(f"{name}: {episodes} episodes from the cache")
        return rows, "cache", seconds
    rest = "" if fresh == episodes else f" (the other {episodes - fresh} from the cache)"
    log(f"{name}: computed {fresh} episodes in {seconds:.0f} s{rest}")
    return rows, "computed", seconds


def _names(m: Method) -> set[str]:
    """What ``--methods`` matches of a method: its name, name-suffix and label."""
    return {m.name, m.label, m.label.split(" (")[0]}


def _check_methods(only: Sequence[str], tables: Sequence[int], runs_dir) -> None:
    kw = {} if runs_dir is None else {"runs_dir": runs_dir}
    known: set[str] = set()
    for m in _available_methods(tables, kw):
        known |= _names(m)
    unknown = [x for x in only if x not in known]
    if unknown:
        raise UserInputError(
            f"--methods: {', '.join(unknown)} not among the tables' methods "
            f"({', '.join(sorted(known))})"
        )


def _score(results: list[RunResult]) -> None:
    """Summaries, SR / ceiling and McNemar p against HERO of the same suffix, per cell."""
    for r in results:
        if r.rows is not None:
            r.summary = summarize(r.rows) if r.rows else {}
    by_cell: dict[tuple[int, str], list[RunResult]] = {}
    for r in results:
        by_cell.setdefault((r.table, r.cell.label), []).append(r)
    for group in by_cell.values():
        ceiling = next((r for r in group if r.method.name == "ceiling" and r.rows), None)
        for r in group:
            if not r.rows:
                continue
            if ceiling is not None and ceiling.summary["sr"] > 0:
                r.extra["sr_over_ceiling"] = r.summary["sr"] / ceiling.summary["sr"]
            if r.method.name in ("HERO", "ceiling"):
                continue
            heroes = [
                h
                for h in group
                if h.method.name == "HERO" and h.method.suffix == r.method.suffix and h.rows
            ]
            # the same model (HERO+ against its own HERO row), else the same seed, else any
            same = (
                h for h in heroes if (h.method.config, h.run.seed) == (r.method.config, r.run.seed)
            )
            same_seed = (h for h in heroes if h.run.seed == r.run.seed)
            ref = next(same, next(same_seed, heroes[0] if heroes else None))
            if ref is not None:
                r.extra["mcnemar_p"] = mcnemar_p(r.successes, ref.successes)
                r.extra["vs"] = f"{ref.method.label} s{ref.run.seed}"


def _fmt_p(p: float | None) -> str:
    """A p value: four decimals, or two significant digits below 0.001."""
    if p is None:
        return ""
    return f"{p:.2g}" if p < 1e-3 else f"{p:.4f}"


def _fmt(v: Any, digits: int = 3) -> str:
    if v is None or v == "":
        return ""
    if isinstance(v, float):
        return "" if not math.isfinite(v) else f"{v:.{digits}f}"
    return str(v)


def csv_rows(results: Sequence[RunResult]) -> list[dict[str, str]]:
    """The rows of ``cells.csv`` (strings, runner-independent: no timings, no cache sources)."""
    out = []
    for r in results:
        s = r.summary
        status = "ok" if r.rows else ("missing" if r.run.spec is None else "empty")
        if not r.cell.available:
            status = "missing"
        out.append(
            {
                "table": str(r.table),
                "setting": r.cell.setting,
                "density": "" if r.cell.density is None else f"{r.cell.density:g}",
                "method": r.method.label if r.cell.available else "",
                "seed": "" if r.run.seed is None else str(r.run.seed),
                "chosen": "1" if r.run.chosen else "",
                "status": status,
                "episodes": str(s.get("episodes", "")),
                **{k: _fmt(s.get(k)) for k in ("sr", "sr_low", "sr_high", "co", "cp", "timeout")},
                "as": _fmt(s.get("as"), 2),
                "ar": _fmt(s.get("ar")),
                "sr_over_ceiling": _fmt(r.extra.get("sr_over_ceiling")),
                "mcnemar_p": _fmt_p(r.extra.get("mcnemar_p")),
                "vs": r.extra.get("vs", ""),
                "checkpoint_sha256": r.extra.get("checkpoint_sha256", ""),
                "missing": _missing_text(r),
            }
        )
    return out


def _missing_text(r: RunResult) -> str:
    if not r.cell.available:
        return f"the {r.cell.setting} setting is not implemented yet"
    return r.run.missing if r.run.spec is None else ""


def write_csv(results: Sequence[RunResult], path: Path) -> Path:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(CSV_COLUMNS), lineterminator="\n")
    w.writeheader()
    w.writerows(csv_rows(results))
    return write_atomic(path, buf.getvalue())


TABLE_TITLES: dict[int, str] = {
    1: "Table 1: crowd+env, the density ladder (test layouts)",
    2: "Table 2: crowd, dataset and crowd+env at the headline density",
    3: "Table 3: ETH/UCY replay (dataset)",
}


def markdown(results: Sequence[RunResult], episodes: int) -> str:
    """``tables.md``: per table and cell, the runs, the seed means and the missing entries."""
    lines = [
        "# Benchmark tables (protocol v2)",
        "",
        f"Protocol `{protocol_hash()}`, {episodes} test episodes per cell (test seeds from "
        "2,000,000, test layouts). SR with its Wilson 95% interval; SR/ceil.: SR over the "
        "clairvoyant robot's SR on the same episodes; p: exact McNemar against HERO of the "
        "same suffix, paired over the episodes. Suffixes: -l window only, -g observed map, "
        "-k whole layout known in advance. A seed marked * is the one of the method's shipped "
        "slot, chosen on validation episodes only (`heronav sweep --choose`, or the shipped "
        "model's seed).",
    ]
    tables = sorted({r.table for r in results})
    if 1 in tables:
        lines += ["", "## Overview: Table 1, SR [95% CI] (SR / ceiling)", "", *overview(results)]
    head = "| method | seed | SR [95% CI] | CO | CP | timeout | AS | AR | SR/ceil. | p |"
    for t in tables:
        lines += ["", f"## {TABLE_TITLES[t]}"]
        cells_t = []
        for r in results:
            if r.table == t and r.cell not in cells_t:
                cells_t.append(r.cell)
        for cell in cells_t:
            group = [r for r in results if r.table == t and r.cell == cell]
            lines += ["", f"### {cell.label}", ""]
            if not cell.available:
                lines.append(f"Missing: {_missing_text(group[0])}.")
                continue
            lines += [head, "|" + "---|" * 10]
            missing = []
            for m in _unique_methods(group):
                runs = [r for r in group if r.method is m]
                have = [r for r in runs if r.rows]
                for r in have:
                    lines.append(_md_row(m.label, r))
                if m.learned and have:
                    lines.append(_md_mean(m.label, have))
                gaps: dict[str, list[int]] = {}
                for r in runs:
                    if r.run.spec is None:
                        gaps.setdefault(r.run.missing, []).extend(
                            [] if r.run.seed is None else [r.run.seed]
                        )
                for text, seeds in gaps.items():
                    which = "" if not seeds else f" seed{'s' * (len(seeds) > 1)} {_join(seeds)}"
                    text = f"`{text}`" if text.startswith("heronav ") else text
                    missing.append(f"- {m.label}{which}: {text}")
            if missing:
                lines += ["", "Missing (not run, nothing filled in):", *missing]
            if cell.setting == "dataset":
                lines += per_scene(group)
    return "\n".join(lines) + "\n"


def episode_scene(episode: int) -> str:
    """The recording's scene of the ``dataset`` cell's episode ``episode`` (it replays the scene
    of :func:`~heronav.evaluation.runner.episode_layout`, ``k mod 5``)."""
    from heronav.evaluation.runner import episode_layout
    from heronav.sim.replay import SCENES

    return SCENES[episode_layout(int(episode), len(SCENES))]


def per_scene(group: Sequence[RunResult]) -> list[str]:
    """The ``dataset`` cell's runs split by scene (:func:`episode_scene`): ``SR [95% CI] / CP``
    per scene, the markdown lines."""
    from heronav.sim.replay import SCENES

    have = [r for r in group if r.rows]
    if not have:
        return []
    head = "| method | seed | " + " | ".join(SCENES) + " |"
    out = ["", "Per scene, SR [95% CI] / CP:", "", head, "|---" * (2 + len(SCENES)) + "|"]
    for r in have:
        vals = []
        for scene in SCENES:
            rows = [x for x in r.rows or [] if episode_scene(x["episode"]) == scene]
            if not rows:
                vals.append("")
                continue
            sm = summarize(rows)
            vals.append(
                f"{sm['sr']:.3f} [{sm['sr_low']:.3f}, {sm['sr_high']:.3f}] / {sm['cp']:.3f}"
            )
        out.append(f"| {r.method.label} | {r.run.seed_label} | " + " | ".join(vals) + " |")
    return out


def overview(results: Sequence[RunResult]) -> list[str]:
    """Table 1 at a glance: one row per computed run, one column per density, ``SR [CI]
    (SR / ceiling)``; the markdown lines (the README quotes them)."""
    cells_1 = list(table_cells(1))
    runs: dict[str, dict[str, RunResult]] = {}
    for r in results:
        if r.table == 1 and r.rows:
            lab = r.method.label + ("" if r.run.seed is None else f", seed {r.run.seed_label}")
            runs.setdefault(lab, {})[r.cell.label] = r
    if not runs:
        return ["No run of Table 1 was computed."]
    out = [
        "| method | " + " | ".join(c.label for c in cells_1) + " |",
        "|---" * (1 + len(cells_1)) + "|",
    ]
    for lab, by_cell in runs.items():
        vals = []
        for c in cells_1:
            r = by_cell.get(c.label)
            if r is None:
                vals.append("")
                continue
            s = r.summary
            txt = f"{s['sr']:.3f} [{s['sr_low']:.3f}, {s['sr_high']:.3f}]"
            if "sr_over_ceiling" in r.extra and r.method.name != "ceiling":
                txt += f" ({r.extra['sr_over_ceiling']:.2f})"
            vals.append(txt)
        out.append(f"| {lab} | " + " | ".join(vals) + " |")
    return out


def _join(seeds: Sequence[int]) -> str:
    return ", ".join(str(s) for s in seeds)


def _unique_methods(group: Sequence[RunResult]) -> list[Method]:
    out: list[Method] = []
    for r in group:
        if all(r.method is not m for m in out):
            out.append(r.method)
    return out


def _md_row(label: str, r: RunResult) -> str:
    s = r.summary
    ci = f"{s['sr']:.3f} [{s['sr_low']:.3f}, {s['sr_high']:.3f}]"
    cols = [
        label,
        r.run.seed_label,
        ci,
        *(_fmt(s[k]) for k in ("co", "cp", "timeout")),
        _fmt(s["as"], 2),
        _fmt(s["ar"]),
        _fmt(r.extra.get("sr_over_ceiling")),
        _fmt_p(r.extra.get("mcnemar_p")),
    ]
    return "| " + " | ".join(cols) + " |"


def _md_mean(label: str, runs: Sequence[RunResult]) -> str:
    def mean(k: str) -> float:
        vals = [r.summary[k] for r in runs if math.isfinite(r.summary[k])]
        return sum(vals) / len(vals) if vals else float("nan")

    ratio = [r.extra["sr_over_ceiling"] for r in runs if "sr_over_ceiling" in r.extra]
    cols = [
        f"**{label}**",
        f"mean of {len(runs)}",
        f"{mean('sr'):.3f}",
        *(_fmt(mean(k)) for k in ("co", "cp", "timeout")),
        _fmt(mean("as"), 2),
        _fmt(mean("ar")),
        _fmt(sum(ratio) / len(ratio)) if ratio else "",
        "",
    ]
    return "| " + " | ".join(cols) + " |"


def metadata(results: Sequence[RunResult], args: dict[str, Any]) -> dict[str, Any]:
    """``tables.json``: how the tables were made and every run's summary."""
    import heronav

    runs = []
    for r in results:
        runs.append(
            {
                "table": r.table,
                "cell": r.cell.label,
                "method": r.method.label,
                "seed": r.run.seed,
                "chosen": r.run.chosen,
                "kind": None if r.run.spec is None else r.run.spec.kind,
                "checkpoint": None if r.run.spec is None else portable_path(r.run.spec.checkpoint),
                "options": None if r.run.spec is None else dict(r.run.spec.options),
                "checkpoint_sha256": r.extra.get("checkpoint_sha256") or None,
                "source": r.source if r.rows is not None else "missing",
                "seconds": round(r.seconds, 1),
                "missing": _missing_text(r) or None,
                "summary": {k: _json_num(v) for k, v in r.summary.items()},
                **{k: _json_num(v) for k, v in r.extra.items() if k != "checkpoint_sha256"},
            }
        )
    return {
        "heronav": heronav.__version__,
        "protocol": protocol_hash(),
        "split": SPLIT,
        "seed_first": 2_000_000 + int(args.get("start", 0)),
        "episodes": [int(args.get("start", 0)), int(args["episodes"])],
        "arguments": args,
        "runs": runs,
    }


def portable_path(path: str | None) -> str | None:
    """A checkpoint's path as ``tables.json`` records it: inside the package as
    ``heronav/...`` (the shipped weights), under the working directory relative to it, else
    as given; so that a table made on one machine names no folder of it."""
    if path is None:
        return None
    import heronav

    p = Path(path).resolve()
    for root, prefix in ((Path(heronav.__file__).resolve().parent, "heronav"), (Path.cwd(), "")):
        if p.is_relative_to(root):
            rel = p.relative_to(root).as_posix()
            return f"{prefix}/{rel}" if prefix else rel
    return str(path)


def _json_num(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def figure(results: Sequence[RunResult], table: int, path: Path) -> Path | None:
    """SR with its 95% interval per method, grouped by cell, the ceiling as a line over each
    group; None where the table has no computed run."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    group_cells = []
    for r in results:
        if r.table == table and r.rows and r.cell not in group_cells:
            group_cells.append(r.cell)
    if not group_cells:
        return None
    fig, ax = plt.subplots(figsize=(2.6 + 2.2 * len(group_cells), 3.6))
    labels: list[str] = []
    for r in results:
        if r.table == table and r.rows and r.method.name != "ceiling":
            lab = r.method.label + ("" if r.run.seed is None else f" s{r.run.seed}")
            if lab not in labels:
                labels.append(lab)
    width = 0.8 / max(1, len(labels))
    cmap = plt.get_cmap("tab10")
    for gi, cell in enumerate(group_cells):
        group = [r for r in results if r.table == table and r.cell == cell and r.rows]
        for r in group:
            if r.method.name == "ceiling":
                ax.hlines(r.summary["sr"], gi - 0.42, gi + 0.42, colors="k", linestyles="--")
                continue
            lab = r.method.label + ("" if r.run.seed is None else f" s{r.run.seed}")
            i = labels.index(lab)
            x = gi - 0.4 + width * (i + 0.5)
            s = r.summary
            err = [[s["sr"] - s["sr_low"]], [s["sr_high"] - s["sr"]]]
            ax.bar(x, s["sr"], width * 0.9, color=cmap(i % 10), label=lab if gi == 0 else None)
            ax.errorbar(x, s["sr"], yerr=err, fmt="none", ecolor="k", capsize=2, lw=0.8)
    if any(r.method.name == "ceiling" for c in group_cells for r in results
           if r.table == table and r.cell == c and r.rows):  # fmt: skip
        ax.plot([], [], "k--", label="ceiling (clairvoyant)")
    ax.set_xticks(range(len(group_cells)), [c.label for c in group_cells])
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("SR (95% interval)")
    ax.set_title(TABLE_TITLES[table], fontsize=9)
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.0, 0.5))
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    plt.close(fig)
    return write_atomic(path, buf.getvalue())


def write(results: Sequence[RunResult], out: Path, args: dict[str, Any]) -> list[Path]:
    """Write ``tables.md``, ``cells.csv``, ``tables.json`` and the figures into ``out``."""
    out = Path(out)
    paths = [
        write_atomic(out / "tables.md", markdown(results, int(args["episodes"]))),
        write_csv(results, out / "cells.csv"),
        write_atomic(out / "tables.json", json.dumps(metadata(results, args), indent=1) + "\n"),
    ]
    for t in sorted({r.table for r in results}):
        p = figure(results, t, out / f"table{t}.png")
        if p is not None:
            paths.append(p)
    return paths
