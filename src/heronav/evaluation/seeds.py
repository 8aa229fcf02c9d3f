"""Fixed, published episode seeds (DESIGN.md "Benchmark protocol").

Episode ``k`` of a split has seed ``BASE[split] + k``. The ranges are disjoint: training uses
seeds below 1,000,000 (and its own generator streams beyond, never these ranges), validation
1,000,000 + k and test 2,000,000 + k, for k < 1,000,000. Crowd+env test episodes also use the
test layouts only (``heronav.layouts.splits()["test"]``), unseen in training.
"""

from __future__ import annotations

SEED_BASE: dict[str, int] = {"train": 0, "val": 1_000_000, "test": 2_000_000}
"""First seed of each split."""
SPLIT_SIZE: int = 1_000_000
"""Seeds per split."""


def episode_seeds(split: str, n: int, start: int = 0) -> list[int]:
    """The seeds of episodes ``start .. start + n - 1`` of ``split``."""
    if split not in SEED_BASE:
        raise ValueError(f"split: {split!r} is not one of {list(SEED_BASE)}")
    if n < 0 or start < 0 or start + n > SPLIT_SIZE:
        raise ValueError(f"episodes {start}..{start + n - 1} outside [0, {SPLIT_SIZE})")
    base = SEED_BASE[split]
    return list(range(base + start, base + start + n))


def test_seeds(n: int) -> list[int]:
    """The first ``n`` test seeds (2,000,000 ...)."""
    return episode_seeds("test", n)
