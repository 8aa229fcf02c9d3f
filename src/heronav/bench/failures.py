"""``heronav bench failures``: where a method loses its episodes, against the clairvoyant robot.

For every computed run of the tables' cells (:func:`heronav.bench.tables.compute`: the same
rows, from the same results cache) each failed episode gets a cause from its row, and is split
by whether the clairvoyant ceiling succeeds in the same episode (reachable) or not:

- ``collision (pedestrian)`` and ``collision (obstacle)``: the outcome;
- ``timeout, stalled``: the robot covered less than :data:`STALL_SHARE` of the distance it
  could have (``steps * dt * v_p``): it waited, or shuffled in place, most of the episode;
- ``timeout, moving``: it kept going but did not arrive (detours, circling).

Besides the counts, each cause lists the layouts (or scenes) with the most such episodes and
the first episode indices, which ``heronav render --seed K`` (and ``heronav eval --seed K
--episodes 1``) replay in the same cell. Written as ``failures.md`` and ``failures.csv``.
"""

from __future__ import annotations

import csv
import io
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from heronav.bench.protocol import cell_config
from heronav.common.files import write_atomic

STALL_SHARE: float = 0.25
"""A timeout is *stalled* when the path is shorter than this share of ``steps * dt * v_p``."""

CAUSES: tuple[str, ...] = (
    "collision (pedestrian)",
    "collision (obstacle)",
    "timeout, stalled",
    "timeout, moving",
)
"""The causes of a failed episode, in table order."""

EXAMPLES: int = 5
"""Episode indices listed per cause and ceiling outcome."""


def cause(row: dict[str, Any], dt_s: float, v_pref: float) -> str | None:
    """The cause of an episode's failure (:data:`CAUSES`), None for a success."""
    out = row["outcome"]
    if out == "success":
        return None
    if out == "collision_human":
        return CAUSES[0]
    if out == "collision_obstacle":
        return CAUSES[1]
    reach = int(row["steps"]) * dt_s * v_pref
    return CAUSES[2] if float(row["path_length_m"]) < STALL_SHARE * reach else CAUSES[3]


def where(row: dict[str, Any], cell: Any) -> str:
    """The layout of an episode's row, or its recording's scene in the ``dataset`` cell."""
    from heronav.bench.tables import episode_scene

    return episode_scene(row["episode"]) if cell.setting == "dataset" else str(row["layout"])


def breakdown(results: Sequence[Any]) -> list[dict[str, Any]]:
    """One record per (cell, run) with rows, the ceiling excluded: episodes, failures by cause
    and by the ceiling's outcome in the same episode (``reachable``: it succeeds there), the
    layouts with most failures of each cause, and example episodes."""
    ceilings = {r.cell.label: r for r in results if r.method.name == "ceiling" and r.rows}
    out = []
    for r in results:
        if not r.rows or r.method.name == "ceiling":
            continue
        cfg = cell_config(r.cell)
        ceiling = ceilings.get(r.cell.label)
        ceil_ok = None
        if ceiling is not None:
            ceil_ok = {int(c["episode"]): c["outcome"] == "success" for c in ceiling.rows}
        by: dict[str, dict[str, Any]] = {}
        for row in r.rows:
            c = cause(row, cfg.dt_s, cfg.robot.v_pref)
            if c is None:
                continue
            ep = int(row["episode"])
            side = "-" if ceil_ok is None or ep not in ceil_ok else (
                "reachable" if ceil_ok[ep] else "ceiling fails"
            )  # fmt: skip
            d = by.setdefault(c, {"n": 0, "reachable": 0, "ceiling fails": 0, "-": 0,
                                  "layouts": Counter(), "examples": {}})  # fmt: skip
            d["n"] += 1
            d[side] += 1
            d["layouts"][where(row, r.cell)] += 1
            ex = d["examples"].setdefault(side, [])
            if len(ex) < EXAMPLES:
                ex.append(ep)
        out.append(
            {
                "cell": r.cell.label,
                "method": r.method.label,
                "seed": r.run.seed_label,
                "episodes": len(r.rows),
                "failures": sum(d["n"] for d in by.values()),
                "ceiling": ceil_ok is not None,
                "causes": by,
            }
        )
    return out


def markdown(records: Sequence[dict[str, Any]]) -> str:
    """``failures.md``: per cell and run, the causes against the ceiling."""
    lines = [
        "# Failures by cause, against the clairvoyant robot",
        "",
        "Reachable: the clairvoyant robot succeeds in the same episode. Stalled timeout: the "
        f"path is shorter than {STALL_SHARE:g} of steps x dt x v_p. Episodes are the cell's "
        "indices (`heronav eval --seed K --episodes 1` and `heronav render --seed K` replay one).",
    ]
    cell = None
    for rec in records:
        if rec["cell"] != cell:
            cell = rec["cell"]
            lines += ["", f"## {cell}"]
        seed = f" seed {rec['seed']}" if rec["seed"] else ""
        lines += [
            "",
            f"### {rec['method']}{seed}: {rec['failures']} failures of {rec['episodes']}",
            "",
            "| cause | episodes | reachable | ceiling fails | most in | reachable examples |",
            "|---|---|---|---|---|---|",
        ]
        for c in CAUSES:
            d = rec["causes"].get(c)
            if d is None:
                continue
            top = ", ".join(f"{k} ({v})" for k, v in d["layouts"].most_common(3))
            reach = "" if not rec["ceiling"] else str(d["reachable"])
            fails = "" if not rec["ceiling"] else str(d["ceiling fails"])
            ex = " ".join(str(e) for e in d["examples"].get("reachable", []))
            lines.append(f"| {c} | {d['n']} | {reach} | {fails} | {top} | {ex} |")
        if not rec["ceiling"]:
            lines.append("")
            lines.append("No ceiling rows for this cell (add `ceiling` to `--methods`).")
    return "\n".join(lines) + "\n"


CSV_COLUMNS = ("cell", "method", "seed", "episodes", "cause", "failures", "reachable",
               "ceiling_fails", "examples")  # fmt: skip


def write(records: Sequence[dict[str, Any]], out: str | Path) -> list[Path]:
    """Write ``failures.md`` and ``failures.csv`` into ``out``; returns the paths."""
    out = Path(out)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for rec in records:
        for c in CAUSES:
            d = rec["causes"].get(c)
            if d is None:
                continue
            ex = " ".join(str(e) for side in ("reachable", "ceiling fails", "-")
                          for e in d["examples"].get(side, []))  # fmt: skip
            w.writerow([rec["cell"], rec["method"], rec["seed"], rec["episodes"], c, d["n"],
                        d["reachable"] if rec["ceiling"] else "",
                        d["ceiling fails"] if rec["ceiling"] else "", ex])  # fmt: skip
    return [
        write_atomic(out / "failures.md", markdown(records)),
        write_atomic(out / "failures.csv", buf.getvalue()),
    ]


__all__ = ["CAUSES", "STALL_SHARE", "breakdown", "cause", "markdown", "where", "write"]
