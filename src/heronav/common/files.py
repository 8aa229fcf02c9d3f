"""Atomic file writes: a reader sees the old file or the new one, never a partial write.

The data goes to a temporary file in the destination's folder (same file system), which then
replaces the destination with :func:`os.replace`; on an error the temporary file is removed and
the destination is left as it was.
"""

from __future__ import annotations

import os
import secrets
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any


@contextmanager
def atomic_file(path: str | Path, mode: str = "wb", **open_kw: Any) -> Iterator[IO[Any]]:
    """Open a temporary file that replaces ``path`` when the ``with`` block exits cleanly.

    Args:
        path: destination; its folder is created.
        mode: ``"wb"`` or ``"w"`` (text; ``open_kw`` such as ``encoding`` go to :func:`open`).
        **open_kw: further :func:`open` arguments.

    Yields:
        The open temporary file (for ``torch.save``, ``np.savez``, ``json.dump``, ...).
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"mode: {mode!r} is not one of ['w', 'wb']")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    created = False

    def create(name: str, flags: int) -> int:
        # O_EXCL: never an existing file; mode 0o666 keeps the umask's permissions (mkstemp
        # would make the file 0600)
        nonlocal created
        fd = os.open(name, flags | os.O_EXCL, 0o666)
        created = True
        return fd

    try:
        # open() owns the descriptor: where it fails after creating the file (an unknown
        # encoding, a bad argument) it has closed it already, and the error is the caller's
        f = open(tmp, mode, opener=create, **open_kw)  # noqa: SIM115 - closed below
    except BaseException:
        if created:
            tmp.unlink(missing_ok=True)
        raise
    try:
        with f:
            yield f
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_atomic(path: str | Path, data: bytes | str, *, encoding: str = "utf-8") -> Path:
    """Write ``data`` (bytes, or text in ``encoding``) to ``path`` atomically; returns ``path``."""
    if isinstance(data, str):
        with atomic_file(path, "w", encoding=encoding) as f:
            f.write(data)
    else:
        with atomic_file(path, "wb") as f:
            f.write(data)
    return Path(path)
