"""Training sweeps: every (config, seed) run behind the tables, resumable, on any backend.

A sweep is one run of :class:`heronav.train.trainer.Trainer` per config and seed, in
``OUT/<config name>-s<seed>/``, the layout ``heronav train`` writes by default and ``heronav
bench tables`` reads (``--runs OUT``). The runs are independent: they go through
:func:`heronav.common.parallel.run_tasks` serially, in a process pool or as Ray tasks (one CPU
each, or a GPU with ``gpus``), and a run gives the same results whichever backend runs it
(each is the same seeded run).

Resumable at two levels: a run that finished wrote ``finished.json`` and is skipped; an
unfinished one continues from its ``resume/`` state (its last checkpoint: the end of the
imitation phase, then every validation interval). A worker that dies (a killed process, a
lost Ray node) is retried and its run resumes there, so a loss costs at most one validation
interval. Every run writes its worker's PID to ``worker.pid`` while it runs.

The progress view (:func:`status`, printed as runs finish and by ``heronav sweep --status`` at
any time, from any machine that sees ``OUT``) reads the runs' ``log.csv``: episodes, the last
validation, and an ETA from the run's own pace; all TensorBoard logs are under ``OUT``
(``tensorboard --logdir OUT``).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from heronav.common.files import atomic_file
from heronav.common.parallel import run_tasks

FINISHED = "finished.json"
"""Written (atomically) by a run that reached its last RL episode."""


@dataclass(frozen=True)
class SweepRun:
    """One run of a sweep: a config file, a seed and the run directory."""

    config: str
    seed: int
    out: str
    device: str | None = None

    @property
    def name(self) -> str:
        """``<config name>-s<seed>``."""
        return Path(self.out).name


def plan(
    configs: list[str], seeds: list[int], out: str | Path, *, device: str | None = None
) -> list[SweepRun]:
    """The runs of a sweep, configs outer, seeds inner (each config is read here, so that a bad
    one fails before any run starts)."""
    from heronav.train.config import run_config, run_dir

    runs = []
    for c in configs:
        run_config(c)
        for s in seeds:
            runs.append(SweepRun(str(c), int(s), str(run_dir(out, c, s)), device))
    return runs


def train_run(run: SweepRun) -> dict[str, Any]:
    """Train (or continue, or skip when finished) one run; returns its ``finished.json``."""
    import torch

    from heronav.train.config import run_config
    from heronav.train.trainer import Trainer

    out = Path(run.out)
    done = out / FINISHED
    if done.is_file():
        return json.loads(done.read_text())
    cfg = run_config(run.config, seed=run.seed, device=run.device)
    out.mkdir(parents=True, exist_ok=True)
    (out / "worker.pid").write_text(str(os.getpid()))
    torch.set_num_threads(cfg.threads)
    tr = Trainer(cfg, out)
    summary = tr.run(resume=True, progress=False)
    result = {
        "config": run.config,
        "seed": run.seed,
        "episodes": tr.progress["episodes"],
        "best_sr": tr.progress["best_sr"],
        "wall_s": round(float(_last_wall(out)), 1),
        "val": {k: float(summary[k]) for k in ("sr", "cp", "co", "timeout", "ar")}
        if summary
        else None,
    }
    with atomic_file(done, "w") as f:
        f.write(json.dumps(result))
    (out / "worker.pid").unlink(missing_ok=True)
    return result


def _last_wall(out: Path) -> float:
    from heronav.train.trainer import read_log

    rows = read_log(out)
    return float(rows[-1]["wall_s"]) if rows else 0.0


def status(runs: list[SweepRun]) -> list[dict[str, Any]]:
    """One row per run: ``state`` (finished, running/stopped, not started), RL episodes done of
    the config's, the last validation SR and an ETA (s) from the run's pace so far."""
    from heronav.train.config import PolicyTrainConfig
    from heronav.train.trainer import read_log

    out = []
    for r in runs:
        cfg = PolicyTrainConfig.from_yaml(r.config)
        total = cfg.il.episodes + cfg.rl.episodes
        rows = read_log(r.out) if (Path(r.out) / "log.csv").is_file() else []
        done_ep = 0
        last_sr = None
        wall = 0.0
        for row in rows:
            if row["phase"] in ("il_collect", "rl") and row["episodes"]:
                il = row["phase"] == "il_collect"
                done_ep = int(row["episodes"]) + (0 if il else cfg.il.episodes)
            if row["phase"] == "val":
                last_sr = float(row["sr"])
            wall = float(row["wall_s"] or 0.0)
        finished = (Path(r.out) / FINISHED).is_file()
        if finished:
            state, eta = "finished", 0.0
        else:
            state = "started" if rows else "not started"
            eta = wall / done_ep * (total - done_ep) if done_ep else None
        out.append({"run": r.name, "state": state, "episodes": done_ep, "of": total,
                    "val_sr": last_sr, "eta_s": eta})  # fmt: skip
    return out


def format_status(rows: list[dict[str, Any]]) -> str:
    """The progress view as text (one line per run)."""
    lines = [f"{'run':28s} {'state':12s} {'episodes':>14s} {'val SR':>7s} {'ETA':>8s}"]
    for r in rows:
        sr = "-" if r["val_sr"] is None else f"{r['val_sr']:.3f}"
        eta = "-" if r["eta_s"] is None else f"{r['eta_s'] / 60:.0f} min"
        ep = f"{r['episodes']}/{r['of']}"
        lines.append(f"{r['run']:28s} {r['state']:12s} {ep:>14s} {sr:>7s} {eta:>8s}")
    return "\n".join(lines)


def sweep(
    runs: list[SweepRun],
    *,
    backend: str = "serial",
    workers: int = 1,
    ray_address: str | None = None,
    retries: int = 3,
    gpus: float = 0,
    echo: Any = print,
) -> list[dict[str, Any]]:
    """Train every run (finished ones are skipped, unfinished ones resume); returns their
    ``finished.json`` in run order. ``echo`` receives a line and the progress view as each run
    finishes."""
    results: list[dict[str, Any] | None] = [None] * len(runs)

    def finished(i: int, res: dict[str, Any]) -> None:
        results[i] = res
        echo(f"finished {runs[i].name}: best validation SR {res['best_sr']:.3f}")
        echo(format_status(status(runs)))

    run_tasks(
        train_run,
        runs,
        finished,
        backend=backend,
        workers=workers,
        ray_address=ray_address,
        retries=retries,
        num_gpus=gpus,
    )
    return [r for r in results if r is not None]


__all__ = ["FINISHED", "SweepRun", "format_status", "plan", "status", "sweep", "train_run"]
