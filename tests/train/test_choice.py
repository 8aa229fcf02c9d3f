"""The shipped slot's seed, chosen on validation episodes only: the rule, the choice file, its
cache, shipping into a weights directory, and the tables' mark on the chosen seed."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from test_sweep import _configs  # the sweep test's tiny configs (tests/train)

import heronav.bench.runners as runners
from heronav.bench.methods import methods
from heronav.train import choice
from heronav.train.sweep import plan, sweep


def _score(sr: float, ar: float) -> dict:
    return {"sr": sr, "ar": ar}


def test_rule_takes_the_highest_sr_then_ar_then_the_lowest_seed():
    assert choice.chosen_seed({0: _score(0.8, 0.1), 1: _score(0.9, 0.0), 2: None}) == 1
    assert choice.chosen_seed({0: _score(0.9, 0.1), 1: _score(0.9, 0.3), 2: _score(0.9, 0.2)}) == 1
    assert choice.chosen_seed({2: _score(0.9, 0.3), 1: _score(0.9, 0.3)}) == 1
    assert choice.chosen_seed({0: None, 1: None}) is None


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    """Two seeds of the sweep test's tiny HERO config, trained (a few seconds each)."""
    root = tmp_path_factory.mktemp("choice")
    path = Path(_configs(root)[0])
    sweep(plan([str(path)], [0, 1], root / "runs"), echo=lambda *a: None)
    return path, root / "runs"


def test_choose_writes_every_seed_and_the_rule_and_caches_the_scores(two_runs, monkeypatch):
    config, out = two_runs
    lines = []
    got = choice.choose(str(config), [0, 1, 2], out, episodes=6, first=200, echo=lines.append)
    assert got == json.loads(choice.choice_path(out, config).read_text())
    assert got["scores"]["2"] is None  # no run: listed, takes no part
    scores = {int(s): v for s, v in got["scores"].items()}
    assert got["chosen"] == choice.chosen_seed(scores)
    assert got["chosen"] in (0, 1)
    assert "200..205" in got["rule"]
    assert all(scores[s]["episodes"] == 6 for s in (0, 1))
    assert any("no best.pt" in ln for ln in lines)
    # a second call reads the kept scores: nothing is evaluated again
    monkeypatch.setattr(runners, "run_episodes", lambda *a, **k: pytest.fail("re-evaluated"))
    assert choice.choose(str(config), [0, 1, 2], out, episodes=6, echo=lines.append) == got
    # other episodes are another score
    with pytest.raises(pytest.fail.Exception):
        choice.choose(str(config), [0, 1], out, episodes=7, echo=lines.append)


def test_scores_come_from_validation_episodes_only(two_runs, monkeypatch):
    config, out = two_runs
    seen = []

    def spy(method, cfg, split, start, n, **kw):
        seen.append((split, start, n))
        raise RuntimeError("stop")

    monkeypatch.setattr(runners, "run_episodes", spy)
    with pytest.raises(RuntimeError):
        choice.validation_score(config, out / f"{config.stem}-s0", episodes=9, first=300)
    assert seen == [("val", 300, 9)]


def test_ship_copies_the_chosen_checkpoint_and_records_it(two_runs, tmp_path):
    config, out = two_runs
    got = choice.choose(str(config), [0, 1], out, episodes=6, echo=lambda *a: None)
    dest = choice.ship(got, tmp_path)
    assert dest == tmp_path / f"{config.stem}.pt"
    assert dest.read_bytes() == (out / f"{config.stem}-s{got['chosen']}" / "best.pt").read_bytes()
    rec = choice.manifest(tmp_path)[dest.name]
    assert rec["seed"] == got["chosen"] and rec["validation"] == got["scores"][str(got["chosen"])]
    assert choice.shipped_seed(config, tmp_path) == got["chosen"]
    assert not list(tmp_path.glob("*.tmp*"))
    with pytest.raises(ValueError, match="nothing to ship"):
        choice.ship({**got, "chosen": None}, tmp_path)


def test_tables_mark_the_chosen_seed(tmp_path):
    """With a choice file under the runs directory, the tables mark that seed (and only it)."""
    runs = tmp_path / "runs"
    for s in (0, 1):
        (runs / f"rgl-crowd-s{s}").mkdir(parents=True)
        (runs / f"rgl-crowd-s{s}" / "best.pt").write_bytes(b"")
    choice.choice_path(runs, "rgl-crowd").write_text(json.dumps({"chosen": 1}))
    rgl = next(m for m in methods("crowd", table=1, runs_dir=runs) if m.config == "rgl-crowd")
    assert [(r.seed, r.chosen, r.seed_label) for r in rgl.runs if r.spec] == [
        (0, False, "0"),
        (1, True, "1*"),
    ]
    # without a choice file: the shipped model's seed (the weights' manifest)
    hero = next(m for m in methods("crowd", table=1, runs_dir=runs) if m.config == "hero-l-crowd")
    shipped = choice.shipped_seed("hero-l-crowd")
    assert [r.seed for r in hero.runs if r.chosen] == [shipped]


def test_a_corrupt_choice_file_is_an_error_naming_it(tmp_path):
    choice.choice_path(tmp_path, "rgl-crowd").write_text("{not json")
    with pytest.raises(ValueError, match="rgl-crowd-choice.json"):
        choice.read_choice(tmp_path, "rgl-crowd")


def test_sweep_choose_and_ship_from_the_command_line(two_runs, tmp_path, monkeypatch, capsys):
    from heronav.cli import main

    config, out = two_runs
    monkeypatch.setattr(choice, "_weights_dir", lambda: tmp_path)
    code = main(["sweep", "--config", str(config), "--seeds", "0", "1", "--out", str(out),
                 "--choose", "--choose-episodes", "6", "--ship"])  # fmt: skip
    assert code == 0
    printed = capsys.readouterr().out
    picked = json.loads(choice.choice_path(out, config).read_text())
    assert f"chosen seed {picked['chosen']}" in printed
    assert f"shipped {tmp_path / (config.stem + '.pt')}" in printed
    assert choice.shipped_seed(config, tmp_path) == picked["chosen"]
