"""Malformed checkpoints (``heronav.common.checkpoints.load_torch`` and the loaders on it): cut
files, torch files holding the wrong object, and pickles that would run code are refused with
a ``FileFormatError`` (a ``ValueError``) naming the file; a pickle's code never runs."""

import os
import pickle
from pathlib import Path

import pytest
import torch

from heronav.common.checkpoints import load_torch, save_torch
from heronav.common.config import ConfigError
from heronav.common.errors import FileFormatError, is_expected
from heronav.policies.graph_checkpoint import load_graph_checkpoint
from heronav.policies.lookahead import load_checkpoint
from heronav.predict import Predictor

LOADERS = {
    "load_torch": load_torch,
    "hero": load_checkpoint,
    "graph": load_graph_checkpoint,
    "predictor": lambda p: Predictor.load(str(p)),
}


def _refused(loader: str, path: Path) -> str:
    """The message of the ``FileFormatError`` the loader raises for ``path``."""
    with pytest.raises(FileFormatError) as err:
        LOADERS[loader](path)
    msg = str(err.value)
    assert isinstance(err.value, ValueError) and is_expected(err.value)
    assert str(path) in msg and "\n" not in msg, msg
    return msg


@pytest.mark.parametrize("loader", sorted(LOADERS))
@pytest.mark.parametrize("cut", [0, 1, 2, 10, 64, 512, 4096, -4096, -22, -1])
def test_a_cut_shipped_checkpoint_is_not_a_readable_torch_file(
    loader, cut, hero_checkpoint_bytes, tmp_path
):
    raw = hero_checkpoint_bytes
    path = tmp_path / "cut.pt"
    path.write_bytes(raw[:cut] if cut >= 0 else raw[: len(raw) + cut])
    assert "not a readable torch file" in _refused(loader, path)


WRONG_OBJECTS = {
    "list": [1, 2, 3],
    "empty_dict": {},
    "none": None,
    "int": 7,
    "tensor": torch.zeros(3),
    "state_dict_only": {"state_dict": {"w": torch.zeros(2)}},
    "other_format": {"format": "heronav.graph/1"},
}


@pytest.mark.parametrize("obj", sorted(WRONG_OBJECTS))
def test_a_torch_file_of_another_object_is_refused(obj, tmp_path):
    path = tmp_path / f"{obj}.pt"
    save_torch(WRONG_OBJECTS[obj], path)
    assert load_torch(path) is not None or obj == "none"  # it is a readable torch file
    assert "is not a HERO checkpoint (format heronav.hero/1)" in _refused("hero", path)
    if obj != "other_format":
        assert "is not a graph baseline checkpoint (heronav.graph/1)" in _refused("graph", path)
    assert "the payload lacks" in _refused("predictor", path)
    with pytest.raises(FileFormatError, match=r"lacks \['a'\]"):
        load_torch(path, keys=("a",))


def test_a_checkpoint_given_to_the_wrong_loader_names_the_format(hero_file, predictor_file):
    assert "not a graph baseline checkpoint" in _refused("graph", hero_file)
    assert "the payload lacks ['config']" in _refused("predictor", hero_file)
    assert "not a HERO checkpoint" in _refused("hero", predictor_file)


class _RunsCode:
    """Unpickling this calls ``os.system`` (what weights-only loading must refuse)."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


@pytest.mark.parametrize("loader", sorted(LOADERS))
@pytest.mark.parametrize("container", ["torch_save", "raw_pickle", "inside_a_checkpoint"])
def test_a_pickle_that_runs_code_is_refused_and_never_runs(loader, container, hero_file, tmp_path):
    marker = tmp_path / "ran.marker"
    path = tmp_path / "evil.pt"
    evil = _RunsCode(marker)
    if container == "torch_save":
        torch.save(evil, path)
    elif container == "raw_pickle":
        path.write_bytes(pickle.dumps(evil))
    else:
        payload = torch.load(hero_file, weights_only=True)
        payload["extra"] = evil
        torch.save(payload, path)
    assert "not a readable torch file (Weights only load failed)" in _refused(loader, path)
    assert not marker.exists()


def test_missing_files_are_named(tmp_path):
    path = tmp_path / "none.pt"
    for loader in ("load_torch", "hero", "graph"):
        with pytest.raises(FileNotFoundError, match=r"none\.pt: no such file"):
            LOADERS[loader](path)
    with pytest.raises(FileNotFoundError, match=r": no such file$"):
        load_torch(tmp_path)  # a folder is not a file either
    with pytest.raises(ValueError, match=r"none\.pt"):
        LOADERS["predictor"](path)


KNOWN_BUGS = (
    "bug left (heronav/policies/hero_checkpoint.py, predict/train.py, predict/predictor.py, not "
    "loader files listed for fixes): "
)


def _bug(raises: type[BaseException], what: str) -> pytest.MarkDecorator:
    return pytest.mark.xfail(strict=True, raises=raises, reason=KNOWN_BUGS + what)


def _cut_tensors(sd: dict) -> dict:
    return {k: v[:1] if v.ndim else v for k, v in sd.items()}


# (loader, the shipped file it reads, a change of the payload: key -> value, KeyError: delete)
BAD_PAYLOADS = [
    pytest.param("hero", "hero", {"env": {"dt_s": "x"}}, id="hero_bad_env"),
    pytest.param("hero", "hero", {"hero": [1]}, id="hero_section_list"),
    pytest.param(
        "hero", "hero", {"hero": KeyError}, id="hero_section_missing", marks=_bug(KeyError, "")
    ),
    pytest.param(
        "hero", "hero", {"state_dict": [1]}, id="hero_state_dict_list", marks=_bug(TypeError, "")
    ),
    pytest.param(
        "hero",
        "hero",
        {"state_dict": _cut_tensors},
        id="hero_tensor_shapes",
        marks=_bug(RuntimeError, "torch's load_state_dict error"),
    ),
    pytest.param("predictor", "predictor", {"config": {"x": 1}}, id="pred_bad_config"),
    pytest.param(
        "predictor",
        "predictor",
        {"state_dict": {}},
        id="pred_empty_state_dict",
        marks=_bug(RuntimeError, "torch's load_state_dict error"),
    ),
    pytest.param(
        "predictor", "predictor", {"meta": [1]}, id="pred_meta_list", marks=_bug(TypeError, "")
    ),
    pytest.param(
        "predictor",
        "predictor",
        {"meta": {"dt_s": "fast"}},
        id="pred_meta_dt_word",
        marks=_bug(AssertionError, "float('fast') without the file"),
    ),
]


@pytest.mark.parametrize(("loader", "source", "change"), BAD_PAYLOADS)
def test_a_readable_checkpoint_with_bad_contents_is_a_value_error_naming_it(
    loader, source, change, hero_file, predictor_file, tmp_path
):
    payload = torch.load(hero_file if source == "hero" else predictor_file, weights_only=True)
    for k, v in change.items():
        if v is KeyError:
            del payload[k]
        else:
            payload[k] = v(payload[k]) if callable(v) else v
    path = tmp_path / "bad.pt"
    save_torch(payload, path)
    with pytest.raises(ValueError) as err:
        LOADERS[loader](path)
    assert is_expected(err.value)
    # the file, or (a config section of the payload) the config class and key
    assert str(path) in str(err.value) or isinstance(err.value, ConfigError), str(err.value)
