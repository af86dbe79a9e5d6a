"""Benchmark: reading a robot trajectory CSV of N rows (``read_trajectory_csv``), time and memory.

Writes (in a temporary folder) a valid trajectory CSV of ``--rows`` rows at 1 kHz (a smooth
rest-to-rest move, ``%.9g`` values as ``write_trajectory_csv`` writes them, no sidecar), then
reads it with :func:`flycast_analysis.io.read_trajectory_csv` in a fresh process, once per size.

Prints one JSON object: for each size, ``rows``, ``bytes`` (file size), ``wall_s`` (the read,
measured inside the child), ``peak_rss_mb`` (the child's peak resident memory [MiB], which
includes the interpreter and numpy, about 40 MiB) and ``outcome`` (``read N rows`` or the
first words of the refusal).

Usage: ``python benchmarks/bench_trajectory_read.py [--rows 2000 200000 1000000]``
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from flycast_analysis.io import COLUMNS

_CHILD = """
import json, resource, sys, time
t0 = time.perf_counter()
try:
    from flycast_analysis.io import read_trajectory_csv
    t = read_trajectory_csv(sys.argv[1])[0]
    outcome = f"read {t.size} rows"
except Exception as exc:  # the benchmark reports any outcome
    outcome = f"{type(exc).__name__}: {str(exc)[:160]}"
wall = time.perf_counter() - t0
rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps({"wall_s": round(wall, 3), "peak_rss_mb": round(rss, 1), "outcome": outcome}))
"""


def write_rows(path: Path, n: int) -> None:
    """A rest-to-rest move q0 + A s(t/T) at 1 kHz, written in chunks as ``%.9g``."""
    T = (n - 1) / 1000.0
    amp = np.array([0.2, 0.5, 1.0])
    with path.open("w", encoding="utf-8") as fh:
        fh.write(",".join(COLUMNS) + "\n")
        for start in range(0, n, 100_000):
            t = np.arange(start, min(n, start + 100_000)) / 1000.0
            u = (t / T)[:, None]
            q = 0.1 + amp * (10 * u**3 - 15 * u**4 + 6 * u**5)
            qd = amp * (30 * u**2 - 60 * u**3 + 30 * u**4) / T
            qdd = amp * (60 * u - 180 * u**2 + 120 * u**3) / T**2
            np.savetxt(fh, np.column_stack([t, q, qd, qdd]), fmt="%.9g", delimiter=",")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, nargs="+", default=[2_000, 200_000, 1_000_000])
    args = ap.parse_args()
    out: dict[str, dict] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.rows:
            path = Path(tmp) / f"traj_{n}.csv"
            write_rows(path, n)
            proc = subprocess.run(
                [sys.executable, "-c", _CHILD, str(path)], capture_output=True, text=True
            )
            res = json.loads(proc.stdout.strip().splitlines()[-1])
            out[str(n)] = {"rows": n, "bytes": path.stat().st_size, **res}
            path.unlink()
    print(json.dumps(out))


if __name__ == "__main__":
    main()
