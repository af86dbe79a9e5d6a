"""Benchmark: the in-process analysis of one 2 s synthetic take (target <= 15 ms).

Writes (in a temporary folder) the default synthetic take of the forward cast
(``forward_iter0_1``, ``flycast pipeline make-takes``'s: 2.0 s at 120 Hz, 241 frames, 8
labeled markers Rod:J0 ... Rod:J4, Rod:Tip, Arm:Shoulder, Arm:Elbow; 0.1 mm
noise), then times ``analyze_file`` (read, track, RSP, identification,
peak-to-peak; the defaults of the package config) ``--repeat`` times after one
warm-up call.

The figure is CPU time (``time.process_time``), the minimum over the repeats:
the machine is shared, and the minimum CPU time is the least disturbed
measure of the work. BLAS runs on one thread (``OPENBLAS_NUM_THREADS=1`` and
friends, set here before numpy is imported, unless already set), as in a
workflow job (Snakemake sets them to the job's threads): on these matrices
(a 113 x 58 Hankel SVD) more threads only spin and add CPU time.

Prints one JSON object: ms_per_trial (minimum CPU time [ms]), wall_ms_min
(minimum wall time [ms]), repeats, frames, markers, blas_threads and the
1-minute load average. (``benchmarks/bench_startup.py`` times the same take
in a fresh ``flycast analyze`` process.)

Usage: ``python benchmarks/bench_analyze.py [--repeat 30]``
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

from flycast_analysis.analysis import AnalysisSettings, analyze_file  # noqa: E402
from flycast_analysis.config import load_config  # noqa: E402
from flycast_analysis.io import list_markers, read_motive_csv  # noqa: E402
from flycast_analysis.iteration import make_trial  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=30)
    args = ap.parse_args()
    cfg = load_config(None)
    settings = AnalysisSettings.from_config(cfg)
    with tempfile.TemporaryDirectory() as tmp:
        take = Path(tmp) / "forward_iter0_1.csv"
        make_trial(cfg, take="forward_iter0_1", seed=1, out_path=take)
        data, _ = read_motive_csv(take)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # data-quality notes are not the point here
            analyze_file(take)  # warm-up: first-call caches (numpy, pandas)
            cpu, wall = [], []
            for _ in range(args.repeat):
                c0, w0 = time.process_time(), time.perf_counter()
                analyze_file(take, settings=settings)
                cpu.append(time.process_time() - c0)
                wall.append(time.perf_counter() - w0)
    print(
        json.dumps(
            {
                "ms_per_trial": round(1e3 * min(cpu), 2),
                "wall_ms_min": round(1e3 * min(wall), 2),
                "repeats": args.repeat,
                "frames": int(data.shape[0]),
                "markers": len(list_markers(data)),
                "blas_threads": os.environ["OPENBLAS_NUM_THREADS"],
                "load_average_1min": round(os.getloadavg()[0], 2),
            }
        )
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
