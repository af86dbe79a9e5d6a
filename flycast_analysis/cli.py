"""The ``flycast`` command: argument parsing, exit codes, one clear line per error.

Every subcommand lives in :mod:`flycast_analysis.commands`. A subcommand
returns an exit code; the project's own errors (:class:`FlycastError`) and
file-system errors become exit code 1 and a single line on stderr that names
the file (and line/column or config key) - never a traceback. A failure of the
machine (disk full, I/O error, no memory: :func:`~.errors.is_machine_error`)
exits 74 instead, so the workflow fails the step rather than reject the input.

Start-up cost: only the module of the subcommand being run is imported; the
other subcommands are listed from :data:`~flycast_analysis.commands.COMMANDS`
(name and help), so ``flycast --help`` imports no scipy, pandas, matplotlib or
numba, and ``flycast analyze`` none of matplotlib or numba.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence
from typing import Any

from . import __version__
from .commands import COMMANDS, PIPELINE
from .errors import (
    EXIT_MACHINE_ERROR,
    MACHINE_ERROR_MARK,
    FlycastError,
    is_machine_error,
)


def _chosen_command(argv: Sequence[str]) -> tuple[str | None, str | None]:
    """(the subcommand ``argv`` names, the pipeline step if it is ``pipeline``), each if known."""
    words = [w for w in argv if not w.startswith("-")]
    if not words:
        return None, None
    if words[0] == "pipeline":
        step = words[1] if len(words) > 1 and words[1] in PIPELINE else None
        return "pipeline", step
    return (words[0] if words[0] in COMMANDS else None), None


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The argument parser; with ``argv``, only the chosen subcommand's module is imported.

    Without ``argv`` every subcommand module is imported and registered (the
    complete parser, for documentation and tests). With ``argv``, the module of
    the subcommand ``argv`` names registers its subparsers; every other
    subcommand is a placeholder with its name and help, enough for the top-level
    ``--help`` listing and for argparse's "invalid choice" message. The
    workflow's own steps are under ``flycast pipeline`` (:data:`PIPELINE`).
    """
    parser = argparse.ArgumentParser(
        prog="flycast",
        description="Fly-casting rod-tip analysis and the lab's shaping loop.",
    )
    parser.add_argument("--version", action="version", version=f"flycast {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    chosen, step = _chosen_command(argv) if argv is not None else (None, None)
    full = argv is None
    _add(sub, COMMANDS, chosen if not full else None, full)
    pipe = sub.add_parser(
        "pipeline",
        help="the workflow's own steps (tables, report, synthetic takes, ...)",
        description="The steps the Snakemake workflow runs; a user rarely calls them.",
    )
    pipe_sub = pipe.add_subparsers(dest="step", metavar="STEP", required=True)
    if full or chosen == "pipeline":
        _add(pipe_sub, PIPELINE, step, full)
    return parser


def _add(sub: Any, table: dict[str, tuple[str, str]], chosen: str | None, full: bool) -> None:
    registered: set[str] = set()
    for command, (module, help_text) in table.items():
        if module in registered:
            continue
        if full or (chosen in table and table[chosen][0] == module):
            importlib.import_module(module).register(sub)
            registered.add(module)
        else:
            sub.add_parser(command, help=help_text)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``flycast`` console script."""
    # One BLAS thread unless the caller says otherwise (Snakemake sets these to
    # the job's threads): the matrices here are small (a 113 x 58 Hankel SVD),
    # and OpenBLAS's extra threads only spin, about 0.4 s of CPU time per
    # `flycast analyze`. Before numpy is imported, so that it takes effect.
    for var in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # not OMP: numba's prange
        os.environ.setdefault(var, "1")
    words = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(words)
    args = parser.parse_args(words)
    try:
        return int(args.func(args))
    except FlycastError as exc:
        print(f"flycast {_name(args)}: error: {exc}", file=sys.stderr)
        return 1
    except (OSError, MemoryError) as exc:
        fname = getattr(exc, "filename", None)
        where = f"{fname}: " if fname is not None else ""
        what = getattr(exc, "strerror", None) or str(exc) or type(exc).__name__
        if is_machine_error(exc):
            # disk full, I/O error, ...: fail the step, never reject the trial
            print(f"flycast {_name(args)}: {MACHINE_ERROR_MARK}: {where}{what}", file=sys.stderr)
            return EXIT_MACHINE_ERROR
        print(f"flycast {_name(args)}: error: {where}{what}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"flycast {_name(args)}: interrupted", file=sys.stderr)
        return 130


def _name(args: argparse.Namespace) -> str:
    """The command's name in a message: ``analyze``, or ``pipeline tables``."""
    step = getattr(args, "step", None)
    return f"{args.command} {step}" if args.command == "pipeline" and step else str(args.command)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
