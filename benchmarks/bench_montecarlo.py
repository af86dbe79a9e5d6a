"""Benchmark: ``flycast study montecarlo --n 1000`` in a fresh process (goal <= 10 s wall).

Runs ``flycast study montecarlo -o TMP/montecarlo.json --n N --quiet`` (the
package defaults otherwise: the robot's twin design after
``studies.montecarlo.iterations``, ZVD and EI, on N drawn rods plus the
nominal one, each also unshaped: 4 (N + 1) casts besides the design's)
``--repeat`` times, each in a new process, and prints one JSON object: wall_s
(least wall time [s]), wall_s_runs, cpu_s, the casts simulated and their time
at the batch simulator's floor (``benchmarks/_bench.py``), the robot's median
reduction (a check that the run did its work), goal_s and the load average.

Usage: ``python benchmarks/bench_montecarlo.py [--n 1000] [--repeat 3]``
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
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    load0 = load_average()
    floor = batch_floor_ms()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "montecarlo.json"
        cmd = ["study", "montecarlo", "-o", str(out), "--n", str(args.n), "--quiet"]
        run = best_of(cmd, args.repeat, cwd=tmp)
        d = json.loads(out.read_text(encoding="utf-8"))
    robot = d["methods"].get("robot", {})
    report = {
        "command": f"flycast study montecarlo -o OUT.json --n {args.n} --quiet",
        "rods": args.n,
        **timed_report(run, GOAL_S, floor),
        "robot_median_reduction_pct": robot.get("percentiles_pct", {}).get("p50"),
        **load_fields(load0),
    }
    print(json.dumps(report))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
