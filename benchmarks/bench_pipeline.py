"""Benchmark: a workflow run over N synthetic takes dropped into data/raw.

Makes a copy of the project (Snakefile, workflow/, config/, profiles/) in a
temporary folder, writes N takes into its ``data/raw`` (``forward_before_K.csv``:
the package's synthetic 2 s "before" trial of the forward cast; ``--distinct``
of them are simulated with their own seeds and copied round-robin to the N
names, so the run analyses N files of the same size and kind), switches the
studies off (``workflow.studies: false``), and times ``snakemake --cores 2``
(the default profile; shaping, the tables and the HTML/PDF report included).
The analysis jobs are the project config's ``workflow.analyze_batch`` (``auto``:
what a user who drops N takes gets) unless ``--batch K`` sets K per job.

Prints one JSON object: trials, wall_s (the snakemake run, wall time [s]),
s_per_trial (wall_s / trials), cpu_s (user + system CPU time of the run and
all its processes [s]), jobs and ok. The machine may be shared: run it alone,
and take the minimum of a few runs.

Usage: ``python benchmarks/bench_pipeline.py --trials 100 [--batch K] [--distinct 8] [--cores 2]
[--keep DIR]``
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

from flycast_analysis.config import load_config
from flycast_analysis.studies import make_trial

REPO = Path(__file__).resolve().parents[1]


def workspace(dest: Path, n: int, distinct: int, batch: int | str) -> None:
    """The project copy with ``n`` takes in data/raw, the studies off, ``batch`` per job."""
    dest.mkdir(parents=True, exist_ok=True)
    shutil.copy2(REPO / "Snakefile", dest / "Snakefile")
    for sub in ("workflow", "config", "profiles"):
        shutil.copytree(REPO / sub, dest / sub, ignore=shutil.ignore_patterns("__pycache__"))
    cfg_path = dest / "config" / "config.yaml"
    cfg = yaml.safe_load(cfg_path.read_text())
    cfg["workflow"]["studies"] = False
    cfg["workflow"]["analyze_batch"] = batch
    cfg_path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    raw = dest / "data" / "raw"
    raw.mkdir(parents=True)
    pkg_cfg = load_config(None)
    made = []
    for k in range(min(n, distinct)):
        path = dest / "takes" / f"take{k}.csv"
        path.parent.mkdir(exist_ok=True)
        make_trial(pkg_cfg, cast="forward", condition="before", seed=1000 + k, out_path=path)
        made.append(path)
    for k in range(n):
        shutil.copy2(made[k % len(made)], raw / f"forward_before_{k + 1}.csv")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--trials", type=int, default=100)
    ap.add_argument("--distinct", type=int, default=8, help="takes simulated (then copied)")
    ap.add_argument("--cores", type=int, default=2)
    ap.add_argument(
        "--batch",
        default="auto",
        help="workflow.analyze_batch: K trials per job, or auto (the project default)",
    )
    ap.add_argument("--keep", help="make the workspace here and keep it")
    args = ap.parse_args()
    tmp = None if args.keep else tempfile.TemporaryDirectory()
    ws = Path(args.keep) if args.keep else Path(tmp.name) / "ws"  # type: ignore[union-attr]
    try:
        batch = args.batch if args.batch == "auto" else int(args.batch)
        workspace(ws, args.trials, args.distinct, batch)
        env = {
            **os.environ,
            "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}",
        }
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        proc = subprocess.run(
            ["snakemake", "--cores", str(args.cores)],
            cwd=ws,
            capture_output=True,
            text=True,
            env=env,
        )
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        jobs = proc.stderr.count("Finished jobid")
        if proc.returncode != 0:
            print(proc.stderr[-3000:], file=sys.stderr)
        print(
            json.dumps(
                {
                    "trials": args.trials,
                    "analyze_batch": batch,
                    "wall_s": round(wall, 2),
                    "s_per_trial": round(wall / args.trials, 3),
                    "cpu_s": round(cpu, 2),
                    "jobs": jobs,
                    "ok": proc.returncode == 0,
                }
            )
        )
        return 0 if proc.returncode == 0 else 1
    finally:
        if tmp is not None:
            tmp.cleanup()


if __name__ == "__main__":
    raise SystemExit(main())
