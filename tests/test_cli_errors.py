"""Every ``heronav`` subcommand reports a bad input as one ``error: <what>: <why>`` line on stderr
with exit status 2 (argparse's own errors: a usage line and one error line, status 2);
``--debug`` / ``HERONAV_DEBUG=1`` show the traceback; a bug keeps its traceback.

Each bad input fails before any long computation.
"""

from __future__ import annotations

import argparse

import pytest
import yaml

from heronav.cli import main
from heronav.common import ConfigError, FileFormatError, UserInputError
from heronav.common.errors import (
    command,
    describe,
    is_expected,
    nonnegative_int,
    positive_int,
    run_command,
    user_input,
)


@pytest.fixture(autouse=True)
def _no_debug_and_a_private_cache(monkeypatch, tmp_path_factory):
    monkeypatch.delenv("HERONAV_DEBUG", raising=False)
    monkeypatch.setenv("HERONAV_CACHE", str(tmp_path_factory.mktemp("heronav_cache")))


@pytest.fixture
def files(tmp_path):
    """Bad inputs on disk: YAML of a wrong type, YAML with a syntax error, a truncated torch
    file, a text file that is not an R2V annotation, and names of files that do not exist."""
    f = argparse.Namespace(
        wrong_type=tmp_path / "wrong_type.yaml",
        bad_syntax=tmp_path / "bad_syntax.yaml",
        not_mapping=tmp_path / "list.yaml",
        empty=tmp_path / "empty.yaml",
        truncated=tmp_path / "truncated.pt",
        bad_r2v=tmp_path / "bad_r2v.txt",
        missing_yaml=tmp_path / "missing.yaml",
        missing_pt=tmp_path / "missing.pt",
        missing_npy=tmp_path / "missing.npy",
        png=tmp_path / "out.png",
    )
    f.wrong_type.write_text("scenario:\n  n_humans: five\n")
    f.bad_syntax.write_text("scenario: [1,\n  n_humans: 3\n")
    f.not_mapping.write_text("- 1\n- 2\n")
    f.empty.write_text("")
    f.truncated.write_bytes(b"PK\x03\x04 not a whole zip archive")
    f.bad_r2v.write_text("1\t2\twall\n")
    return f


def _run(argv: list[str], capsys) -> tuple[int, str]:
    """Exit code and stderr of ``heronav ARGV`` (argparse exits through SystemExit)."""
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:
        code = exc.code
    return code, capsys.readouterr().err


def _error_line(err: str, *names: object) -> str:
    """The one stderr line ``error: ...`` that names each of ``names``."""
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("error: "), err
    for name in names:
        assert str(name) in lines[0], (name, lines[0])
    return lines[0]


def _argparse_error(err: str, prog: str, *names: object) -> str:
    """argparse's report: the usage, then one ``PROG: error: ...`` line naming ``names``."""
    lines = err.splitlines()
    assert lines[0].startswith(f"usage: {prog}"), err
    errors = [line for line in lines if ": error: " in line]
    assert errors == [lines[-1]] and lines[-1].startswith(f"{prog}: error: "), err
    for name in names:
        assert str(name) in lines[-1], (name, lines[-1])
    return lines[-1]


# --- one case (or more) per subcommand -------------------------------------------------------


def test_unknown_command(capsys):
    code, err = _run(["navigate"], capsys)
    assert code == 2
    _argparse_error(err, "heronav", "'navigate'")


def test_layouts_list_bad_split(capsys):
    code, err = _run(["layouts", "list", "--split", "holdout"], capsys)
    assert code == 2
    _argparse_error(err, "heronav layouts list", "--split", "'holdout'")


def test_layouts_show_unknown_name(files, capsys):
    code, err = _run(["layouts", "show", "house_1", "--out", files.png], capsys)
    assert code == 2
    _error_line(err, "unknown layout 'house_1'")


def test_layouts_show_bad_r2v_file(files, capsys):
    code, err = _run(["layouts", "show", "--r2v", files.bad_r2v, "--out", files.png], capsys)
    assert code == 2
    _error_line(err, f"{files.bad_r2v.name}: line 1")


def test_layouts_show_missing_semantic_map(files, capsys):
    code, err = _run(
        ["layouts", "show", "--semantic", files.missing_npy, "--out", files.png], capsys
    )
    assert code == 2
    _error_line(err, files.missing_npy)


def test_layouts_show_negative_paths(files, capsys):
    code, err = _run(["layouts", "show", "x", "--paths", "-1", "--out", files.png], capsys)
    assert code == 2
    _argparse_error(err, "heronav layouts show", "--paths", "-1")


def test_layouts_build_cache_zero_workers(capsys):
    code, err = _run(["layouts", "build-cache", "--workers", "0"], capsys)
    assert code == 2
    _argparse_error(err, "heronav layouts build-cache", "--workers", "positive")


def test_predict_train_yaml_syntax_error(files, capsys):
    code, err = _run(["predict", "train", "--config", files.bad_syntax], capsys)
    assert code == 2
    _error_line(err, files.bad_syntax, "invalid YAML", "line 3")


def test_predict_train_wrong_type(files, tmp_path, capsys):
    cfg = tmp_path / "predict.yaml"
    cfg.write_text("epochs: many\n")
    code, err = _run(["predict", "train", "--config", cfg], capsys)
    assert code == 2
    _error_line(err, cfg, "PredictorTrainConfig.epochs", "expected an integer", "'many'")


def test_predict_train_into_a_run_of_another_config(tmp_path, capsys):
    from heronav.predict.config import PredictorTrainConfig

    saved = tmp_path / "runs" / "eth_ucy" / "hotel" / "config.yaml"
    PredictorTrainConfig().to_yaml(saved)
    argv = [
        "predict",
        "train",
        "--test-scene",
        "hotel",
        "--epochs",
        "3",
        "--out",
        tmp_path / "runs",
    ]
    code, err = _run(argv, capsys)
    assert code == 2
    _error_line(err, saved, "different config", "--out")


def test_predict_train_unknown_dataset(capsys):
    code, err = _run(["predict", "train", "--dataset", "sdd"], capsys)
    assert code == 2
    _error_line(err, "unknown dataset 'sdd'", "eth_ucy")


def test_predict_train_zero_epochs(capsys):
    code, err = _run(["predict", "train", "--epochs", "0"], capsys)
    assert code == 2
    _argparse_error(err, "heronav predict train", "--epochs", "0")


def test_predict_eval_corrupt_weights(files, capsys):
    code, err = _run(
        ["predict", "eval", "--test-scene", "hotel", "--weights", files.truncated], capsys
    )
    assert code == 2
    _error_line(err, files.truncated, "not a readable torch file")


def test_predict_eval_missing_weights(files, capsys):
    code, err = _run(
        ["predict", "eval", "--test-scene", "hotel", "--weights", files.missing_pt], capsys
    )
    assert code == 2
    _error_line(err, "--weights", files.missing_pt, "no such file")


def test_predict_eval_unknown_scene(capsys):
    code, err = _run(["predict", "eval", "--test-scene", "zara3"], capsys)
    assert code == 2
    _error_line(err, "unknown scene 'zara3'")


def test_predict_eval_zero_samples(capsys):
    code, err = _run(["predict", "eval", "--samples", "0"], capsys)
    assert code == 2
    _argparse_error(err, "heronav predict eval", "--samples", "0")


@pytest.mark.parametrize("cmd", ["eval", "render"])
def test_eval_and_render_config_wrong_type(cmd, files, capsys):
    json = ["--json"] if cmd == "eval" else []
    code, err = _run([cmd, "--config", files.wrong_type, *json], capsys)
    assert code == 2
    _error_line(err, files.wrong_type, "ScenarioConfig.n_humans", "expected an integer", "'five'")


def test_eval_config_yaml_syntax_error(files, capsys):
    code, err = _run(["eval", "--config", files.bad_syntax, "--json"], capsys)
    assert code == 2
    _error_line(err, files.bad_syntax, "invalid YAML", "line 3, column 1")


def test_eval_config_not_a_mapping(files, capsys):
    code, err = _run(["eval", "--config", files.not_mapping, "--json"], capsys)
    assert code == 2
    _error_line(err, files.not_mapping, "EnvConfig", "expected a mapping")


def test_eval_config_missing(files, capsys):
    code, err = _run(["eval", "--config", files.missing_yaml, "--json"], capsys)
    assert code == 2
    _error_line(err, files.missing_yaml, "no such file")


def test_eval_negative_humans(capsys):
    code, err = _run(["eval", "--humans", "-1", "--json"], capsys)
    assert code == 2
    _argparse_error(err, "heronav eval", "--humans", "-1")


def test_eval_corrupt_checkpoint(files, capsys):
    argv = ["eval", "--policy", "hero", "--checkpoint", files.truncated, "--episodes", "1"]
    code, err = _run([*argv, "--json"], capsys)
    assert code == 2
    _error_line(err, files.truncated, "not a readable torch file")


def test_eval_missing_checkpoint(files, capsys):
    argv = ["eval", "--policy", "hero", "--checkpoint", files.missing_pt, "--episodes", "1"]
    code, err = _run([*argv, "--json"], capsys)
    assert code == 2
    _error_line(err, files.missing_pt, "no such file")


def test_eval_true_futures_without_hero(capsys):
    code, err = _run(["eval", "--true-futures", "--json"], capsys)
    assert code == 2
    _error_line(err, "--true-futures")


def test_eval_negative_episodes(capsys):
    code, err = _run(["eval", "--episodes", "-3", "--json"], capsys)
    assert code == 2
    _argparse_error(err, "heronav eval", "--episodes", "-3")


def test_eval_crowd_that_cannot_fit(tmp_path, capsys):
    from heronav.sim import crowd_preset

    cfg = tmp_path / "tiny.yaml"
    crowd_preset(8).replace(scenario={"circle_radius_m": 0.5}).to_yaml(cfg)
    code, err = _run(["eval", "--config", cfg, "--episodes", "1", "--json"], capsys)
    assert code == 2
    _error_line(err, "n_humans", "no room for 8 humans")


def test_eval_checkpoint_of_another_format(tmp_path, capsys):
    from heronav.common.checkpoints import save_torch

    other = tmp_path / "predictor.pt"
    save_torch({"config": {}, "state_dict": {}}, other)
    argv = ["eval", "--policy", "hero", "--checkpoint", other, "--episodes", "1", "--json"]
    code, err = _run(argv, capsys)
    assert code == 2
    _error_line(err, other, "not a HERO checkpoint")


def test_render_missing_checkpoint(files, capsys):
    code, err = _run(["render", "--policy", "hero", "--checkpoint", files.missing_pt], capsys)
    assert code == 2
    _error_line(err, files.missing_pt, "no such file")


def test_render_true_futures(capsys):
    code, err = _run(["render", "--true-futures"], capsys)
    assert code == 2
    _error_line(err, "--true-futures", "heronav eval only")


def test_bench_tables_zero_episodes(tmp_path, capsys):
    code, err = _run(["bench", "tables", "--episodes", "0", "--out", tmp_path], capsys)
    assert code == 2
    _argparse_error(err, "heronav bench tables", "--episodes", "got 0")


def test_bench_tables_unknown_method(tmp_path, capsys):
    argv = ["bench", "tables", "--table", "1", "--methods", "NOPE", "--out", tmp_path]
    code, err = _run(argv, capsys)
    assert code == 2
    _error_line(err, "--methods", "NOPE", "ORCA*")


def test_bench_tables_unknown_table(capsys):
    code, err = _run(["bench", "tables", "--table", "4"], capsys)
    assert code == 2
    _argparse_error(err, "heronav bench tables", "--table", "'4'")


def test_demo_without_shipped_model(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr("heronav.policies.hero_checkpoint.WEIGHTS_DIR", tmp_path)
    code, err = _run(["demo", "--episodes", "1", "--out", tmp_path / "demo"], capsys)
    assert code == 2
    _error_line(err, "no shipped HERO-l model", "hero-l-crowd.pt", "--checkpoint")


def test_demo_corrupt_shipped_model(monkeypatch, tmp_path, capsys):
    (tmp_path / "hero-l-crowd.pt").write_bytes(b"truncated")
    monkeypatch.setattr("heronav.policies.hero_checkpoint.WEIGHTS_DIR", tmp_path)
    code, err = _run(["demo", "--episodes", "1", "--out", tmp_path / "demo"], capsys)
    assert code == 2
    _error_line(err, tmp_path / "hero-l-crowd.pt", "not a readable torch file")


def test_demo_negative_episodes(capsys):
    code, err = _run(["demo", "--episodes", "-3"], capsys)
    assert code == 2
    _argparse_error(err, "heronav demo", "--episodes", "-3")


def test_train_missing_config(files, capsys):
    code, err = _run(["train", "--config", files.missing_yaml], capsys)
    assert code == 2
    _error_line(err, files.missing_yaml, "no such file")


def test_train_config_wrong_type(tmp_path, capsys):
    cfg = tmp_path / "hero.yaml"
    cfg.write_text("il:\n  episodes: lots\n")
    code, err = _run(["train", "--config", cfg], capsys)
    assert code == 2
    _error_line(err, cfg, "ILConfig.episodes", "expected an integer", "'lots'")


def test_train_config_unknown_key(tmp_path, capsys):
    cfg = tmp_path / "hero.yaml"
    cfg.write_text("learning_rate: 0.1\n")
    code, err = _run(["train", "--config", cfg], capsys)
    assert code == 2
    _error_line(err, cfg, "unknown key(s) ['learning_rate']", "allowed keys")


def test_train_config_yaml_syntax_error(files, capsys):
    code, err = _run(["train", "--config", files.bad_syntax], capsys)
    assert code == 2
    _error_line(err, files.bad_syntax, "invalid YAML", "line 3")


def test_train_seed_out_of_range(files, capsys):
    code, err = _run(["train", "--config", files.empty, "--seed", "9"], capsys)
    assert code == 2
    _error_line(err, "PolicyTrainConfig.seed", "9", "[0, 4]")


# --- --debug, HERONAV_DEBUG and bugs ---------------------------------------------------------


def test_debug_flag_shows_the_traceback(files, capsys):
    code, err = _run(["--debug", "train", "--config", files.missing_yaml], capsys)
    assert code == 2
    assert err.startswith("Traceback (most recent call last):")
    assert "FileNotFoundError" in err and str(files.missing_yaml) in err
    assert "\nerror: " not in err


def test_debug_environment_variable(monkeypatch, files, capsys):
    monkeypatch.setenv("HERONAV_DEBUG", "1")
    code, err = _run(["layouts", "show", "house_1", "--out", files.png], capsys)
    assert code == 2
    assert "Traceback" in err and "UserInputError: unknown layout 'house_1'" in err
    monkeypatch.setenv("HERONAV_DEBUG", "0")
    code, err = _run(["layouts", "show", "house_1", "--out", files.png], capsys)
    assert code == 2
    _error_line(err, "house_1")


def test_unexpected_error_keeps_its_traceback(monkeypatch, files, capsys):
    def boom(name):
        raise RuntimeError("a bug")

    monkeypatch.setattr("heronav.layouts.registry.load_layout", boom)
    with pytest.raises(RuntimeError, match="a bug"):
        main(["layouts", "show", "house_1", "--out", str(files.png)])
    assert capsys.readouterr().err == ""


def test_plain_value_error_of_a_computation_is_a_bug(monkeypatch, files):
    class Trainer:
        def __init__(self, cfg, out):
            pass

        def run(self, **kw):
            raise ValueError("shapes (3,) and (4,) not aligned")

    monkeypatch.setattr("heronav.train.trainer.Trainer", Trainer)
    with pytest.raises(ValueError, match="not aligned"):
        main(["train", "--config", str(files.empty), "--out", str(files.empty.parent / "run")])


# --- the pieces ------------------------------------------------------------------------------


def test_expected_types():
    assert is_expected(UserInputError("x")) and is_expected(ConfigError("x"))
    assert is_expected(FileFormatError("x")) and is_expected(FileNotFoundError("x"))
    assert is_expected(yaml.YAMLError("x")) and is_expected(SystemExit("--x: bad"))
    assert not is_expected(ValueError("x")) and not is_expected(KeyError("x"))
    assert not is_expected(SystemExit(2)) and not is_expected(RuntimeError("x"))
    assert issubclass(ConfigError, ValueError) and issubclass(FileFormatError, ValueError)


def test_describe_is_one_line():
    assert describe(FileNotFoundError(2, "No such file or directory", "a.yaml")) == (
        "a.yaml: No such file or directory"
    )
    assert describe(KeyError("layout 'x': unknown")) == "layout 'x': unknown"
    assert describe(UserInputError("a:\n  b")) == "a: b"
    assert describe(SystemExit("--x: need 1")) == "--x: need 1"
    assert describe(UserInputError()) == "UserInputError"


def test_user_input_converts_value_errors_only():
    with pytest.raises(UserInputError, match="unknown thing") as info:
        with user_input():
            raise ValueError("unknown thing")
    assert isinstance(info.value, ValueError) and isinstance(info.value.__cause__, ValueError)
    with pytest.raises(ConfigError), user_input():
        raise ConfigError("kept as it is")
    with pytest.raises(TypeError), user_input():
        raise TypeError("not the user's")


def test_command_reports_on_a_direct_call(capsys):
    @command
    def handler(args):
        raise UserInputError("--x 3: expected at most 2")

    assert handler(argparse.Namespace()) == 2
    _error_line(capsys.readouterr().err, "--x 3")
    assert run_command(lambda args: None, argparse.Namespace()) == 0


def test_int_types():
    assert positive_int("3") == 3 and nonnegative_int("0") == 0
    for parse, text in ((positive_int, "0"), (nonnegative_int, "-1"), (positive_int, "2.5")):
        with pytest.raises(argparse.ArgumentTypeError, match=repr(text).strip("'")):
            parse(text)


def test_sweep_missing_config(files, capsys):
    code, err = _run(["sweep", "--config", files.missing_yaml, "--status"], capsys)
    assert code == 2
    _error_line(err, files.missing_yaml, "no such file")


def test_sweep_config_wrong_type(tmp_path, capsys):
    cfg = tmp_path / "rgl.yaml"
    cfg.write_text("method: rgl\ngraph:\n  method: rgl\n  planning_depth: deep\n")
    code, err = _run(["sweep", "--config", cfg, "--seeds", "0"], capsys)
    assert code == 2
    _error_line(err, cfg, "GraphConfig.planning_depth", "'deep'")


def test_sweep_method_and_graph_section_disagree(tmp_path, capsys):
    cfg = tmp_path / "rgl.yaml"
    cfg.write_text("method: rgl\ngraph:\n  method: sg-d3qn\n")
    code, err = _run(["sweep", "--config", cfg, "--status"], capsys)
    assert code == 2
    _error_line(err, cfg, "graph.method", "'sg-d3qn' differs from method 'rgl'")


def test_sweep_negative_seed(files, capsys):
    code, err = _run(["sweep", "--config", files.empty, "--seeds", "-1"], capsys)
    assert code == 2
    _argparse_error(err, "heronav sweep", "--seeds", "-1")


def test_sweep_ship_without_choose(files, capsys):
    code, err = _run(["sweep", "--config", files.empty, "--ship"], capsys)
    assert code == 2
    _error_line(err, "--ship", "only with --choose")


def test_failures_unknown_method(tmp_path, capsys):
    code, err = _run(["bench", "failures", "--table", "3", "--methods", "NOPE", "--out",
                      str(tmp_path)], capsys)  # fmt: skip
    assert code == 2
    _error_line(err, "--methods", "NOPE", "not among the tables' methods")


def test_failures_without_methods(capsys):
    code, err = _run(["bench", "failures", "--table", "3"], capsys)
    assert code == 2
    _argparse_error(err, "heronav bench failures", "--methods")


def test_tables_corrupt_choice_file(tmp_path, capsys):
    (tmp_path / "rgl-crowd-choice.json").write_text("{")
    code, err = _run(["bench", "tables", "--table", "2", "--episodes", "1", "--runs",
                      str(tmp_path), "--out", str(tmp_path / "t")], capsys)  # fmt: skip
    assert code == 2
    _error_line(err, "rgl-crowd-choice.json", "not a choice file")


def test_eval_baseline_without_a_shipped_model(capsys):
    code, err = _run(["eval", "--policy", "rgl", "--scenario", "crowd+env", "--variant", "g",
                      "--episodes", "1"], capsys)  # fmt: skip
    assert code == 2
    _error_line(err, "no shipped rgl model for 'crowd+env'", "pass --checkpoint")
