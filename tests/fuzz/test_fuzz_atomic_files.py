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


@pytest.mark.xfail(
    strict=True,
    raises=OSError,
    reason="bug left (heronav/common/files.py, not a file listed for fixes): when open() fails "
    "after taking the descriptor, os.close(fd) raises EBADF, which hides the error and skips "
    "removing the temporary file",
)
def test_a_bad_open_argument_leaves_no_temporary_file(tmp_path):
    with pytest.raises(LookupError):  # an unknown encoding
        with atomic_file(tmp_path / "out.txt", "w", encoding="no-such-codec"):
            pass
    assert _left(tmp_path) == []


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
