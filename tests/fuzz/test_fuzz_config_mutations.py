"""Hypothesis mutations of the shipped configs (``configs/*.yaml``): a leaf or a section replaced
by a value of another type, an unknown key at any depth, the text cut or a character changed.
Each mutant is refused with a ``ConfigError`` naming the file and the key, or it is a valid
config that round-trips through YAML and holds the value written."""

import dataclasses
import string
from datetime import timedelta
from pathlib import Path
from typing import Any

import pytest
import yaml

from heronav.common.config import ConfigError
from heronav.sim import EnvConfig
from heronav.train.config import PolicyTrainConfig

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

CONFIG_DIR = Path(__file__).resolve().parents[2] / "configs"
SHIPPED = sorted(p.name for p in CONFIG_DIR.glob("*.yaml"))

FUZZ = settings(
    max_examples=40,
    deadline=timedelta(seconds=5),  # a hang, not a slow machine
    derandomize=True,  # the same corpus on every run
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],  # one file, rewritten
)

WRONG = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.sampled_from(["nan", "inf", "-inf", ".nan", "1e400", "true", "null", "", "crowd+env"]),
    st.lists(st.integers(min_value=-3, max_value=3), max_size=3),
    st.dictionaries(st.text(string.ascii_lowercase, max_size=5), st.integers(), max_size=2),
)
"""Values of every YAML type, most of them wrong where they land."""


def test_every_shipped_config_loads_and_round_trips():
    assert len(SHIPPED) >= 10
    for name in SHIPPED:
        cls = _class_of(name)
        cfg = cls.from_yaml(CONFIG_DIR / name)
        assert cls.from_yaml(cfg.to_yaml()) == cfg, name


def _class_of(name: str) -> type:
    """``env_*.yaml`` are env configs; the others are training runs."""
    return EnvConfig if name.startswith("env_") else PolicyTrainConfig


def _tree(name: str) -> dict[str, Any]:
    return yaml.safe_load((CONFIG_DIR / name).read_text())


def _paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    """Paths of every section, leaf and list item below ``node`` (not ``node`` itself)."""
    out = []
    items = node.items() if isinstance(node, dict) else enumerate(node)
    for k, v in items:
        out.append((*prefix, k))
        if isinstance(v, dict | list):
            out += _paths(v, (*prefix, k))
    return out


def _at(node: Any, path: tuple) -> Any:
    for k in path:
        node = node[k]
    return node


def _last_key(path: tuple) -> str:
    """The innermost key of ``path`` (a list item is named by its list's key)."""
    return next(k for k in reversed(path) if isinstance(k, str))


def _write(tmp_path: Path, tree: Any) -> Path:
    path = tmp_path / "mutant.yaml"
    path.write_text(yaml.safe_dump(tree, sort_keys=False))
    return path


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return (
        type(a) is type(b)
        and a == b
        or (
            isinstance(a, int | float)
            and isinstance(b, float)
            and not isinstance(a, bool)
            and a == b
        )
    )


@FUZZ
@given(data=st.data())
def test_a_value_of_another_type_is_named_or_round_trips(data, tmp_path):
    name = data.draw(st.sampled_from(SHIPPED), label="config")
    cls, tree = _class_of(name), _tree(name)
    where = data.draw(st.sampled_from(_paths(tree)), label="path")
    section = isinstance(_at(tree, where), dict)
    value = data.draw(WRONG.filter(lambda v: not isinstance(v, dict)) if section else WRONG)
    _at(tree, where[:-1])[where[-1]] = value
    path = _write(tmp_path, tree)
    try:
        cfg = cls.from_yaml(path)
    except ConfigError as err:
        msg = str(err)
        assert msg.startswith(f"{path}: "), msg
        assert _last_key(where) in msg, (where, msg)
        assert "\n" not in msg and len(msg) < 600, msg
        return
    assert cls.from_yaml(cfg.to_yaml()) == cfg
    if not section:
        assert _same(value, _at(cfg.to_dict(), where)), (where, value)


@FUZZ
@given(data=st.data())
def test_an_unknown_key_at_any_depth_is_named_with_its_section(data, tmp_path):
    name = data.draw(st.sampled_from(SHIPPED), label="config")
    cls, tree = _class_of(name), _tree(name)
    sections = [()] + [p for p in _paths(tree) if isinstance(_at(tree, p), dict)]
    where = data.draw(st.sampled_from(sections), label="section")
    # the config object of that section, for its class and field names
    obj = cls.from_yaml(CONFIG_DIR / name)
    for k in where:
        obj = getattr(obj, k)
    fields = {f.name for f in dataclasses.fields(obj)}
    key = data.draw(
        st.one_of(
            st.text(string.ascii_letters + "_-. ", min_size=1, max_size=12), st.integers()
        ).filter(lambda k: k not in fields),
        label="key",
    )
    _at(tree, where)[key] = data.draw(WRONG, label="value")
    path = _write(tmp_path, tree)
    with pytest.raises(ConfigError) as err:
        cls.from_yaml(path)
    msg = str(err.value)
    assert msg.startswith(f"{path}: {type(obj).__name__}: unknown key(s) ["), msg
    assert repr(key) in msg and "allowed keys" in msg, msg


TEXT_NOISE = st.sampled_from(list(":[]{}-#&*!|>'\"%@`,?\t\n x0.") + ["\\", "\x00", "é", "\ufeff"])


@FUZZ
@given(data=st.data())
def test_cut_or_garbled_text_is_named_or_round_trips(data, tmp_path):
    name = data.draw(st.sampled_from(SHIPPED), label="config")
    cls = _class_of(name)
    text = (CONFIG_DIR / name).read_text()
    kind = data.draw(st.sampled_from(["cut", "replace", "insert", "drop_line"]), label="edit")
    k = data.draw(st.integers(0, len(text) - 1), label="at")
    if kind == "cut":
        text = text[:k]
    elif kind == "replace":
        text = text[:k] + data.draw(TEXT_NOISE) + text[k + 1 :]
    elif kind == "insert":
        text = text[:k] + data.draw(TEXT_NOISE) + text[k:]
    else:
        lines = text.splitlines(keepends=True)
        del lines[k % len(lines)]
        text = "".join(lines)
    path = tmp_path / "garbled.yaml"
    path.write_text(text, encoding="utf-8")
    try:
        cfg = cls.from_yaml(path)
    except ConfigError as err:
        msg = str(err)
        assert msg.startswith(f"{path}: "), msg
        assert "\n" not in msg and len(msg) < 600, msg
        return
    assert cls.from_yaml(cfg.to_yaml()) == cfg
