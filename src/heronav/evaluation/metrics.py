"""Per-episode rows and the result table (DESIGN.md "Reward, outcome, metrics"; paper 6.1).

Rows accumulate from the env's per-step ``info``; the table (SR, CO, CP, timeout, AS, AR and the
extra columns) is computed from rows only, so it can be recomputed from a CSV.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from heronav.sim import OUTCOMES

ROW_KEYS: tuple[str, ...] = (
    "episode",
    "seed",
    "layout",
    "n_humans",
    "outcome",
    "steps",
    "time_s",
    "path_length_m",
    "return",
    "discounted_return",
    "min_dist_m",
    "discomfort_steps",
    "intrusion_steps",
    "jerk_mean",
)
"""Columns of the per-episode CSV."""


def wilson_interval(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval (95% by default) of a binomial proportion."""
    if n == 0:
        return (float("nan"), float("nan"))
    p = successes / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, centre - half), min(1.0, centre + half))


def discounted_return(
    rewards: Sequence[float] | np.ndarray, gamma: float, dt_s: float, v_pref: float
) -> float:
    """``sum_t gamma^(t dt v_p) r_t`` with ``t = 0, 1, ...`` (CrowdNav's "total reward", the
    AR metric)."""
    r = np.asarray(rewards, dtype=np.float64)
    return float(np.sum(gamma ** (np.arange(r.size) * dt_s * v_pref) * r))


class EpisodeAccumulator:
    """Accumulates one episode's row from per-step ``info`` values.

    Args:
        gamma, dt_s, v_pref: for the discounted return ``sum_t gamma^(t dt v_p) r_t``.
    """

    def __init__(self, gamma: float, dt_s: float, v_pref: float) -> None:
        self.gamma, self.dt_s, self.v_pref = gamma, dt_s, v_pref
        self.rewards: list[float] = []
        self.path = 0.0
        self.min_dist = math.inf
        self.discomfort = 0
        self.intrusion = 0
        self.jerk: list[float] = []
        self.outcome = 0

    def add(self, info: dict[str, Any]) -> None:
        """One step's info (the env's ``info`` keys)."""
        self.rewards.append(float(info["reward"]))
        self.path += float(info["path_m"])
        if int(info["n_humans"]) > 0:
            self.min_dist = min(self.min_dist, float(info["d_min"]))
        self.discomfort += bool(info["discomfort"])
        self.intrusion += bool(info["intrusion"])
        if int(info["step"]) >= 2:
            self.jerk.append(float(info["jerk"]))
        self.outcome = int(info["outcome"])

    def row(self, **meta: Any) -> dict[str, Any]:
        """The episode's row (``meta``: episode, seed, layout, n_humans)."""
        r = np.asarray(self.rewards)
        disc = discounted_return(r, self.gamma, self.dt_s, self.v_pref)
        out = {k: meta.get(k, "") for k in ("episode", "seed", "layout", "n_humans")}
        out.update(
            outcome=OUTCOMES[self.outcome],
            steps=len(self.rewards),
            time_s=len(self.rewards) * self.dt_s,
            path_length_m=self.path,
            **{"return": float(r.sum())},
            discounted_return=disc,
            min_dist_m=self.min_dist,
            discomfort_steps=self.discomfort,
            intrusion_steps=self.intrusion,
            jerk_mean=float(np.mean(self.jerk)) if self.jerk else 0.0,
        )
        return out


def summarize(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The table of a list of rows.

    SR, CO (obstacle collisions), CP (pedestrian collisions), timeout: shares of episodes;
    ``sr_low``/``sr_high``: Wilson 95% interval. AS: mean steps of the successful episodes (as
    CrowdNav's navigation time). AR: mean discounted return (CrowdNav's "total reward",
    DESIGN.md); ``return``: the undiscounted mean. Path length over successes; minimum distance
    the mean per-episode minimum (episodes with pedestrians); discomfort and intrusion shares of
    all steps; jerk the mean per-episode mean.
    """
    n = len(rows)
    out: dict[str, Any] = {"episodes": n}
    oc = [r["outcome"] for r in rows]
    succ = sum(o == "success" for o in oc)
    out["sr"] = succ / n if n else float("nan")
    out["sr_low"], out["sr_high"] = wilson_interval(succ, n)
    out["co"] = sum(o == "collision_obstacle" for o in oc) / n if n else float("nan")
    out["cp"] = sum(o == "collision_human" for o in oc) / n if n else float("nan")
    out["timeout"] = sum(o == "timeout" for o in oc) / n if n else float("nan")
    s_rows = [r for r in rows if r["outcome"] == "success"]
    out["as"] = float(np.mean([r["steps"] for r in s_rows])) if s_rows else float("nan")
    out["ar"] = float(np.mean([r["discounted_return"] for r in rows])) if n else float("nan")
    out["return"] = float(np.mean([r["return"] for r in rows])) if n else float("nan")
    out["path_length_m"] = (
        float(np.mean([r["path_length_m"] for r in s_rows])) if s_rows else float("nan")
    )
    md = [r["min_dist_m"] for r in rows if math.isfinite(float(r["min_dist_m"]))]
    out["min_dist_m"] = float(np.mean(md)) if md else float("nan")
    steps = sum(int(r["steps"]) for r in rows)
    out["discomfort"] = sum(int(r["discomfort_steps"]) for r in rows) / steps if steps else 0.0
    out["intrusion"] = sum(int(r["intrusion_steps"]) for r in rows) / steps if steps else 0.0
    out["jerk"] = float(np.mean([r["jerk_mean"] for r in rows])) if n else float("nan")
    return out


TABLE_COLUMNS: tuple[tuple[str, str], ...] = (
    ("SR", "sr"),
    ("CO", "co"),
    ("CP", "cp"),
    ("timeout", "timeout"),
    ("AS", "as"),
    ("AR", "ar"),
    ("return", "return"),
    ("path m", "path_length_m"),
    ("min dist m", "min_dist_m"),
    ("discomfort", "discomfort"),
    ("intrusion", "intrusion"),
    ("jerk", "jerk"),
)


def format_table(summary: dict[str, Any], title: str = "") -> str:
    """A plain-text table of a summary (one row), with the SR interval."""
    heads = [h for h, _ in TABLE_COLUMNS]
    vals = [f"{summary[k]:.3f}" for _, k in TABLE_COLUMNS]
    widths = [max(len(h), len(v)) for h, v in zip(heads, vals, strict=True)]
    lines = []
    if title:
        lines.append(title)
    lines.append("  ".join(h.rjust(w) for h, w in zip(heads, widths, strict=True)))
    lines.append("  ".join(v.rjust(w) for v, w in zip(vals, widths, strict=True)))
    lines.append(
        f"episodes {summary['episodes']}, SR 95% Wilson interval "
        f"[{summary['sr_low']:.3f}, {summary['sr_high']:.3f}]"
    )
    return "\n".join(lines)


def write_rows(rows: Sequence[dict[str, Any]], path: str | Path) -> Path:
    """Write rows to CSV (``ROW_KEYS`` columns)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    with p.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(ROW_KEYS))
        w.writeheader()
        for r in rows:
            w.writerow({k: r[k] for k in ROW_KEYS})
    return p


def read_rows(path: str | Path) -> list[dict[str, Any]]:
    """Read rows written by :func:`write_rows` (numbers parsed)."""
    out = []
    with Path(path).open() as f:
        for r in csv.DictReader(f):
            row: dict[str, Any] = dict(r)
            for k in ROW_KEYS:
                if k in ("outcome", "layout"):
                    continue
                v = row[k]
                row[k] = float(v) if v not in ("", None) else float("nan")
            out.append(row)
    return out
