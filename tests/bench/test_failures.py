"""``heronav bench failures``: causes of failed episodes, split by the ceiling's outcome."""

from __future__ import annotations

import csv

import pytest

from heronav.bench import cells, failures
from heronav.bench.methods import Method, Run
from heronav.bench.protocol import Cell, cell_config
from heronav.bench.runners import MethodSpec
from heronav.bench.tables import RunResult
from heronav.cli import main


def _row(ep: int, outcome: str, steps: int = 50, path: float = 10.0, layout: str = "a") -> dict:
    return {"episode": ep, "outcome": outcome, "steps": steps, "path_length_m": path,
            "layout": layout}  # fmt: skip


def test_causes_follow_the_outcome_and_the_distance_covered():
    cfg = cell_config(Cell("crowd+env", 0.2))
    dt, v = cfg.dt_s, cfg.robot.v_pref
    reach = 50 * dt * v
    assert failures.cause(_row(0, "success"), dt, v) is None
    assert failures.cause(_row(0, "collision_human"), dt, v) == "collision (pedestrian)"
    assert failures.cause(_row(0, "collision_obstacle"), dt, v) == "collision (obstacle)"
    stalled = _row(0, "timeout", path=0.2 * reach)
    moving = _row(0, "timeout", path=0.3 * reach)
    assert failures.cause(stalled, dt, v) == "timeout, stalled"
    assert failures.cause(moving, dt, v) == "timeout, moving"


def test_breakdown_splits_by_the_ceiling_in_the_same_episode():
    cell = Cell("crowd+env", 0.2)
    hero = Method("HERO", "k", True, (Run(1, MethodSpec("orca"), chosen=True),))
    ceil = Method("ceiling", "", False, (Run(None, MethodSpec("clairvoyant")),))
    rows = [
        _row(0, "success"),
        _row(1, "collision_human", layout="b"),
        _row(2, "collision_human", layout="b"),
        _row(3, "timeout", path=0.5),
        _row(4, "collision_obstacle"),
    ]
    ceil_rows = [_row(k, "success" if k != 2 else "collision_human") for k in range(5)]
    results = [
        RunResult(1, cell, hero, hero.runs[0], rows=rows),
        RunResult(1, cell, ceil, ceil.runs[0], rows=ceil_rows),
    ]
    (rec,) = failures.breakdown(results)
    assert (rec["method"], rec["seed"], rec["episodes"], rec["failures"]) == ("HERO-k", "1*", 5, 4)
    ped = rec["causes"]["collision (pedestrian)"]
    assert (ped["n"], ped["reachable"], ped["ceiling fails"]) == (2, 1, 1)
    assert ped["layouts"].most_common(1) == [("b", 2)]
    assert ped["examples"] == {"reachable": [1], "ceiling fails": [2]}
    assert rec["causes"]["timeout, stalled"]["n"] == 1
    assert "timeout, moving" not in rec["causes"]
    md = failures.markdown([rec])
    assert "| collision (pedestrian) | 2 | 1 | 1 | b (2) | 1 |" in md
    # without the ceiling's rows: no split, said so
    (alone,) = failures.breakdown(results[:1])
    assert alone["ceiling"] is False
    assert "No ceiling rows" in failures.markdown([alone])


@pytest.fixture
def bench_cache(tmp_path, monkeypatch):
    d = tmp_path / "bench-cache"
    monkeypatch.setattr(cells, "cells_dir", lambda: d)
    return d


def test_the_command_writes_the_split_of_the_dataset_cell(bench_cache, tmp_path, capsys):
    out = tmp_path / "f"
    code = main(["bench", "failures", "--table", "3", "--episodes", "3", "--methods", "ORCA*",
                 "--out", str(out)])  # fmt: skip
    assert code == 0
    printed = capsys.readouterr().out
    assert "### ORCA*-k:" in printed and "## dataset" in printed
    rows = list(csv.DictReader((out / "failures.csv").open()))
    assert all(r["method"] == "ORCA*-k" and r["cell"] == "dataset" for r in rows)
    assert (out / "failures.md").read_text() in printed
