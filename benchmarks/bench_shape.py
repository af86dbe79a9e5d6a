"""Benchmark: ``flycast shape --simulate --iteration 3`` in a fresh process (goal <= 10 s wall).

Runs ``flycast shape --simulate --cast forward --iteration 3 -o TMP/forward_iter3.csv
--quiet`` (the package defaults: the twin update, the simulator playing the lab
with 2 repeats and 2 probes per iteration, the twin starting from a model off
by ``studies.twin_model_error_pct``) ``--repeat`` times, each in a new process,
and prints one JSON object: wall_s (least wall time [s]), wall_s_runs, cpu_s
(least CPU time [s]), the casts simulated and their time at the batch
simulator's floor (``benchmarks/_bench.py``), goal_s, and the load average.

Usage: ``python benchmarks/bench_shape.py [--repeat 3] [--cast forward]``
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

from _bench import batch_floor_ms, best_of, load_average, load_fields, timed_report

GOAL_S = 10.0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--cast", default="forward")
    args = ap.parse_args()
    load0 = load_average()
    floor = batch_floor_ms()
    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / f"{args.cast}_iter3.csv")
        cmd = ["shape", "--simulate", "--cast", args.cast, "--iteration", "3", "-o", out]
        run = best_of([*cmd, "--quiet"], args.repeat, cwd=tmp)
    report = {
        "command": f"flycast shape --simulate --cast {args.cast} --iteration 3 -o OUT.csv --quiet",
        **timed_report(run, GOAL_S, floor),
        **load_fields(load0),
    }
    print(json.dumps(report))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
