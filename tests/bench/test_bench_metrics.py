"""Metrics on hand-made episodes, the Wilson interval, seeds, and the eval CLI."""

from __future__ import annotations

import argparse
import json

import pytest

from heronav.bench.cli import register
from heronav.evaluation import (
    EpisodeAccumulator,
    episode_seeds,
    read_rows,
    summarize,
    wilson_interval,
    write_rows,
)


def _info(step, reward, d_min=1.0, outcome=0, path=0.25, jerk=0.0, disc=False, intr=False):
    return {
        "step": step,
        "reward": reward,
        "d_min": d_min,
        "outcome": outcome,
        "path_m": path,
        "jerk": jerk,
        "discomfort": disc,
        "intrusion": intr,
        "n_humans": 5,
    }


def _episode(outcome_code, steps, last_reward):
    acc = EpisodeAccumulator(0.9, 0.25, 1.0)
    for t in range(1, steps):
        acc.add(_info(t, -0.005 * t, d_min=0.3 if t == 2 else 1.0, disc=t == 2, jerk=2.0))
    acc.add(_info(steps, last_reward, outcome=outcome_code, d_min=0.8, jerk=4.0))
    return acc.row(episode=0, seed=1, layout="open", n_humans=5)


def test_episode_row_from_hand_made_steps():
    row = _episode(1, 3, 5.0)
    assert row["outcome"] == "success" and row["steps"] == 3 and row["time_s"] == 0.75
    assert row["return"] == pytest.approx(-0.005 - 0.01 + 5.0)
    assert row["discounted_return"] == pytest.approx(-0.005 - 0.01 * 0.9**0.25 + 5 * 0.9**0.5)
    assert row["path_length_m"] == pytest.approx(0.75)
    assert row["min_dist_m"] == 0.3 and row["discomfort_steps"] == 1
    assert row["jerk_mean"] == pytest.approx(3.0)  # steps 2 and 3


def test_summary_shares_as_ar_and_interval():
    rows = [_episode(1, 3, 5.0), _episode(1, 5, 5.0), _episode(2, 4, -0.5), _episode(4, 50, -0.25)]
    s = summarize(rows)
    assert (s["sr"], s["cp"], s["co"], s["timeout"]) == (0.5, 0.25, 0.0, 0.25)
    assert s["as"] == 4.0  # successes only
    assert s["ar"] == pytest.approx(sum(r["discounted_return"] for r in rows) / 4)
    assert (s["sr_low"], s["sr_high"]) == wilson_interval(2, 4)


def test_wilson_interval_known_values():
    lo, hi = wilson_interval(43, 100)
    assert lo == pytest.approx(0.3373, abs=1e-3) and hi == pytest.approx(0.5279, abs=1e-3)
    assert wilson_interval(0, 10)[0] == 0.0


def test_rows_csv_round_trip(tmp_path):
    rows = [_episode(1, 3, 5.0), _episode(3, 7, -0.25)]
    back = read_rows(write_rows(rows, tmp_path / "e.csv"))
    assert summarize(back)["sr"] == summarize(rows)["sr"]
    assert back[1]["outcome"] == "collision_obstacle"


def test_seed_lists_are_fixed_and_disjoint():
    assert episode_seeds("test", 3) == [2_000_000, 2_000_001, 2_000_002]
    assert set(episode_seeds("train", 1000)).isdisjoint(episode_seeds("test", 1000))
    assert set(episode_seeds("val", 1000)).isdisjoint(episode_seeds("test", 1000))


def test_eval_cli_json_and_outputs(tmp_path, capsys):
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    args = parser.parse_args(
        [
            "eval",
            "--policy",
            "orca",
            "--scenario",
            "crowd",
            "--episodes",
            "8",
            "--json",
            "--out",
            str(tmp_path),
        ]  # fmt: skip
    )
    assert args.func(args) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert {"sr", "co", "cp", "timeout", "as", "ar", "episodes"} <= set(out)
    assert out["episodes"] == 8 and out["co"] == 0.0
    assert out["sr"] + out["cp"] + out["timeout"] == pytest.approx(1.0)
    assert len(read_rows(tmp_path / "episodes.csv")) == 8
    assert (tmp_path / "config.yaml").exists()


def test_eval_cli_validation_seeds(tmp_path, capsys):
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    args = parser.parse_args(
        ["eval", "--policy", "orca", "--episodes", "3", "--seeds", "val", "--seed", "200",
         "--json", "--out", str(tmp_path)]
    )  # fmt: skip
    assert args.func(args) == 0
    seeds = [int(r["seed"]) for r in read_rows(tmp_path / "episodes.csv")]
    assert seeds == episode_seeds("val", 3, 200) == [1_000_200, 1_000_201, 1_000_202]


def test_eval_cli_crowd_cap_per_free_floor(tmp_path, capsys):
    from heronav.layouts import load_layout

    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    base = ["eval", "--policy", "orca", "--scenario", "crowd+env", "--episodes", "4",
            "--humans", "10", "--json"]  # fmt: skip
    for extra, name in (([], "capped"), (["--humans-per-m2", "0"], "exact")):
        args = parser.parse_args([*base, *extra, "--out", str(tmp_path / name)])
        assert args.func(args) == 0
    capped = read_rows(tmp_path / "capped" / "episodes.csv")
    exact = read_rows(tmp_path / "exact" / "episodes.csv")
    for r in capped:
        area = load_layout(r["layout"]).free_area_m2
        assert int(r["n_humans"]) == min(10, round(0.2 * area))
    # The first test layouts are large enough for 10 in the exact run, not all when capped.
    assert [int(r["n_humans"]) for r in exact] == [10] * 4
    assert any(int(r["n_humans"]) < 10 for r in capped)
