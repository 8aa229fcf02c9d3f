"""Evaluation (paper section 6.1; DESIGN.md "Benchmark protocol"): fixed seeds, the runner of
a policy over them, per-episode rows, metrics and tables. Training validates through it; the
benchmark commands (:mod:`heronav.bench`) run it."""

from heronav.evaluation.metrics import (
    ROW_KEYS,
    EpisodeAccumulator,
    format_table,
    read_rows,
    summarize,
    wilson_interval,
    write_rows,
)
from heronav.evaluation.runner import evaluate
from heronav.evaluation.seeds import SEED_BASE, episode_seeds, test_seeds

__all__ = [
    "ROW_KEYS",
    "SEED_BASE",
    "EpisodeAccumulator",
    "episode_seeds",
    "evaluate",
    "format_table",
    "read_rows",
    "summarize",
    "test_seeds",
    "wilson_interval",
    "write_rows",
]
