"""Subcommands of this area (placeholder until the area lands)."""

from __future__ import annotations

import argparse
from typing import Any


def register(sub: Any) -> None:
    """Add this area's subparsers to ``sub`` (none yet)."""
    del sub


def _unused(args: argparse.Namespace) -> int:  # pragma: no cover
    return 0
