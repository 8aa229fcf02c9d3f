"""Torch payloads on disk: written atomically, read with ``weights_only=True`` on the CPU.

Every payload of heronav (predictor weights, HERO checkpoints, resume states) holds tensors,
plain containers and primitives only, so :func:`load_torch` never unpickles code.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

from heronav.common.errors import FileFormatError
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
