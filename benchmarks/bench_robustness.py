"""Benchmark: ``flycast study robustness`` in a fresh process (goal <= 8 s wall on 2 cores).

Runs ``flycast study robustness -o TMP/robustness.json --quiet`` (the package
defaults: the paper's, the robust ILC's and the twin's loops, n = 3, then every
method's file on 9 rods) ``--repeat`` times, each in a new process, and prints
one JSON object: wall_s (the least wall time [s]; interpreter start, imports
and the figure included), wall_s_runs, cpu_s (the least CPU time, every
thread [s]), the casts it simulated and their time at the batch simulator's
floor (``benchmarks/_bench.py``), goal_s, and the load average before and
after (a shared machine: run it alone).

Usage: ``python benchmarks/bench_robustness.py [--repeat 3]``
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

from _bench import batch_floor_ms, best_of, load_average, load_fields, timed_report

GOAL_S = 8.0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    load0 = load_average()
    floor = batch_floor_ms()
    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / "robustness.json")
        run = best_of(["study", "robustness", "-o", out, "--quiet"], args.repeat, cwd=tmp)
    report = {
        "command": "flycast study robustness -o OUT.json --quiet",
        **timed_report(run, GOAL_S, floor),
        **load_fields(load0),
    }
    print(json.dumps(report))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
