"""Benchmark: the default gamma_in x beta sweep (Fig. 8) on 2 worker processes.

Runs ``sweep_study`` with the configured grid (default 15 x 15 = 225 cases) at
n_max = 3 and prints one JSON object: cases, iterations, wall time [s],
workers, and the best grid point. Target (issue 14): <= 8 s on 2 cores.

Usage: python benchmarks/bench_sweep.py [--config FILE] [--workers 2] [--out SWEEP.json]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

# One BLAS thread per process, set before numpy loads: the forked workers
# inherit it, and 2 workers x 2 BLAS threads would oversubscribe 2 cores.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from flycast_analysis.config import load_config  # noqa: E402 (after the BLAS setting)
from flycast_analysis.studies import grid_axis, study_settings, sweep_study  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", help="YAML config over the defaults")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--n-max", type=int, default=3)
    ap.add_argument("--out", help="also write the sweep JSON here")
    args = ap.parse_args()
    cfg = load_config(args.config)
    st_cfg = cfg["studies"]
    st = study_settings(cfg)
    gammas = grid_axis(*map(float, st_cfg["sweep_gamma_range"]), st_cfg["sweep_n_gamma"], "gamma")
    betas = grid_axis(*map(float, st_cfg["sweep_beta_range"]), st_cfg["sweep_n_beta"], "beta")

    def progress(done: int, total: int) -> None:
        if done % 15 == 0 or done == total:
            print(f"sweep: {done}/{total}", file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    res = sweep_study(st, gammas, betas, n_max=args.n_max, workers=args.workers, progress=progress)
    wall = time.perf_counter() - t0
    d = res.to_dict()
    if args.out:
        with open(args.out, "w", encoding="utf-8") as fh:
            json.dump(d, fh, indent=1, allow_nan=False, default=str)
    print(
        json.dumps(
            {
                "cases": len(gammas) * len(betas),
                "iterations": args.n_max,
                "wall_s": round(wall, 2),
                "workers": args.workers,
                "failed_cases": d["failed_cases"],
                "best": d["best"],
            }
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
