"""``flycast check-config [--config FILE]``: check a configuration without running anything.

Loads the file over the defaults (:func:`flycast_analysis.config.load_config`:
unknown keys, wrong types) and runs every range check
(:func:`flycast_analysis.run.check_config`). Prints ``OK`` and exits
0, or exits 1 with one line naming the dotted key and the bad value.
"""

from __future__ import annotations

import argparse
from typing import Any

from ..config import load_config
from ..run import check_config


def register(sub: Any) -> None:
    """Add ``check-config`` to the ``flycast`` subparsers ``sub``."""
    p = sub.add_parser(
        "check-config",
        help="check a config file (keys, types, ranges) without running anything",
        description="Load FILE over the built-in defaults and check every key, type and "
        "range; print OK, or one line naming the bad key and value (exit code 1).",
    )
    p.add_argument("--config", metavar="FILE", help="YAML config over the built-in defaults")
    p.set_defaults(func=run_check_config)


def run_check_config(args: argparse.Namespace) -> int:
    """Run ``flycast check-config``; returns the exit code."""
    cfg = load_config(args.config)
    check_config(cfg, source=args.config)
    print("OK")
    return 0
