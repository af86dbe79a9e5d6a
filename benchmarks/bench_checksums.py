"""Benchmark: what following the takes' content costs the workflow's plan (every snakemake call).

Writes (in a temporary folder) ``--takes`` raw takes of ``--mb`` MiB each
(random bytes: hashing does not care what they hold; 2 MiB is a 10 s take at
240 Hz with 30 markers), named as the plan names them (one cast, one
iteration), then times:

* ``first_s``: the plan of a folder never seen, every take hashed (its manifest written);
* ``cached_s``: the same plan again, every take's stat key unchanged (a stat and
  a ~300-byte manifest read per take, no take read);
* ``touched_s``: after a ``touch`` of every take (a new date, the same content):
  every take hashed again, no manifest's date moved (nothing reruns);
* ``hash_mb_s``: the hashing throughput of the first pass [MiB/s].

Wall times of :class:`flycast_analysis.run.RunPlan` with ``write_checksums=True``
(the workflow's own plan), the minimum over ``--repeat`` runs (the page cache
is warm after the first; a cold cache reads the folder from disk once).

Prints one JSON object: takes, mb_per_take, first_s, cached_s, touched_s,
hash_mb_s, cached_ms_per_take.

Usage: ``python benchmarks/bench_checksums.py [--takes 300] [--mb 2] [--repeat 3]``
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

from flycast_analysis.config import load_config
from flycast_analysis.run import RunPlan

#: Past the manifests' racy window (2 s): a key is cached once the take is older than that.
_SETTLE_S = 2.5


def _plan(root: Path) -> float:
    cfg = load_config(None)
    cfg["workflow"] = {
        **cfg["workflow"],
        "raw_dir": str(root / "raw"),
        "trials_sheet": str(root / "trials.tsv"),
        "casts": ["forward"],
    }
    t0 = time.perf_counter()
    plan = RunPlan(cfg, checksums=root / "checksums", write_checksums=True)
    dt = time.perf_counter() - t0
    assert len(plan.digests) == len(list((root / "raw").iterdir())) + 1, "takes and sheet"
    return dt


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--takes", type=int, default=300)
    ap.add_argument("--mb", type=float, default=2.0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        (root / "raw").mkdir()
        (root / "trials.tsv").write_text("trial\tnotes\n")
        size = int(args.mb * (1 << 20))
        for i in range(args.takes):
            (root / "raw" / f"forward_iter0_{i + 1}.csv").write_bytes(os.urandom(size))
        os.sync()  # the takes on disk: the manifests' fsyncs must not pay their writeback
        time.sleep(_SETTLE_S)  # as any take copied in more than 2 s before the run
        first = _plan(root)
        cached = min(_plan(root) for _ in range(args.repeat))
        touched = []
        for _ in range(args.repeat):
            for p in (root / "raw").iterdir():
                os.utime(p)
            touched.append(_plan(root))
    print(
        json.dumps(
            {
                "takes": args.takes,
                "mb_per_take": args.mb,
                "first_s": round(first, 3),
                "cached_s": round(cached, 4),
                "touched_s": round(min(touched), 3),
                "hash_mb_s": round(args.takes * args.mb / first, 1),
                "cached_ms_per_take": round(1e3 * cached / args.takes, 4),
            }
        )
    )


if __name__ == "__main__":
    main()
