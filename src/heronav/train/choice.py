"""The seed of a sweep that fills a method's shipped slot, chosen on validation episodes only.

Every learned row of the tables has three training seeds; the package ships one model per
config. Which one is decided here, never on test episodes: each seed's ``best.pt`` (itself the
best of its run's validation rounds, on validation episodes ``0 .. val_episodes - 1``) plays
further validation episodes (``first .. first + episodes - 1`` of the ``val`` seeds, in the
validation layouts for ``crowd+env``), which no checkpoint was selected on, and the seed with
the highest SR, then the highest AR, then the lowest seed, is chosen (:data:`RULE`). This is
the rule the shipped HERO models were chosen by (``docs/decisions.md`` "Shipped models").

:func:`choose` writes ``OUT/<config name>-choice.json`` (every seed's validation summary and
the chosen seed); ``heronav bench tables`` reads it to mark the chosen seed of each method,
and :func:`ship` copies the chosen ``best.pt`` into the package's weights directory and records
it in the manifest :data:`MANIFEST` there (which the tables read for the shipped models' seeds).
Each seed's evaluation is kept beside its checkpoint (``choice-val.json``, keyed by the
checkpoint's SHA-256 and the episode range), so a second call evaluates only new checkpoints.
"""

from __future__ import annotations

import json
import math
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

from heronav.common.files import atomic_file, write_atomic

CHOICE_EPISODES = 1000
"""Validation episodes per seed (the shipped HERO models were chosen on 1,000)."""

CHOICE_FIRST = 200
"""The first validation episode of the choice: after the training runs' 200 validation
episodes (``rl.val_episodes``), which the runs' ``best.pt`` were selected on."""

RULE = (
    "the highest SR, then AR, then the lowest seed, of each seed's best.pt on validation "
    "episodes {first}..{last} (val seeds; validation layouts in crowd+env), which no "
    "checkpoint was selected on"
)
"""The choice, as written into the choice file and the tables."""

MANIFEST = "shipped.json"
"""The weights directory's record of each shipped file: config, seed and the choice's
validation figures."""

SCORE_FILE = "choice-val.json"


def choice_path(out: str | Path, config: str | Path) -> Path:
    """``OUT/<config name>-choice.json``."""
    return Path(out) / f"{Path(config).stem}-choice.json"


def validation_score(
    config: str | Path,
    run: str | Path,
    *,
    episodes: int = CHOICE_EPISODES,
    first: int = CHOICE_FIRST,
    backend: str = "serial",
    workers: int = 1,
    ray_address: str | None = None,
) -> dict[str, Any] | None:
    """The validation summary (SR, CP, CO, timeout, AS, AR ...) of ``run/best.pt`` on the
    choice's episodes, or None when the run has no ``best.pt``. Read from ``run/choice-val.json``
    when it was computed for the same checkpoint and episodes."""
    from heronav.bench.runners import MethodSpec, run_episodes
    from heronav.evaluation import summarize
    from heronav.layouts.cache import file_digest
    from heronav.train.config import run_config, validation_env

    run = Path(run)
    ckpt = run / "best.pt"
    if not ckpt.is_file():
        return None
    key = {"sha256": file_digest(ckpt), "episodes": int(episodes), "first": int(first)}
    cache = run / SCORE_FILE
    if cache.is_file():
        try:
            kept = json.loads(cache.read_text())
        except (OSError, ValueError):
            kept = {}
        if all(kept.get(k) == v for k, v in key.items()) and "summary" in kept:
            return kept["summary"]
    cfg = run_config(config)
    env = validation_env(cfg.env)
    method = MethodSpec(cfg.method, checkpoint=str(ckpt))
    rows = run_episodes(method, env, "val", first, episodes, backend=backend, workers=workers,
                        ray_address=ray_address)  # fmt: skip
    summary = {k: _plain(v) for k, v in summarize(rows).items()}
    write_atomic(cache, json.dumps({**key, "summary": summary}, indent=1))
    return summary


def _plain(v: Any) -> Any:
    """A summary value for JSON: numpy scalars as Python numbers, NaN (no success: AS) as
    None."""
    v = v.item() if hasattr(v, "item") else v
    return None if isinstance(v, float) and math.isnan(v) else v


def chosen_seed(scores: dict[int, dict[str, Any] | None]) -> int | None:
    """The seed of :data:`RULE` among the scored ones (None when none has a checkpoint)."""
    have = [(s, v) for s, v in scores.items() if v is not None]
    if not have:
        return None
    return min(have, key=lambda sv: (-sv[1]["sr"], -sv[1]["ar"], sv[0]))[0]


def choose(
    config: str | Path,
    seeds: list[int],
    out: str | Path,
    *,
    episodes: int = CHOICE_EPISODES,
    first: int = CHOICE_FIRST,
    backend: str = "serial",
    workers: int = 1,
    ray_address: str | None = None,
    echo: Callable[[str], Any] = print,
) -> dict[str, Any]:
    """Score every seed's ``best.pt`` of ``config`` under ``out`` (:func:`validation_score`),
    choose one (:data:`RULE`) and write the choice file (:func:`choice_path`); returns its
    content. Seeds without a checkpoint are listed as missing and take no part."""
    from heronav.evaluation.seeds import episode_seeds
    from heronav.train.config import run_dir

    episode_seeds("val", episodes, first)  # the range exists, before any evaluation
    scores = {}
    for s in seeds:
        run = run_dir(out, config, s)
        own = run / "config.yaml"  # the config the run was trained with
        scores[int(s)] = validation_score(
            own if own.is_file() else config, run, episodes=episodes, first=first,
            backend=backend, workers=workers, ray_address=ray_address,
        )  # fmt: skip
        v = scores[int(s)]
        figure = "no best.pt" if v is None else f"SR {v['sr']:.3f}, AR {v['ar']:.3f}"
        echo(f"{run.name}: {figure} on validation episodes {first}..{first + episodes - 1}")
    seed = chosen_seed(scores)
    result = {
        "config": str(config),
        "rule": RULE.format(first=first, last=first + episodes - 1),
        "episodes": int(episodes),
        "first": int(first),
        "scores": {str(s): v for s, v in scores.items()},
        "chosen": seed,
        "checkpoint": None if seed is None else str(run_dir(out, config, seed) / "best.pt"),
    }
    write_atomic(choice_path(out, config), json.dumps(result, indent=1))
    echo(f"{Path(config).stem}: chosen seed {seed}" if seed is not None else
         f"{Path(config).stem}: no seed has a best.pt")  # fmt: skip
    return result


def read_choice(out: str | Path, config: str | Path) -> dict[str, Any] | None:
    """The choice file of ``config`` under ``out``, or None when there is none (a file that does
    not parse is an error naming it)."""
    from heronav.common.errors import FileFormatError

    path = choice_path(out, config)
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text())
        if data["chosen"] is not None:
            data["chosen"] = int(data["chosen"])
    except (ValueError, KeyError, TypeError) as e:
        raise FileFormatError(f"{path}: not a choice file of heronav sweep --choose ({e})") from e
    return data


def manifest(weights_dir: str | Path | None = None) -> dict[str, dict[str, Any]]:
    """The weights directory's :data:`MANIFEST`: shipped file name -> its record."""
    path = Path(weights_dir or _weights_dir()) / MANIFEST
    if not path.is_file():
        return {}
    return json.loads(path.read_text())


def _weights_dir() -> Path:
    from heronav.policies.hero_checkpoint import WEIGHTS_DIR

    return WEIGHTS_DIR


def shipped_seed(config: str | Path, weights_dir: str | Path | None = None) -> int | None:
    """The training seed the shipped file of ``config`` (``<config name>.pt``) came from, or None
    when nothing is shipped for it."""
    rec = manifest(weights_dir).get(f"{Path(config).stem}.pt")
    return None if rec is None else int(rec["seed"])


def ship(choice: dict[str, Any], weights_dir: str | Path | None = None) -> Path:
    """Copy the chosen ``best.pt`` of a choice (:func:`choose`) to ``<weights>/<config name>.pt``
    (atomically) and record it in the manifest; returns the file written."""
    from heronav.layouts.cache import file_digest

    if choice["chosen"] is None:
        raise ValueError(f"{choice['config']}: no seed has a best.pt, nothing to ship")
    dest_dir = Path(weights_dir or _weights_dir())
    dest = dest_dir / f"{Path(choice['config']).stem}.pt"
    with atomic_file(dest, "wb") as f, open(choice["checkpoint"], "rb") as src:
        shutil.copyfileobj(src, f)
    records = manifest(dest_dir)
    seed = str(choice["chosen"])
    records[dest.name] = {
        "config": Path(choice["config"]).as_posix(),
        "seed": int(choice["chosen"]),
        "rule": choice["rule"],
        "validation": choice["scores"][seed],
        "sha256": file_digest(dest),
    }
    write_atomic(dest_dir / MANIFEST, json.dumps(dict(sorted(records.items())), indent=1) + "\n")
    return dest


__all__ = [
    "CHOICE_EPISODES",
    "CHOICE_FIRST",
    "MANIFEST",
    "RULE",
    "choice_path",
    "choose",
    "chosen_seed",
    "manifest",
    "read_choice",
    "ship",
    "shipped_seed",
    "validation_score",
]
