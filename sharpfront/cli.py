"""The ``sharpfront`` command line.

Each sub-command lives in its own module under :mod:`sharpfront.commands` and defines
``NAME``, ``HELP``, ``configure(parser)`` and ``main(args) -> int``. Modules are discovered
automatically, so adding a command never edits this file. Command modules import heavy
dependencies inside ``main`` only, keeping ``sharpfront --help`` fast.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from . import __version__, commands


def _command_modules():
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if not info.name.startswith("_"):
            yield importlib.import_module(f"{commands.__name__}.{info.name}")


def build_parser() -> argparse.ArgumentParser:
    """Return the top-level argument parser with every discovered sub-command."""
    parser = argparse.ArgumentParser(
        prog="sharpfront",
        description="Sharp-interface coarsening of electrostatically driven granular media.",
    )
    parser.add_argument("--version", action="version", version=f"sharpfront {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for mod in _command_modules():
        p = sub.add_parser(mod.NAME, help=mod.HELP, description=mod.HELP)
        mod.configure(p)
        p.set_defaults(_main=mod.main)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "_main", None) is None:
        parser.print_help()
        return 0
    try:
        return int(args._main(args) or 0)
    except (ValueError, TypeError, FileNotFoundError) as exc:
        print(f"sharpfront {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
