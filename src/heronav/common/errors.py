"""Errors of the user's inputs, and how the ``heronav`` command line reports them.

An *expected* error is one the user can fix (a bad argument, config key or value, YAML text, a
missing or corrupt file, an unknown name); :func:`is_expected` says which exceptions are:

- :class:`UserInputError` (a ``ValueError``) and its subclasses: :class:`FileFormatError`,
  :class:`heronav.common.config.ConfigError`, and the ``ValueError`` of a library call that a
  command wraps in :func:`user_input`;
- ``FileNotFoundError``, ``FileExistsError``, ``IsADirectoryError``, ``NotADirectoryError``,
  ``PermissionError``;
- ``yaml.YAMLError``;
- ``SystemExit`` with a message (a string code).

Every other exception is a bug and keeps its traceback. :func:`run_command`, which
``heronav.cli.main`` runs each subcommand through, prints an expected error as one line on
stderr, ``error: <what>: <why>``, and returns exit status 2; with ``heronav --debug`` or
``HERONAV_DEBUG=1`` it prints the traceback instead (still status 2).
"""

from __future__ import annotations

import argparse
import functools
import os
import sys
import traceback
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import yaml

EXIT_USAGE = 2
"""Exit status of an expected error (as argparse's for a bad command line)."""

DEBUG_ENV = "HERONAV_DEBUG"
"""Environment variable: set to anything but ``""`` or ``0``, expected errors show tracebacks."""


class UserInputError(ValueError):
    """An input of the user is not allowed; the message names it (file, key, option or value)
    and what was expected. A ``ValueError``, so code catching those still catches it."""


class FileFormatError(UserInputError):
    """A file exists but its content is not what was expected; the message names the file."""


_EXPECTED: tuple[type[BaseException], ...] = (
    UserInputError,
    FileNotFoundError,
    FileExistsError,
    IsADirectoryError,
    NotADirectoryError,
    PermissionError,
    yaml.YAMLError,
)


def is_expected(exc: BaseException) -> bool:
    """Whether ``exc`` is an error of the user's input (see the module docstring)."""
    if isinstance(exc, SystemExit):
        return isinstance(exc.code, str)
    return isinstance(exc, _EXPECTED)


def yaml_problem(err: yaml.YAMLError) -> str:
    """One line on a YAML error: the problem and where (line and column, counted from 1)."""
    if isinstance(err, yaml.MarkedYAMLError) and err.problem_mark is not None:
        mark = err.problem_mark
        return f"invalid YAML: {err.problem} at line {mark.line + 1}, column {mark.column + 1}"
    return f"invalid YAML: {' '.join(str(err).split())}"


def describe(exc: BaseException) -> str:
    """The message of ``exc`` on one line (``<what>: <why>``)."""
    if isinstance(exc, SystemExit):
        msg = str(exc.code)
    elif isinstance(exc, OSError) and exc.filename is not None:
        msg = f"{exc.filename}: {exc.strerror or exc}"
        if exc.filename2 is not None:
            msg = f"{exc.filename} -> {exc.filename2}: {exc.strerror or exc}"
    elif isinstance(exc, yaml.YAMLError):
        msg = yaml_problem(exc)
    elif isinstance(exc, KeyError) and len(exc.args) == 1:
        msg = str(exc.args[0])
    else:
        msg = str(exc)
    return " ".join(msg.split()) or type(exc).__name__


def debug_enabled(args: argparse.Namespace | None = None) -> bool:
    """``--debug`` was given (``args.debug``) or ``HERONAV_DEBUG`` is set (not ``""``/``0``)."""
    if getattr(args, "debug", False):
        return True
    return os.environ.get(DEBUG_ENV, "") not in ("", "0")


def run_command(func: Callable[[argparse.Namespace], Any], args: argparse.Namespace) -> int:
    """Run a subcommand handler; returns its exit code, or 2 after reporting an expected error.

    An expected error prints ``error: <what>: <why>`` on stderr (the traceback instead under
    :func:`debug_enabled`); any other exception propagates.
    """
    try:
        return int(func(args) or 0)
    except BaseException as exc:
        if not is_expected(exc):
            raise
        if debug_enabled(args):
            traceback.print_exception(exc, file=sys.stderr)
        else:
            print(f"error: {describe(exc)}", file=sys.stderr)
        return EXIT_USAGE


def command(func: Callable[[argparse.Namespace], Any]) -> Callable[[argparse.Namespace], int]:
    """Decorate a handler so that a direct call reports expected errors as
    :func:`run_command` does (``heronav.cli.main`` runs every handler through it anyway)."""

    @functools.wraps(func)
    def handler(args: argparse.Namespace) -> int:
        return run_command(func, args)

    return handler


@contextmanager
def user_input(*types: type[Exception]) -> Iterator[None]:
    """Within the block, a ``ValueError`` (or one of ``types``) is the user's: it is re-raised
    as :class:`UserInputError` with the same message (one line), chained to the original.

    Wrap a library call whose arguments come straight from the user (a loader of a named file,
    a lookup of a name), not a long computation whose ``ValueError`` would be a bug.
    """
    caught = types or (ValueError,)
    try:
        yield
    except UserInputError:
        raise
    except caught as exc:
        raise UserInputError(describe(exc)) from exc


def _int_at_least(lo: int, what: str) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if value < lo:
            raise argparse.ArgumentTypeError(f"expected {what}, got {value}")
        return value

    parse.__name__ = what.replace(" ", "_")
    return parse


positive_int = _int_at_least(1, "a positive integer")
"""argparse ``type``: an integer >= 1 (argparse reports anything else, exit status 2)."""

nonnegative_int = _int_at_least(0, "an integer >= 0")
"""argparse ``type``: an integer >= 0."""


def positive_float(text: str) -> float:
    """argparse ``type``: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}") from None
    if not (0.0 < value < float("inf")):
        raise argparse.ArgumentTypeError(f"expected a positive finite number, got {value}")
    return value


__all__ = [
    "DEBUG_ENV",
    "EXIT_USAGE",
    "FileFormatError",
    "UserInputError",
    "command",
    "debug_enabled",
    "describe",
    "is_expected",
    "nonnegative_int",
    "positive_float",
    "positive_int",
    "run_command",
    "user_input",
]
