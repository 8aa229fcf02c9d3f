"""Writers that fail half-way (``heronav.common.files.atomic_file`` and its users) leave no
half-written file: neither the target nor a temporary file, and an old target as it was."""

import pickle
import re

import pytest
import torch

from heronav.common.checkpoints import save_torch
from heronav.common.files import atomic_file, write_atomic
from heronav.sim import EnvConfig


class _Boom(Exception):
    pass


def _left(folder) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


@pytest.mark.parametrize("mode", ["w", "wb"])
@pytest.mark.parametrize("old", [None, "old contents\n"])
@pytest.mark.parametrize("written", [0, 1, 10_000_000])
def test_an_error_inside_the_block_leaves_no_file(mode, old, written, tmp_path):
    target = tmp_path / "out.txt"
    if old is not None:
        target.write_text(old)
    with pytest.raises(_Boom), atomic_file(target, mode) as f:
        f.write(("x" if mode == "w" else b"x") * written)
        raise _Boom
    assert _left(tmp_path) == ([] if old is None else ["out.txt"])
    if old is not None:
        assert target.read_text() == old


def test_a_keyboard_interrupt_leaves_no_file(tmp_path):
    target = tmp_path / "sub" / "out.bin"
    with pytest.raises(KeyboardInterrupt), atomic_file(target) as f:
        f.write(b"partial")
        raise KeyboardInterrupt
    assert _left(tmp_path / "sub") == []


@pytest.mark.parametrize("mode", ["a", "r", "x", "w+", "rb"])
def test_a_mode_other_than_w_or_wb_is_refused_before_any_file(mode, tmp_path):
    with pytest.raises(ValueError, match=re.escape(f"mode: '{mode}' is not one of ['w', 'wb']")):
        with atomic_file(tmp_path / "out", mode):
            pass
    assert _left(tmp_path) == []


@pytest.mark.parametrize(
    ("kw", "error"),
    [
        ({"encoding": "no-such-codec"}, LookupError),  # fails after open() made the file
        ({"errors": 3}, TypeError),
        ({"newline": "x"}, ValueError),
        ({"buffering": "big"}, TypeError),  # fails before open() makes the file
    ],
)
def test_a_bad_open_argument_raises_its_own_error_and_leaves_no_file(kw, error, tmp_path):
    (tmp_path / "out.txt").write_text("old\n")
    with pytest.raises(error) as err:
        with atomic_file(tmp_path / "out.txt", "w", **kw):
            pass
    assert not (isinstance(err.value, OSError) and err.value.errno is not None), err.value
    assert _left(tmp_path) == ["out.txt"] and (tmp_path / "out.txt").read_text() == "old\n"
    with atomic_file(tmp_path / "out.txt", "w") as f:  # the file is still writable
        f.write("new\n")
    assert _left(tmp_path) == ["out.txt"] and (tmp_path / "out.txt").read_text() == "new\n"


def test_a_new_file_has_the_permissions_of_the_umask(tmp_path):
    import os

    old = os.umask(0o022)
    try:
        with atomic_file(tmp_path / "out.bin") as f:
            f.write(b"x")
    finally:
        os.umask(old)
    assert (tmp_path / "out.bin").stat().st_mode & 0o777 == 0o644


def test_text_that_cannot_be_encoded_leaves_the_old_file(tmp_path):
    target = tmp_path / "cfg.yaml"
    target.write_text("dt_s: 0.25\n")
    with pytest.raises(UnicodeEncodeError):
        write_atomic(target, "name: \udcff\n")  # a lone surrogate
    assert _left(tmp_path) == ["cfg.yaml"] and target.read_text() == "dt_s: 0.25\n"


@pytest.mark.parametrize("payload", [{"f": lambda x: x}, [torch.zeros(2), (i for i in [])]])
def test_a_payload_torch_cannot_save_leaves_the_old_checkpoint(payload, tmp_path):
    target = tmp_path / "model.pt"
    save_torch({"w": torch.ones(3)}, target)
    before = target.read_bytes()
    with pytest.raises((pickle.PicklingError, AttributeError, TypeError)):
        save_torch(payload, target)
    assert _left(tmp_path) == ["model.pt"] and target.read_bytes() == before
    assert torch.equal(torch.load(target, weights_only=True)["w"], torch.ones(3))


def test_a_config_written_over_a_folder_leaves_no_temporary_file(tmp_path):
    (tmp_path / "cfg.yaml").mkdir()
    with pytest.raises(IsADirectoryError):
        EnvConfig().to_yaml(tmp_path / "cfg.yaml")
    assert _left(tmp_path) == ["cfg.yaml"] and _left(tmp_path / "cfg.yaml") == []
    # a good write beside it leaves the target and no temporary file
    EnvConfig().to_yaml(tmp_path / "ok.yaml")
    assert _left(tmp_path) == ["cfg.yaml", "ok.yaml"]
    assert EnvConfig.from_yaml(tmp_path / "ok.yaml") == EnvConfig()
