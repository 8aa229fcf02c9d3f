"""Benchmarks (paper section 6.1; DESIGN.md "Benchmark protocol"): fixed seeds, the evaluation
runner, per-episode rows and tables."""

from heronav.bench.metrics import (
    ROW_KEYS,
    EpisodeAccumulator,
    format_table,
    read_rows,
    summarize,
    wilson_interval,
    write_rows,
)
from heronav.bench.runner import evaluate
from heronav.bench.seeds import SEED_BASE, episode_seeds, test_seeds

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
