"""Benchmark: ``flycast study sweep`` (Fig. 8's gamma_in x beta grid) in a fresh process.

Goal: <= 8 s wall on 2 cores. Runs ``flycast study sweep -o
TMP/sweep.json --quiet`` (the configured grid, default 15 x 15 = 225 cases at
n_max = 3, on ``--workers`` worker processes) ``--repeat`` times, each in a
new process (interpreter start, imports, the figure and the CSV included), and
prints one JSON object: wall_s (the least wall time [s]), wall_s_runs, cpu_s
(the least CPU time of the run and its workers [s]), the casts simulated
(the workers' included) and their time at the batch simulator's floor
(``benchmarks/_bench.py``), cases, iterations, workers, failed_cases, the best
grid point, goal_s and the load average.

Usage: python benchmarks/bench_sweep.py [--config FILE] [--workers 2] [--n-max 3] [--repeat 3]
[--out SWEEP.json]
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path

from _bench import batch_floor_ms, best_of, load_average, load_fields, timed_report

GOAL_S = 8.0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", help="YAML config over the defaults")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--n-max", type=int, default=3)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", help="also write the sweep JSON here")
    args = ap.parse_args()
    load0 = load_average()
    floor = batch_floor_ms()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "sweep.json"
        cmd = ["study", "sweep", "-o", str(out), "--quiet", "--workers", str(args.workers)]
        cmd += ["--n-max", str(args.n_max)]
        if args.config:
            cmd += ["--config", str(Path(args.config).resolve())]
        run = best_of(cmd, args.repeat, cwd=tmp)
        d = json.loads(out.read_text(encoding="utf-8"))
        if args.out:
            shutil.copyfile(out, args.out)
    report = {
        "command": "flycast study sweep -o OUT.json --quiet",
        "cases": d["cases"],
        "iterations": args.n_max,
        "workers": args.workers,
        **timed_report(run, GOAL_S, floor),
        "failed_cases": d["failed_cases"],
        "best": d["best"],
        **load_fields(load0),
    }
    print(json.dumps(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
