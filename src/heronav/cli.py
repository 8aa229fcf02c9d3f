"""The ``heronav`` command line: one entry point, one subcommand module per layer.

Each module listed in ``SUBCOMMANDS`` exposes ``register(subparsers)``, which adds its parser and
sets ``func`` on it; ``func(args)`` returns the process exit code. :func:`main` runs it through
:func:`heronav.common.errors.run_command`: an expected error (a bad config value or YAML text, a
missing or corrupt file, an out-of-range argument, an unknown name) becomes one line on stderr,
``error: <what>: <why>``, and exit status 2; ``heronav --debug`` or ``HERONAV_DEBUG=1`` shows its
traceback instead. Any other exception (a bug) propagates with its traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

SUBCOMMANDS: tuple[str, ...] = (
    "heronav.layouts.cli",
    "heronav.predict.cli",
    "heronav.bench.cli",
    "heronav.train.cli",
)


def build_parser() -> argparse.ArgumentParser:
    """Build the top-level parser with every registered subcommand."""
    from heronav import __version__

    parser = argparse.ArgumentParser(prog="heronav", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"heronav {__version__}")
    parser.add_argument(
        "--debug",
        action="store_true",
        help="show the traceback of an input error instead of one line (also HERONAV_DEBUG=1)",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in SUBCOMMANDS:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit code (2 for an input error, reported on one line)."""
    from heronav.common.errors import run_command

    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "func"):
        parser.print_help()
        return 0
    return run_command(args.func, args)


if __name__ == "__main__":
    sys.exit(main())
