"""``palpate``: the one parser tree, built from :data:`~palpate.app.cli.commands.COMMANDS`."""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from ..._version import __version__
from .argtypes import protect_negative_numbers
from .commands import COMMANDS
from .errors import EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE, EXIT_USER_ERROR, print_error, user_errors

__all__ = ["main", "build_parser"]


def _command_of(argv: Sequence[str]) -> str | None:
    """The module of the command that ``argv`` names (its first word), or None."""
    if not argv or argv[0].startswith("-"):
        return None
    name = argv[0].replace("-", "_")
    return name if name in COMMANDS else None


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The ``palpate`` argument parser with all subcommands, or with only the command
    module ``only`` (a command's start-up then imports nothing the others need)."""
    parser = argparse.ArgumentParser(
        prog="palpate",
        description=(
            "Stiffness imaging with a soft continuum probe: estimate the tip load of a "
            "STIFF-FLOP-like appendage from its base force/torque sensor and chamber "
            "pressures. SI units (m, s, N, N·m, Pa gauge); frames in docs/conventions.md."),
    )
    parser.add_argument("--version", action="version", version=f"palpate {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS if only is None else (only,):
        mod = importlib.import_module(f"palpate.app.{name}")
        p = sub.add_parser(mod.NAME, help=mod.HELP, description=getattr(mod, "DESCRIPTION", None))
        mod.configure(p)
        p.set_defaults(_handler=mod.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code (table in :mod:`palpate.app.cli.errors`)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(_command_of(argv))
    try:
        args = parser.parse_args(protect_negative_numbers(argv))
    except SystemExit as exc:  # --help, --version, usage errors
        return int(exc.code) if isinstance(exc.code, int) else EXIT_USAGE
    handler = getattr(args, "_handler", None)
    if handler is None:
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    try:
        rc = handler(args)
    except user_errors() as err:
        print_error(err)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print("palpate: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    return EXIT_OK if rc is None else int(rc)
