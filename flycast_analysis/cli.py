"""The ``flycast`` command: argument parsing, exit codes, one clear line per error.

Every subcommand lives in :mod:`flycast_analysis.commands`. A subcommand
returns an exit code; the project's own errors (:class:`FlycastError`) and
file-system errors become exit code 1 and a single line on stderr that names
the file (and line/column or config key) - never a traceback. A failure of the
machine (disk full, I/O error, no memory: :func:`~.errors.is_machine_error`)
exits 74 instead, so the workflow fails the step rather than reject the input.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from . import __version__
from .commands import COMMAND_MODULES
from .errors import (
    EXIT_MACHINE_ERROR,
    MACHINE_ERROR_MARK,
    FlycastError,
    is_machine_error,
)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every registered subcommand."""
    parser = argparse.ArgumentParser(
        prog="flycast",
        description="Fly-casting rod-tip analysis and trajectory shaping.",
    )
    parser.add_argument("--version", action="version", version=f"flycast {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``flycast`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except FlycastError as exc:
        print(f"flycast {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except (OSError, MemoryError) as exc:
        fname = getattr(exc, "filename", None)
        where = f"{fname}: " if fname is not None else ""
        what = getattr(exc, "strerror", None) or str(exc) or type(exc).__name__
        if is_machine_error(exc):
            # disk full, I/O error, ...: fail the step, never reject the trial
            print(f"flycast {args.command}: {MACHINE_ERROR_MARK}: {where}{what}", file=sys.stderr)
            return EXIT_MACHINE_ERROR
        print(f"flycast {args.command}: error: {where}{what}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"flycast {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
