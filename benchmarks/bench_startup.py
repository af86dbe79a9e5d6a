"""Benchmark: ``flycast analyze`` of a 2 s take in a fresh process (target <= 0.8 s).

Writes (in a temporary folder) the default synthetic take of the forward cast
(``forward_iter0_1``: 2 s at 120 Hz, as ``benchmarks/bench_analyze.py``), then
runs ``flycast analyze TAKE -o OUT`` (plus ``--track-out`` with ``--track``,
and ``--config FILE`` with ``--config``) ``--repeat`` times, each in a new
process, and once more under ``python -X importtime``.

Prints one JSON object: wall_s_min (minimum wall time [s]), cpu_s_min (minimum
user + system CPU time of the process [s]; the machine may be shared), runs,
goal_s, import_ms (the self import time of each top-level package summed over
its modules [ms], largest first; Python's own modules under their names),
import_total_ms, whether the command loaded numba, matplotlib, pandas or
scipy.optimize (``loaded``), the casts it simulated (none: an analysis reads a
take) with the batch simulator's floor (``benchmarks/_bench.py``), and the
load average.

Usage: ``python benchmarks/bench_startup.py [--repeat 5] [--track] [--config FILE]``
"""

from __future__ import annotations

import argparse
import json
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _bench import batch_floor_ms, cost_report, load_average, run_command

from flycast_analysis.config import load_config
from flycast_analysis.iteration import make_trial

GOAL_S = 0.8
#: Packages the analysis path should not need (lazy imports keep them out).
WATCHED = ("numba", "matplotlib", "pandas", "scipy.optimize", "pyarrow")

_IMPORT_LINE = re.compile(r"import time:\s+(\d+) \|\s+\d+ \|\s*(\S+)")


def loaded_modules(cmd: list[str]) -> dict[str, bool]:
    """Which of :data:`WATCHED` the command imports (``python -X importtime``)."""
    proc = subprocess.run(
        [sys.executable, "-X", "importtime", *cmd], capture_output=True, text=True, check=True
    )
    names = {m.group(2) for m in map(_IMPORT_LINE.match, proc.stderr.splitlines()) if m}
    return {w: w in names for w in WATCHED}


def import_breakdown(cmd: list[str]) -> dict[str, float]:
    """Self import time [ms] per top-level package of ``cmd`` (``python -X importtime``).

    The ``flycast`` script itself is run (not ``-c``, which would put the
    current folder first on the import path), so the same package is measured.
    """
    proc = subprocess.run(
        [sys.executable, "-X", "importtime", *cmd],
        capture_output=True,
        text=True,
        check=True,
    )
    totals: dict[str, float] = {}
    for line in proc.stderr.splitlines():
        m = _IMPORT_LINE.match(line)
        if m and m.group(2) != "imported":
            root = m.group(2).split(".")[0]
            totals[root] = totals.get(root, 0.0) + int(m.group(1)) / 1e3
    return dict(sorted(((k, round(v, 1)) for k, v in totals.items()), key=lambda kv: -kv[1]))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--track", action="store_true", help="also write the track (--track-out)")
    ap.add_argument("--config", help="YAML config passed to flycast analyze")
    args = ap.parse_args()
    load0 = load_average()
    with tempfile.TemporaryDirectory() as tmp:
        take = Path(tmp) / "forward_iter0_1.csv"
        make_trial(load_config(None), take="forward_iter0_1", seed=1, out_path=take)
        flycast = str(Path(sys.executable).with_name("flycast"))
        cmd = [flycast, "analyze", str(take), "-o", str(Path(tmp) / "out.json")]
        if args.track:
            cmd += ["--track-out", str(Path(tmp) / "track.parquet")]
        if args.config:
            cmd += ["--config", args.config]
        wall, cpu = [], []
        for _ in range(args.repeat):
            r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            w0 = time.perf_counter()
            subprocess.run(cmd, capture_output=True, check=True)
            wall.append(time.perf_counter() - w0)
            r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu.append(r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime)
        imports = import_breakdown(cmd)
        loaded = loaded_modules(cmd)
        counted = run_command(cmd[1:], cwd=tmp)
    floor = batch_floor_ms()
    print(
        json.dumps(
            {
                "wall_s_min": round(min(wall), 3),
                "cpu_s_min": round(min(cpu), 3),
                "runs": args.repeat,
                "goal_s": GOAL_S,
                "goal_met": min(wall) <= GOAL_S,
                "track_out": args.track,
                "config": args.config,
                "import_ms": dict(list(imports.items())[:8]),
                "import_total_ms": round(sum(imports.values()), 1),
                "loaded": loaded,
                **cost_report(min(wall), counted["casts"], floor),
                "load_average_1min": load0,
                "load_average_1min_end": load_average(),
            }
        )
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
