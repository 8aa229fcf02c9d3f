"""Malformed checkpoints (``heronav.common.checkpoints.load_torch`` and the loaders on it): cut
files, torch files holding the wrong object, and pickles that would run code are refused with
a ``FileFormatError`` (a ``ValueError``) naming the file; a pickle's code never runs."""

import os
import pickle
from pathlib import Path

import pytest
import torch

from heronav.common.checkpoints import load_torch, save_torch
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
        want = "is not a graph baseline checkpoint (format heronav.graph/1)"
        assert want in _refused("graph", path)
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
    with pytest.raises(FileNotFoundError, match=r"none\.pt: no such file \(predictor weights\)"):
        LOADERS["predictor"](path)
    (tmp_path / "dir.pt").mkdir()
    with pytest.raises(FileNotFoundError, match=r"dir\.pt: no such file"):
        Predictor.load(str(tmp_path / "dir.pt"))
    with pytest.raises(ValueError, match="unknown weights 'zara3'"):
        Predictor.load("zara3")  # a name, not a path


@pytest.fixture(scope="session")
def graph_file(tmp_path_factory) -> Path:
    """A fresh RGL checkpoint (untrained; the loader checks the same things)."""
    from heronav.policies.graph_checkpoint import save_graph_checkpoint
    from heronav.policies.graph_policy import GraphConfig, GraphModel
    from heronav.sim import EnvConfig

    path = tmp_path_factory.mktemp("graph") / "rgl.pt"
    save_graph_checkpoint(path, GraphModel(GraphConfig(method="rgl"), EnvConfig()), EnvConfig())
    return path


def _cut_tensors(sd: dict) -> dict:
    return {k: v[:1] if v.ndim else v for k, v in sd.items()}


def _first_missing(sd: dict) -> dict:
    return dict(list(sd.items())[1:])


def _one_more(sd: dict) -> dict:
    return {**sd, "extra.weight": torch.zeros(2)}


def _a_list_value(sd: dict) -> dict:
    return {**sd, next(iter(sd)): [0.0]}


def _complex(sd: dict) -> dict:
    return {k: v.to(torch.complex64) if v.is_floating_point() else v for k, v in sd.items()}


# (shipped or made file, a change of the payload: key -> value, KeyError: delete, a function:
# of the old value; words the message must hold after the file name)
CHANGES = {
    "bad_env": ({"env": {"dt_s": "x"}}, ["the 'env' section: EnvConfig.dt_s"]),
    "env_missing": ({"env": KeyError}, ["lacks its 'env' section", "EnvConfig"]),
    "env_none": ({"env": None}, ["'env' section is a NoneType", "mapping of EnvConfig"]),
    "state_dict_missing": ({"state_dict": KeyError}, ["lacks", "'state_dict'"]),
    "state_dict_list": ({"state_dict": [1]}, ["state_dict is a list", "expected a mapping"]),
    "state_dict_tensor": ({"state_dict": torch.zeros(3)}, ["state_dict is a Tensor"]),
    "state_dict_empty": ({"state_dict": {}}, ["does not fit", "missing", "expected the"]),
    "tensor_shapes": ({"state_dict": _cut_tensors}, ["of the wrong shape or type", " for ("]),
    "tensor_missing": ({"state_dict": _first_missing}, ["tensors 1 missing ("]),
    "tensor_unexpected": ({"state_dict": _one_more}, ["1 unexpected (extra.weight)"]),
    "tensor_is_list": ({"state_dict": _a_list_value}, ["is a list"]),
    "tensor_complex": ({"state_dict": _complex}, ["torch.complex64 for torch.float32"]),
}
SECTION = {"hero": "hero", "graph": "graph", "predictor": "config"}
CASES = [
    pytest.param(loader, case, id=f"{loader}-{case}")
    for loader in ("hero", "graph", "predictor")
    for case in CHANGES
    if not (loader == "predictor" and "env" in CHANGES[case][0])  # no env in its payload
] + [
    pytest.param(loader, case, id=f"{loader}-{case}")
    for loader in ("hero", "graph", "predictor")
    for case in ("section_missing", "section_list", "section_bad_key")
]
SECTION_CHANGES = {
    "section_missing": (KeyError, ["lacks", "'{key}'"]),
    "section_list": ([1], ["the '{key}' section is a list", "expected a mapping of"]),
    "section_bad_key": ({"no_such_key": 1}, ["the '{key}' section: ", "unknown key", "no_such"]),
}
PREDICTOR_META = {
    "meta_list": ([1], "meta is a list, expected a mapping"),
    "meta_str": ("sim", "meta is a str, expected a mapping"),
    "dt_word": ({"dt_s": "fast"}, "meta.dt_s is 'fast', expected the model's time step"),
    "dt_nan": ({"dt_s": float("nan")}, "meta.dt_s is nan"),
    "dt_zero": ({"dt_s": 0.0}, "meta.dt_s is 0.0"),
    "dt_negative": ({"dt_s": -0.4}, "meta.dt_s is -0.4"),
    "dt_inf": ({"dt_s": float("inf")}, "meta.dt_s is inf"),
    "dt_bool": ({"dt_s": True}, "meta.dt_s is True"),
    "dt_tensor": ({"dt_s": torch.tensor(0.25)}, "meta.dt_s is tensor(0.2500)"),
}


def _spoiled(payload: dict, change: dict, tmp_path: Path) -> Path:
    for k, v in change.items():
        if v is KeyError:
            del payload[k]
        else:
            payload[k] = v(payload[k]) if callable(v) else v
    path = tmp_path / "bad.pt"
    save_torch(payload, path)
    return path


def _payload(loader: str, hero_file: Path, graph_file: Path, predictor_file: Path) -> dict:
    source = {"hero": hero_file, "graph": graph_file, "predictor": predictor_file}[loader]
    return torch.load(source, weights_only=True)


@pytest.mark.parametrize(("loader", "case"), CASES)
def test_a_readable_checkpoint_with_bad_contents_is_a_file_format_error_naming_it(
    loader, case, hero_file, graph_file, predictor_file, tmp_path
):
    payload = _payload(loader, hero_file, graph_file, predictor_file)
    if case in SECTION_CHANGES:
        value, words = SECTION_CHANGES[case]
        change = {SECTION[loader]: value}
        words = [w.format(key=SECTION[loader]) for w in words]
    else:
        change, words = CHANGES[case]
    path = _spoiled(payload, change, tmp_path)
    msg = _refused(loader, path)
    assert msg.startswith(f"{path}: "), msg
    for w in words:
        assert w in msg, (w, msg)
    assert len(msg) < 600, msg


@pytest.mark.parametrize("case", sorted(PREDICTOR_META))
def test_bad_predictor_meta_is_a_file_format_error_naming_it(case, predictor_file, tmp_path):
    value, words = PREDICTOR_META[case]
    path = _spoiled(torch.load(predictor_file, weights_only=True), {"meta": value}, tmp_path)
    msg = _refused("predictor", path)
    assert msg.startswith(f"{path}: ") and words in msg, msg


def test_predictor_weights_without_meta_take_the_eth_ucy_step(predictor_file, tmp_path):
    path = _spoiled(torch.load(predictor_file, weights_only=True), {"meta": KeyError}, tmp_path)
    assert Predictor.load(str(path)).dt_s == 0.4
    path = _spoiled(torch.load(predictor_file, weights_only=True), {"meta": {}}, tmp_path)
    assert Predictor.load(str(path)).dt_s == 0.4


@pytest.mark.parametrize("loader", ["hero", "graph", "predictor"])
def test_the_files_the_cases_spoil_load(loader, hero_file, graph_file, predictor_file, tmp_path):
    path = _spoiled(_payload(loader, hero_file, graph_file, predictor_file), {}, tmp_path)
    if loader == "predictor":
        assert Predictor.load(str(path)).dt_s == 0.25
    else:
        model, env_cfg, _ = LOADERS[loader](path)
        assert sum(p.numel() for p in model.parameters()) > 0 and env_cfg.dt_s > 0
