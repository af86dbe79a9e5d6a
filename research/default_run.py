"""Question: what does a fresh `snakemake --cores 2` give on the embedded default (the loop only)?

Copies the project (without results, reports, logs, .snakemake or .venv) into a
temporary folder, runs ``snakemake --cores 2`` there with
``workflow.studies: false`` (the studies are measured by their own commands;
see docs/data/), and prints one JSON object: the wall time [s], the per-cast
and per-iteration rows of ``results/tables/peak_to_peak_summary.csv``
(``tables.<cast>.<iteration>``: n, mean_m, sd_m, reduction_pct, status), the
takes played and the rows of ``next_trials.csv``.

Run: ``python research/default_run.py [--keep DIR]``. The dated result is
``docs/data/default-run.json`` (docs/lab-loop.md quotes it).
"""

from __future__ import annotations

import argparse
import csv
import json
import shutil
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
SKIP = {"results", "reports", "logs", ".snakemake", ".venv", ".git", "data"}


def copy_project(dest: Path) -> None:
    """The repository's files a user's clone has, without any run's outputs."""
    for entry in ROOT.iterdir():
        if entry.name in SKIP or entry.name.endswith(".egg-info"):
            continue
        if entry.is_dir():
            shutil.copytree(entry, dest / entry.name, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(entry, dest / entry.name)
    (dest / "data" / "raw").mkdir(parents=True)


def _number(text: str) -> float | int | None:
    if text == "":
        return None
    value = float(text)
    return int(value) if value.is_integer() and "." not in text else value


def summary_rows(path: Path) -> dict[str, dict[str, dict[str, Any]]]:
    """``peak_to_peak_summary.csv`` as {cast: {iteration: row}}."""
    out: dict[str, dict[str, dict[str, Any]]] = {}
    with path.open(newline="", encoding="utf-8") as fh:
        for row in csv.DictReader(fh):
            out.setdefault(row["cast"], {})[row["iteration"]] = {
                "n": int(row["n"]),
                "mean_m": _number(row["mean_m"]),
                "sd_m": _number(row["sd_m"]),
                "reduction_pct": _number(row["reduction_pct"]),
                "status": row["status"],
            }
    return out


def run(folder: Path) -> dict[str, Any]:
    """Run the workflow in ``folder`` and read what a user reads."""
    t0 = time.perf_counter()
    subprocess.run(
        ["snakemake", "--cores", "2", "--config", 'workflow={"studies": false}'],
        cwd=folder,
        check=True,
        capture_output=True,
    )
    wall = time.perf_counter() - t0
    tables = folder / "results" / "tables"
    with (tables / "next_trials.csv").open(newline="", encoding="utf-8") as fh:
        plan = list(csv.DictReader(fh))
    return {
        "command": "snakemake --cores 2 --config 'workflow={\"studies\": false}'",
        "wall_s": round(wall, 1),
        "takes": len(list((folder / "results" / "synthetic").glob("*.csv"))),
        "tables": summary_rows(tables / "peak_to_peak_summary.csv"),
        "next_trials": plan,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--keep", type=Path, help="run in this (new) folder and keep it")
    args = parser.parse_args()
    if args.keep:
        args.keep.mkdir(parents=True)
        copy_project(args.keep)
        result = run(args.keep)
    else:
        with tempfile.TemporaryDirectory() as tmp:
            copy_project(Path(tmp))
            result = run(Path(tmp))
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
