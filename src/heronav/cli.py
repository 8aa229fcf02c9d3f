"""The ``heronav`` command line: one entry point, one subcommand module per layer.

Each module listed in ``SUBCOMMANDS`` exposes ``register(subparsers)``, which adds its parser and
sets ``func`` on it; ``func(args)`` returns the process exit code.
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
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in SUBCOMMANDS:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "func"):
        parser.print_help()
        return 0
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
