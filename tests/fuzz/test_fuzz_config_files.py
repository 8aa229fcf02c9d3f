"""Malformed YAML configs: every one is refused with a ``ConfigError`` (a ``ValueError``) that
names the file and the key, and says what was expected (``heronav.common.config``)."""

from pathlib import Path

import pytest

from heronav.common.config import ConfigError
from heronav.common.errors import UserInputError, is_expected
from heronav.envs import HeroNavEnv
from heronav.sim import EnvConfig
from heronav.train.config import PolicyTrainConfig

HUGE = "9" * 400
"""A YAML integer far beyond the float and 64-bit ranges."""

# (YAML text, words the message must hold besides the file); for EnvConfig
ENV_CASES = {
    "unclosed_list": ("dt_s: [1, 2\n", ["invalid YAML", "line 2"]),
    "tab_indent": ("robot:\n\tradius_m: 0.3\n", ["invalid YAML", "'\\t'", "line 2"]),
    "bad_mapping": ("dt_s: 0.25\n  max_steps: 3\n", ["invalid YAML", "line 2"]),
    "python_tag": ("dt_s: !!python/object/apply:os.system ['true']\n", ["invalid YAML", "tag"]),
    "top_level_list": ("- dt_s\n- 0.25\n", ["EnvConfig", "expected a mapping", "list"]),
    "top_level_scalar": ("0.25\n", ["EnvConfig", "expected a mapping", "float"]),
    "top_level_string": ("just words\n", ["EnvConfig", "expected a mapping", "str"]),
    "unknown_key": ("dt_seconds: 0.25\n", ["EnvConfig", "unknown key", "dt_seconds", "dt_s"]),
    "int_key": ("1: 0.25\n", ["EnvConfig", "unknown key", "[1]"]),
    "mixed_type_keys": ("1: a\nzzz: b\n", ["EnvConfig", "unknown key", "zzz"]),
    "null_key": ("null: 1\n", ["EnvConfig", "unknown key", "None"]),
    "nested_unknown_key": ("robot: {radius: 0.3}\n", ["RobotConfig", "unknown key", "radius"]),
    "nested_unknown_section": (
        "scenario: {crowd: {n_humans: 3}}\n",
        ["ScenarioConfig", "unknown key", "'crowd'"],
    ),
    "section_is_list": ("robot: [0.3, 1.0]\n", ["EnvConfig.robot", "mapping of RobotConfig"]),
    "section_is_string": ("crowd: fast\n", ["EnvConfig.crowd", "mapping of CrowdConfig"]),
    "section_is_null": ("reward: null\n", ["EnvConfig.reward", "mapping of RewardConfig"]),
    "float_is_string": ("dt_s: quarter\n", ["EnvConfig.dt_s", "expected a number", "quarter"]),
    "float_is_bool": ("dt_s: true\n", ["EnvConfig.dt_s", "expected a number", "True"]),
    "float_is_list": ("dt_s: [0.25]\n", ["EnvConfig.dt_s", "expected a number"]),
    "float_nan": ("dt_s: .nan\n", ["EnvConfig.dt_s", "finite", "nan"]),
    "float_inf": ("dt_s: .inf\n", ["EnvConfig.dt_s", "finite", "inf"]),
    "float_minus_inf": ("reward: {goal: -.inf}\n", ["RewardConfig.goal", "finite"]),
    "float_overflow": ("dt_s: 1.0e+400\n", ["EnvConfig.dt_s", "finite", "inf"]),
    "float_huge_int": (f"dt_s: {HUGE}\n", ["EnvConfig.dt_s", "finite", "400 characters"]),
    "nan_string": ("dt_s: 'nan'\n", ["EnvConfig.dt_s", "expected a number", "'nan'"]),
    "inf_string": ("dt_s: inf\n", ["EnvConfig.dt_s", "expected a number", "'inf'"]),
    "int_is_float": ("max_steps: 50.0\n", ["EnvConfig.max_steps", "expected an integer", "50.0"]),
    "int_is_bool": ("max_steps: false\n", ["EnvConfig.max_steps", "expected an integer"]),
    "int_is_string": ("max_steps: fifty\n", ["EnvConfig.max_steps", "expected an integer"]),
    "int_huge": (f"max_steps: {HUGE}\n", ["EnvConfig.max_steps", "64-bit integer"]),
    "int_huge_negative": (
        "crowd: {personality_seed: -9223372036854775809}\n",
        ["CrowdConfig.personality_seed", "64-bit integer"],
    ),
    "bool_is_int": ("observation: {velocities: 1}\n", ["ObservationConfig.velocities", "true or"]),
    "bool_is_string": ("crowd: {nash: 'yes'}\n", ["CrowdConfig.nash", "true or false", "'yes'"]),
    "literal_unknown": ("action: discreet\n", ["EnvConfig.action", "'discreet'", "continuous"]),
    "literal_is_list": ("action: [discrete]\n", ["EnvConfig.action", "not one of"]),
    "literal_is_int": ("robot: {kinematics: 2}\n", ["RobotConfig.kinematics", "holonomic"]),
    "tuple_is_string": ("scenario: {layouts: house}\n", ["ScenarioConfig.layouts", "a list"]),
    "tuple_is_mapping": ("scenario: {layouts: {a: 1}}\n", ["ScenarioConfig.layouts", "a list"]),
    "tuple_item_list": ("scenario: {layouts: [[a]]}\n", ["ScenarioConfig.layouts", "a string"]),
    "tuple_item_int": ("scenario: {layouts: [3]}\n", ["ScenarioConfig.layouts", "a string"]),
    "below_range": ("dt_s: 0.0\n", ["EnvConfig.dt_s", "outside [0.001, inf]"]),
    "negative": ("max_steps: -5\n", ["EnvConfig.max_steps", "-5", "outside [1, inf]"]),
    "above_range": ("reward: {gamma: 1.5}\n", ["RewardConfig.gamma", "outside [0.0, 1.0]"]),
    "prob_above_one": ("crowd: {attractor_prob: 2}\n", ["CrowdConfig.attractor_prob", "outside"]),
    "rotation_above_pi": ("robot: {rotation_max_rad: 4}\n", ["RobotConfig.rotation_max_rad"]),
    "cross_field": (
        "scenario: {n_humans: 30, max_humans: 20}\n",
        ["ScenarioConfig.n_humans", "30", "max_humans 20"],
    ),
    "cross_field_geodesic": (
        "scenario: {min_geodesic_m: 9.0, max_geodesic_m: 2.0}\n",
        ["ScenarioConfig.max_geodesic_m", "min_geodesic_m"],
    ),
    "cross_field_layouts": (
        "scenario: {kind: crowd+env, layouts: []}\n",
        ["ScenarioConfig.layouts", "at least one layout"],
    ),
    "self_alias": ("a: &x [*x]\n", ["EnvConfig", "unknown key", "'a'"]),
    "alias_bomb": (
        "a: &a [x, x, x, x]\nb: &b [*a, *a, *a, *a]\nc: &c [*b, *b, *b, *b]\n"
        "scenario: {layouts: [*c, *c, *c, *c]}\n",
        ["EnvConfig", "unknown key", "'a'"],
    ),
}

# for PolicyTrainConfig: sections of the training run, the env nested in it
TRAIN_CASES = {
    "unclosed_mapping": ("rl: {episodes: 3\n", ["invalid YAML"]),
    "top_level_list": ("- env\n- rl\n", ["PolicyTrainConfig", "expected a mapping", "list"]),
    "env_key_at_top": ("dt_s: 0.25\n", ["PolicyTrainConfig", "unknown key", "dt_s", "env"]),
    "unknown_section": ("ppo: {lr: 0.1}\n", ["PolicyTrainConfig", "unknown key", "ppo"]),
    "unknown_in_rl": ("rl: {learning_rate: 0.1}\n", ["RLConfig", "learning_rate"]),
    "unknown_in_env_robot": ("env: {robot: {mass: 3}}\n", ["RobotConfig", "mass"]),
    "env_is_list": ("env: [crowd]\n", ["PolicyTrainConfig.env", "mapping of EnvConfig"]),
    "hero_is_string": ("hero: big\n", ["PolicyTrainConfig.hero", "mapping of HeroConfig"]),
    "method_unknown": ("method: ppo\n", ["PolicyTrainConfig.method", "'ppo'", "'rgl'"]),
    "seed_above_range": ("seed: 5\n", ["PolicyTrainConfig.seed", "outside [0, 4]"]),
    "threads_zero": ("threads: 0\n", ["PolicyTrainConfig.threads", "outside [1, inf]"]),
    "lr_nan": ("rl: {lr: .nan}\n", ["RLConfig.lr", "finite"]),
    "lr_string": ("il: {lr: fast}\n", ["ILConfig.lr", "expected a number"]),
    "epsilon_above_one": ("rl: {epsilon_start: 1.5}\n", ["RLConfig.epsilon_start", "outside"]),
    "buffer_huge": (f"rl: {{buffer: {HUGE}}}\n", ["RLConfig.buffer", "64-bit integer"]),
    "optional_is_string": ("il: {time_horizon_obst: soon}\n", ["ILConfig.time_horizon_obst"]),
    "optional_below_range": ("il: {time_horizon_obst: 0.0}\n", ["ILConfig.time_horizon_obst"]),
    "continuous_action": ("env: {action: continuous}\n", ["env.action", "'discrete'"]),
    "graph_method_mismatch": (
        "method: rgl\ngraph: {method: sg-d3qn}\n",
        ["PolicyTrainConfig.graph.method", "'sg-d3qn'", "'rgl'"],
    ),
    "clairvoyant_in_crowd": (
        "env: {scenario: {kind: crowd}}\nil: {expert: clairvoyant}\n",
        ["PolicyTrainConfig.il.expert", "crowd+env"],
    ),
}


def _check(err: pytest.ExceptionInfo, path: Path, words: list[str]) -> None:
    msg = str(err.value)
    assert isinstance(err.value, ConfigError) and isinstance(err.value, ValueError)
    assert is_expected(err.value)
    assert msg.startswith(f"{path}: "), msg
    for w in words:
        assert w in msg, (w, msg)
    assert "\n" not in msg and len(msg) < 600, msg


@pytest.mark.parametrize("case", sorted(ENV_CASES))
def test_env_config_file_is_refused_naming_file_and_key(case, tmp_path):
    text, words = ENV_CASES[case]
    path = tmp_path / f"{case}.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as err:
        EnvConfig.from_yaml(path)
    _check(err, path, words)
    # the env's own loader (a YAML path as config) gives the same error
    with pytest.raises(ConfigError) as err_env:
        HeroNavEnv(config=str(path))
    assert str(err_env.value) == str(err.value)


@pytest.mark.parametrize("case", sorted(TRAIN_CASES))
def test_train_config_file_is_refused_naming_file_and_key(case, tmp_path):
    text, words = TRAIN_CASES[case]
    path = tmp_path / f"{case}.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as err:
        PolicyTrainConfig.from_yaml(path)
    _check(err, path, words)


@pytest.mark.parametrize(
    "data",
    [
        b"\xff\xfe\x00\x01",  # not UTF-8
        "dt_s: 0.25\n".encode("utf-16"),  # a BOM-prefixed UTF-16 file
        b"dt_s: 0.25\n\xc3\x28\n",  # an invalid two-byte sequence after a good line
    ],
    ids=["binary", "utf16", "bad_sequence"],
)
@pytest.mark.parametrize("cls", [EnvConfig, PolicyTrainConfig])
def test_a_file_that_is_not_text_names_itself(cls, data, tmp_path):
    path = tmp_path / "cfg.yaml"
    path.write_bytes(data)
    with pytest.raises(ConfigError) as err:
        cls.from_yaml(path)
    _check(err, path, ["not UTF-8", "YAML config"])


@pytest.mark.parametrize("cls", [EnvConfig, PolicyTrainConfig])
@pytest.mark.parametrize("text", ["", "\n\n", "# only a comment\n", "---\n"])
def test_an_empty_file_is_the_default_config(cls, text, tmp_path):
    path = tmp_path / "empty.yaml"
    path.write_text(text)
    assert cls.from_yaml(path) == cls()


@pytest.mark.parametrize("cls", [EnvConfig, PolicyTrainConfig])
def test_a_missing_file_is_file_not_found_naming_it(cls, tmp_path):
    path = tmp_path / "nowhere" / "cfg.yaml"
    with pytest.raises(FileNotFoundError) as err:
        cls.from_yaml(path)
    assert err.value.filename == str(path) and "YAML config" in str(err.value)
    with pytest.raises(FileNotFoundError, match="cfg.yaml"):
        HeroNavEnv(config=str(path))


@pytest.mark.parametrize(
    ("data", "what"),
    [([1, 2], "list"), ("dt_s", "str"), (3, "int"), ((("dt_s", 0.25),), "tuple")],
)
def test_from_dict_of_a_non_mapping_is_a_config_error(data, what):
    with pytest.raises(
        ConfigError, match=rf"^EnvConfig: expected a mapping of its fields, got {what}$"
    ):
        EnvConfig.from_dict(data)


def test_yaml_text_errors_say_yaml_text():
    """YAML given as text (not a path) has no file to name: the message says so."""
    with pytest.raises(ConfigError, match=r"^YAML text: invalid YAML: .* line 1, column 13$"):
        EnvConfig.from_yaml("{dt_s: [1, 2}\n")
    with pytest.raises(UserInputError, match=r"^EnvConfig: unknown key\(s\) \['bogus'\]"):
        EnvConfig.from_yaml("bogus: 1\nmax_steps: 3\n")
