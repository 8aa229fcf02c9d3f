"""Torch payloads on disk: written atomically, read with ``weights_only=True`` on the CPU.

Every payload of heronav (predictor weights, HERO checkpoints, resume states) holds tensors,
plain containers and primitives only, so :func:`load_torch` never unpickles code.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch

from heronav.common.config import ConfigBase, ConfigError
from heronav.common.errors import FileFormatError, describe
from heronav.common.files import atomic_file


def save_torch(obj: Any, path: str | Path) -> None:
    """``torch.save`` ``obj`` to ``path`` atomically (:func:`heronav.common.files.atomic_file`)."""
    with atomic_file(path, "wb") as f:
        torch.save(obj, f)


def load_torch(path: str | Path, *, keys: tuple[str, ...] = ()) -> Any:
    """Read a payload written by :func:`save_torch` (``weights_only=True``, onto the CPU).

    Args:
        path: the file.
        keys: keys the payload must hold (then it must be a dict).

    Raises:
        FileNotFoundError: ``path`` is not a file (the message names it).
        FileFormatError: (a ``ValueError``) the file is not a readable torch file, or lacks
            one of ``keys`` (the message names the file).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - a corrupt file names itself
        why = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        why = why.split(". ")[0].rstrip(".")  # torch appends paragraphs of advice
        raise FileFormatError(f"{path}: not a readable torch file ({why})") from exc
    if keys:
        missing = [k for k in keys if not isinstance(payload, dict) or k not in payload]
        if missing:
            raise FileFormatError(
                f"{path}: the payload lacks {missing} (expected keys {list(keys)})"
            )
    return payload


def config_section(payload: dict[str, Any], key: str, cls: type[ConfigBase], path: Any) -> Any:
    """``cls.from_dict(payload[key])`` of a config section of the weights file ``path``, or
    a :class:`~heronav.common.errors.FileFormatError` naming the file and the section (missing,
    not a mapping, or a bad key or value). Shared, like :func:`load_state`, by the loaders of
    predictor weights, HERO checkpoints and graph baseline checkpoints."""
    if key not in payload:
        raise FileFormatError(
            f"{path}: the file lacks its {key!r} section, expected a mapping of "
            f"{cls.__name__}'s fields"
        )
    section = payload[key]
    if not isinstance(section, Mapping):
        raise FileFormatError(
            f"{path}: the {key!r} section is a {type(section).__name__}, expected a mapping "
            f"of {cls.__name__}'s fields"
        )
    try:
        return cls.from_dict(section)
    except ConfigError as err:
        raise FileFormatError(f"{path}: the {key!r} section: {describe(err)}") from err


def _few(items: list[str], k: int = 3) -> str:
    return ", ".join(items[:k]) + (", ..." if len(items) > k else "")


def load_state(model: torch.nn.Module, state_dict: Any, path: str | Path) -> None:
    """``model.load_state_dict(state_dict)`` for a model built from the configs of the file
    ``path``, or a :class:`~heronav.common.errors.FileFormatError` naming the file and what
    does not fit (not a mapping of tensors; tensors missing, unexpected, of another shape)
    instead of torch's paragraphs, and for tensors of a dtype torch would cast silently
    (complex ones to their real part)."""
    name = type(model).__name__
    if not isinstance(state_dict, Mapping):
        raise FileFormatError(
            f"{path}: state_dict is a {type(state_dict).__name__}, expected a mapping of "
            f"{name}'s parameter names to tensors"
        )
    own = model.state_dict()
    missing = [k for k in own if k not in state_dict]
    unexpected = [k if isinstance(k, str) else repr(k) for k in state_dict if k not in own]
    wrong = []
    for k, want in own.items():
        got = state_dict.get(k)
        if k not in state_dict or not isinstance(want, torch.Tensor):
            continue
        if not isinstance(got, torch.Tensor):
            wrong.append(f"{k} is a {type(got).__name__}")
        elif got.shape != want.shape:
            wrong.append(f"{k} {tuple(got.shape)} for {tuple(want.shape)}")
        elif (got.is_floating_point(), got.is_complex()) != (
            want.is_floating_point(),
            want.is_complex(),
        ):  # torch would cast (complex ones to their real part, with a warning only)
            wrong.append(f"{k} {got.dtype} for {want.dtype}")
    problems = [
        f"{len(missing)} missing ({_few(missing)})" if missing else "",
        f"{len(unexpected)} unexpected ({_few(unexpected)})" if unexpected else "",
        f"{len(wrong)} of the wrong shape or type ({_few(wrong)})" if wrong else "",
    ]
    if any(problems):
        raise FileFormatError(
            f"{path}: state_dict does not fit the {name} of the file's configs: tensors "
            f"{'; '.join(p for p in problems if p)}, expected the {len(own)} tensors of that model"
        )
    try:
        model.load_state_dict(state_dict)
    except (RuntimeError, TypeError, ValueError) as err:  # a dtype torch cannot copy
        raise FileFormatError(
            f"{path}: state_dict does not load into {name} ({describe(err)})"
        ) from err


def model_payload(
    path: str | Path, fmt: str, what: str, sections: dict[str, type[ConfigBase]]
) -> tuple[dict[str, Any], dict[str, Any]]:
    """A model checkpoint of format ``fmt`` (``what`` names it in errors): the payload and its
    config ``sections`` read (:func:`config_section`), or a FileFormatError naming the file
    (not a torch file, another format, a bad section, no ``state_dict``)."""
    payload = load_torch(path)
    if not isinstance(payload, dict) or payload.get("format") != fmt:
        raise FileFormatError(f"checkpoint: {path} is not a {what} checkpoint (format {fmt})")
    cfgs = {k: config_section(payload, k, cls, path) for k, cls in sections.items()}
    if "state_dict" not in payload:
        raise FileFormatError(
            f"{path}: the file lacks its 'state_dict', expected a mapping of parameter names "
            "to tensors"
        )
    return payload, cfgs
