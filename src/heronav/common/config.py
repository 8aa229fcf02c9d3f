"""Typed, validated, YAML round-trip configs: the base of every config class of heronav.

Every config is a frozen dataclass deriving from :class:`ConfigBase`, with a docstring under each
field (STYLE.md 5). Construction checks each value against its annotation (``Literal``, ``bool``,
``int``, finite ``float``, ``str``, ``tuple[X, ...]``, optional values, nested configs) and
against the range of :func:`bounded` fields; ``from_dict`` rejects unknown keys; every error is a
:class:`ConfigError` naming the key and what is allowed. ``to_yaml``/``from_yaml`` and
``to_dict``/``from_dict`` round-trip exactly.
"""

from __future__ import annotations

import dataclasses
import errno
import math
import types
import typing
from collections.abc import Mapping
from dataclasses import field
from pathlib import Path
from typing import Any, Literal, get_args, get_origin

import yaml

from heronav.common.errors import UserInputError, yaml_problem
from heronav.common.files import write_atomic


class ConfigError(UserInputError):
    """A config key or value is not allowed; the message names the key and the allowed values
    (and the file, for :meth:`ConfigBase.from_yaml` of a file). A ``ValueError``."""


def _check_value(owner: str, name: str, tp: Any, value: Any) -> Any:
    """Validate ``value`` against the annotation ``tp``; returns it converted (lists -> tuples)."""
    key = f"{owner}.{name}"
    origin = get_origin(tp)
    if origin is Literal:
        allowed = get_args(tp)
        if value not in allowed:
            raise ConfigError(f"{key}: {value!r} is not one of {list(allowed)}")
        return value
    if origin in (typing.Union, types.UnionType):
        args = get_args(tp)
        if value is None and type(None) in args:
            return None
        errors = []
        for a in args:
            if a is type(None):
                continue
            try:
                return _check_value(owner, name, a, value)
            except ConfigError as exc:
                errors.append(str(exc))
        raise ConfigError(errors[0] if errors else f"{key}: {value!r} not allowed")
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{key}: expected a list, got {value!r}")
        (item,) = get_args(tp)[:1]
        return tuple(_check_value(owner, name, item, v) for v in value)
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key}: expected true or false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key}: expected an integer, got {value!r}")
        if not -(2**63) <= value < 2**63:  # the arrays and generators it reaches are 64-bit
            raise ConfigError(f"{key}: expected a 64-bit integer, got {_short(value)}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{key}: expected a number, got {value!r}")
        try:
            number = float(value)
        except OverflowError:  # an integer beyond the float range
            number = math.inf
        if not math.isfinite(number):
            raise ConfigError(f"{key}: expected a finite number, got {_short(value)}")
        return number
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key}: expected a string, got {value!r}")
        return value
    if dataclasses.is_dataclass(tp):
        if isinstance(value, tp):
            return value
        if not isinstance(value, dict):
            raise ConfigError(f"{key}: expected a mapping of {tp.__name__} fields")
        return tp.from_dict(value)
    return value


class ConfigBase:
    """Mixin: dict/YAML round-trip and validation for frozen config dataclasses."""

    def __post_init__(self) -> None:
        hints = typing.get_type_hints(type(self))
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            value = _check_value(type(self).__name__, f.name, hints[f.name], getattr(self, f.name))
            object.__setattr__(self, f.name, value)
            bounds = f.metadata.get("bounds")
            if bounds is not None and value is not None:
                lo, hi = bounds
                if not (lo <= value <= hi):
                    raise ConfigError(
                        f"{type(self).__name__}.{f.name}: {value!r} outside [{lo}, {hi}]"
                    )
        self._validate()

    def _validate(self) -> None:
        """Cross-field checks (override)."""

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict of primitives (tuples become lists)."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            v = getattr(self, f.name)
            if isinstance(v, ConfigBase):
                v = v.to_dict()
            elif isinstance(v, tuple):
                v = list(v)
            out[f.name] = v
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any] | None) -> Any:
        """Build from a (partial) dict; unknown keys raise :class:`ConfigError`."""
        if data is not None and not isinstance(data, Mapping):
            raise ConfigError(
                f"{cls.__name__}: expected a mapping of its fields, got {type(data).__name__}"
            )
        data = dict(data or {})
        names = [f.name for f in dataclasses.fields(cls)]  # type: ignore[arg-type]
        unknown = sorted(set(data) - set(names), key=repr)  # YAML keys may be of mixed types
        if unknown:
            raise ConfigError(f"{cls.__name__}: unknown key(s) {unknown}; allowed keys: {names}")
        return cls(**data)

    def replace(self, **changes: Any) -> Any:
        """A copy with ``changes`` (nested configs may be given as dicts of their changes)."""
        kw: dict[str, Any] = {}
        for k, v in changes.items():
            cur = getattr(self, k, None)
            if isinstance(cur, ConfigBase) and isinstance(v, dict):
                v = type(cur).from_dict({**cur.to_dict(), **v})
            kw[k] = v
        return type(self).from_dict({**self.to_dict(), **{k: _plain(v) for k, v in kw.items()}})

    def to_yaml(self, path: str | Path | None = None) -> str:
        """The config as YAML text; also written to ``path`` (atomically) when given."""
        text = yaml.safe_dump(self.to_dict(), sort_keys=False)
        if path is not None:
            write_atomic(path, text)
        return text

    @classmethod
    def from_yaml(cls, path_or_text: str | Path) -> Any:
        """Load from a YAML file path or YAML text.

        A single line that names an existing file, or ends in ``.yaml``/``.yml``, is a path;
        anything else is YAML text.

        Raises:
            FileNotFoundError: the path names no file.
            ConfigError: the YAML is invalid or not a mapping, or a key or value is not allowed;
                the message starts with the file.
        """
        src = str(path_or_text)
        p = Path(src) if "\n" not in src and not src.lstrip().startswith("{") else None
        if p is not None and (p.exists() or p.suffix in (".yaml", ".yml")):
            if not p.exists():
                raise FileNotFoundError(errno.ENOENT, "no such file (expected a YAML config)", src)
            try:
                text = p.read_text(encoding="utf-8")
            except UnicodeDecodeError as err:
                raise ConfigError(
                    f"{p}: not UTF-8 text (byte {err.start}); expected a YAML config"
                ) from err
            where = f"{p}: "
        else:
            text, where = src, ""
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as err:
            raise ConfigError(f"{where or 'YAML text: '}{yaml_problem(err)}") from err
        if data is not None and not isinstance(data, dict):
            raise ConfigError(
                f"{where}{cls.__name__}: expected a mapping of its fields, "
                f"got {type(data).__name__}"
            )
        try:
            return cls.from_dict(data or {})
        except ConfigError as err:
            if not where:
                raise
            raise ConfigError(f"{where}{err}") from err


def _short(value: Any) -> str:
    """``repr`` of a value for a message, cut to 60 characters (a YAML integer can be huge)."""
    text = repr(value)
    return text if len(text) <= 60 else f"{text[:40]}... ({len(text)} characters)"


def _plain(v: Any) -> Any:
    return v.to_dict() if isinstance(v, ConfigBase) else v


def bounded(default: Any, lo: float, hi: float | None = None) -> Any:
    """A config field with a default and an inclusive range ``[lo, hi]`` (``hi`` None: no upper
    bound) that :class:`ConfigBase` checks at construction; a None value is not checked.

    Example: ``gamma: float = bounded(0.9, 0.0, 1.0)``.
    """
    return field(default=default, metadata={"bounds": (lo, math.inf if hi is None else hi)})
