"""Regenerate the JSON files the docs quote (``docs/data/``) with the commands that give them.

Question: what do the commands the docs quote give on today's code? Each entry
of ``docs/data/commands.yaml`` names a command (``{out}``: the file to write;
``{config}``: a YAML file written from the entry's ``config`` mapping;
``{tmp}``: a temporary folder for the files a command writes beside) and how
it is checked (``rerun``: ``test``, ``research``, ``timing``).
This script runs the entries named on the command line (all but ``timing``
ones by default) from the repository's root and writes their output to
``docs/data/`` (or ``--out-dir``). ``tests/docs/test_quoted_numbers.py``
runs the ``test`` entries the same way and checks that the numbers the docs
quote have not drifted.

Run: ``python research/docs_data.py [NAME ...] [--out-dir DIR] [--kind test]``.
The dated results are the files of ``docs/data/`` themselves (their dates are
in ``docs/data/commands.yaml``'s comments and the git history).
"""

from __future__ import annotations

import argparse
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "docs" / "data"


def entries() -> dict[str, dict[str, Any]]:
    """The entries of ``docs/data/commands.yaml``, by data file name."""
    return yaml.safe_load((DATA / "commands.yaml").read_text(encoding="utf-8")) or {}


def regenerate(name: str, out: Path, timeout_s: float = 1800.0) -> None:
    """Run the command of entry ``name`` from the repository's root, writing ``out``."""
    entry = entries()[name]
    with tempfile.TemporaryDirectory() as tmp:
        config = Path(tmp) / "config.yaml"
        config.write_text(yaml.safe_dump(entry.get("config") or {}), encoding="utf-8")
        # the command writes into the temporary folder (studies put their CSV and
        # figures beside the JSON); only the JSON is kept
        written = Path(tmp) / name
        command = entry["command"].format(
            out=shlex.quote(str(written)), config=shlex.quote(str(config)), tmp=shlex.quote(tmp)
        )
        argv = shlex.split(command)
        if argv[0] == "python":
            argv[0] = sys.executable
        done = subprocess.run(
            argv, cwd=ROOT, capture_output=True, text=True, timeout=timeout_s, check=False
        )
        if done.returncode != 0:
            raise SystemExit(f"{name}: {command} exited {done.returncode}: {done.stderr.strip()}")
        text = done.stdout if "{out}" not in entry["command"] else written.read_text("utf-8")
        out.write_text(text, encoding="utf-8")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help="data files to regenerate (default: all)")
    parser.add_argument("--out-dir", type=Path, default=DATA)
    parser.add_argument("--kind", choices=["test", "research"], default=None)
    args = parser.parse_args()
    known = entries()
    names = args.names or [
        n
        for n, e in known.items()
        if e.get("rerun") != "timing" and (args.kind is None or e.get("rerun") == args.kind)
    ]
    for name in names:
        if name not in known:
            raise SystemExit(f"{name}: not in docs/data/commands.yaml")
        print(f"{name}: {known[name]['command']}", file=sys.stderr)
        regenerate(name, args.out_dir / name)


if __name__ == "__main__":
    main()
