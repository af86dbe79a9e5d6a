"""Question: how far apart are two runs' outputs of the same command (before and after a change)?

Compares two JSON files number by number (every numeric leaf, by its path;
wall-time fields are left out) or two CSV files column by column (the numeric
columns), and prints for each pair the count of numbers, how many differ by
more than ``--rel`` relative, and the worst relative difference with its path
and both values. This is how a change that must leave a study's numbers alone
(to the bit, or to 1e-9 relative) is checked: run the command on both commits,
then compare.

Run: ``python research/compare_outputs.py BEFORE AFTER [BEFORE AFTER ...] [--rel 1e-9]``.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

#: Fields that are times of this machine, not results.
_TIMING_WORDS = ("wall", "seconds", "_s_runs", "elapsed")


def numeric_leaves(value: Any, path: str = "") -> Iterator[tuple[str, float]]:
    """(path, number) of every number in a parsed JSON value (booleans are not numbers)."""
    if isinstance(value, dict):
        for key, item in value.items():
            yield from numeric_leaves(item, f"{path}.{key}")
    elif isinstance(value, list):
        for i, item in enumerate(value):
            yield from numeric_leaves(item, f"{path}[{i}]")
    elif isinstance(value, int | float) and not isinstance(value, bool):
        yield path, float(value)


def csv_leaves(path: Path) -> Iterator[tuple[str, float]]:
    """(column[row], number) of every numeric cell of a CSV file (``#`` lines skipped)."""
    with path.open(encoding="utf-8", newline="") as fh:
        rows = csv.DictReader(line for line in fh if not line.startswith("#"))
        for i, row in enumerate(rows):
            for column, cell in row.items():
                try:
                    yield f"{column}[{i}]", float(cell)
                except (TypeError, ValueError):
                    continue


def relative(a: float, b: float) -> float:
    """|a - b| / max(|a|, |b|) (0 for equal values, NaN against NaN included)."""
    if a == b or (math.isnan(a) and math.isnan(b)):
        return 0.0
    return abs(a - b) / max(abs(a), abs(b), 1e-300)


def compare(before: Path, after: Path, rel: float) -> dict[str, Any]:
    """The comparison of one pair of files (module docstring)."""
    if before.suffix == ".csv":
        a, b = dict(csv_leaves(before)), dict(csv_leaves(after))
    else:
        a = dict(numeric_leaves(json.loads(before.read_text(encoding="utf-8"))))
        b = dict(numeric_leaves(json.loads(after.read_text(encoding="utf-8"))))
    keys = [k for k in a if k in b and not any(w in k for w in _TIMING_WORDS)]
    diffs = {k: relative(a[k], b[k]) for k in keys}
    worst = max(keys, key=lambda k: diffs[k], default=None)
    return {
        "before": str(before),
        "after": str(after),
        "numbers": len(keys),
        "only_in_one": len(set(a) ^ set(b)),
        f"differ_over_{rel:g}": sum(d > rel for d in diffs.values()),
        "bitwise_equal": all(d == 0.0 for d in diffs.values()),
        "worst": None
        if worst is None
        else {"path": worst, "relative": diffs[worst], "before": a[worst], "after": b[worst]},
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("files", nargs="+", type=Path, help="BEFORE AFTER pairs")
    ap.add_argument("--rel", type=float, default=1e-9, help="relative tolerance to count")
    args = ap.parse_args()
    if len(args.files) % 2:
        ap.error("give the files in BEFORE AFTER pairs")
    pairs = zip(args.files[::2], args.files[1::2], strict=True)
    for before, after in pairs:
        print(json.dumps(compare(before, after, args.rel)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
