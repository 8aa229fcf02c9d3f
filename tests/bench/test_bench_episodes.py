"""An evaluation episode is the same whichever run it is in: the rows of a run that starts at
episode K equal those of a run from 0, and ``heronav render --seed K`` records episode K."""

from __future__ import annotations

import csv

from heronav.cli import main
from heronav.evaluation import evaluate
from heronav.evaluation.seeds import episode_seeds
from heronav.policies import OrcaStar
from heronav.sim import EnvConfig

CFG = EnvConfig().replace(scenario={"n_humans": 3, "split": "test", "max_layouts": 5})


def test_a_run_from_episode_k_repeats_those_rows_of_a_run_from_0():
    full = evaluate(OrcaStar(), CFG, episode_seeds("test", 5), n_env=2)
    part = evaluate(OrcaStar(), CFG, episode_seeds("test", 2, 3), n_env=1, first_episode=3)
    assert [r["episode"] for r in part] == [3, 4]
    assert len({r["layout"] for r in full}) == 5  # episodes take different layouts
    for a, b in zip(full[3:], part, strict=True):
        assert a == b


def test_render_records_the_eval_episode_of_its_index(tmp_path, capsys):
    cfg = tmp_path / "env.yaml"
    CFG.to_yaml(cfg)
    assert main(["eval", "--policy", "orca", "--config", str(cfg), "--episodes", "3",
                 "--out", str(tmp_path / "ev"), "--json"]) == 0  # fmt: skip
    rows = list(csv.DictReader((tmp_path / "ev" / "episodes.csv").read_text().splitlines()))
    capsys.readouterr()
    assert main(["render", "--policy", "orca", "--config", str(cfg), "--seed", "2",
                 "--out", str(tmp_path / "ep.gif")]) == 0  # fmt: skip
    out = capsys.readouterr().out
    assert f"({rows[2]['steps']} steps, {rows[2]['outcome']})" in out


def test_validation_seeds_run_in_the_validation_layouts(tmp_path, capsys):
    """Choosing checkpoints (``--seeds val``) must not see the test layouts."""
    import yaml

    cases = [
        ([], "test"),
        (["--seeds", "val"], "val"),
        (["--seeds", "val", "--split", "train"], "train"),
    ]
    for extra, split in cases:
        out = tmp_path / split
        args = ["eval", "--policy", "orca", "--scenario", "crowd+env", "--humans", "1",
                "--episodes", "1", "--out", str(out), "--json", *extra]  # fmt: skip
        assert main(args) == 0
        cfg = yaml.safe_load((out / "config.yaml").read_text())
        assert cfg["scenario"]["split"] == split
    capsys.readouterr()
