import argparse
import json

import pytest

import heronav.cli
from heronav.predict import cli as predict_cli


def _run(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="heronav")
    sub = parser.add_subparsers(dest="command")
    predict_cli.register(sub)
    args = parser.parse_args(argv)
    return args.func(args)


def test_train_then_eval_json(tmp_path, capsys):
    cfg = tmp_path / "tiny.yaml"
    cfg.write_text("epochs: 1\nmodel:\n  hidden: 8\n  head_hidden: 16\n")
    out = tmp_path / "runs"
    assert _run(["predict", "train", "--test-scene", "hotel", "--config", str(cfg),
                 "--out", str(out), "--no-progress"]) == 0  # fmt: skip
    run = out / "eth_ucy" / "hotel"
    assert (run / "best.pt").exists() and (run / "last.pt").exists()
    assert (run / "config.yaml").read_text().startswith("epochs: 1")
    capsys.readouterr()
    weights = str(out / "eth_ucy")
    assert _run(["predict", "eval", "--test-scene", "hotel", "--samples", "5", "--json",
                 "--weights", weights]) == 0  # fmt: skip
    res = json.loads(capsys.readouterr().out)
    assert set(res) >= {"ade", "fde", "scenes"} and set(res["scenes"]) == {"hotel"}
    hotel = res["scenes"]["hotel"]
    assert hotel["windows"] == 301 and hotel["pedestrians"] == 1053
    assert res["ade"] == pytest.approx(hotel["ade"]) and 0 < res["ade"] < 1.0
    assert res["samples"] == 5 and 0 < hotel["ade_cv"] < 1.0
    assert _run(["predict", "eval", "--test-scene", "hotel", "--samples", "5",
                 "--weights", weights]) == 0  # fmt: skip
    table = capsys.readouterr().out
    assert "best-of-5" in table and "average" in table and "hotel" in table


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["predict", "eval", "--test-scene", "zara3"], "unknown scene 'zara3'"),
        (["predict", "eval", "--dataset", "sim", "--test-scene", "eth"], "unknown scene 'eth'"),
        (["predict", "train", "--dataset", "sdd"], "unknown dataset 'sdd'"),
    ],
)
def test_bad_arguments_exit_2_with_message(argv, message, capsys):
    assert _run(argv) == 2
    assert message in capsys.readouterr().err


def test_registers_in_the_heronav_cli(monkeypatch, capsys):
    monkeypatch.setattr(heronav.cli, "SUBCOMMANDS", ("heronav.predict.cli",))
    assert heronav.cli.main(["predict"]) == 0
    assert "train" in capsys.readouterr().out
