"""Benchmark: the C3D readers on PyPI on the shared samples and on a long take.

For each ``*.c3d`` of a folder (``--samples DIR``; default the project's own
fixtures, ``tests/data/c3d``) and a
synthetic 10-minute take at 120 Hz with 20 markers (written in a temporary
folder with the c3d package, float storage), times, best of ``--repeat``:

* ``read_c3d_take`` (this package: the c3d package parses the parameters,
  numpy slices the point block);
* ``c3d.Reader(...).read_frames()`` (the c3d package alone, frame by frame);
* ``ezc3d.c3d(path)`` (C++ wheels), when ezc3d is installed
  (``pip install ezc3d``; not a dependency).

Each gets "read" or the first line of its refusal, and, for ezc3d, the largest
difference of its positions from ``read_c3d_take``'s [m]. Also the installed
size of each package [bytes] and its version.

Prints one JSON object. Usage: ``python benchmarks/bench_c3d.py [--repeat 3] [--samples DIR]``
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import tempfile
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from flycast_analysis.io import read_c3d_take

SAMPLES = Path(__file__).resolve().parents[1] / "tests" / "data" / "c3d"


def best_time(fn: Callable[[], Any], repeat: int) -> tuple[float, Any]:
    """Best wall time [s] of ``repeat`` calls, and the last result."""
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def installed_bytes(dist: str) -> int | None:
    """Bytes of a distribution's installed files (None if not installed)."""
    try:
        files = importlib.metadata.distribution(dist).files or []
    except importlib.metadata.PackageNotFoundError:
        return None
    return int(sum(f.locate().stat().st_size for f in files if f.locate().is_file()))


def c3d_frames(path: Path) -> np.ndarray:
    import c3d

    with path.open("rb") as fh, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return np.stack([p for _, p, _ in c3d.Reader(fh).read_frames()])


def ezc3d_points(path: Path) -> np.ndarray:
    import ezc3d

    return np.asarray(ezc3d.c3d(str(path))["data"]["points"])


def attempt(fn: Callable[[], Any], repeat: int) -> dict[str, Any]:
    try:
        seconds, out = best_time(fn, repeat)
    except Exception as exc:  # a benchmark records any refusal, whatever it is
        return {"outcome": f"{type(exc).__name__}: {str(exc).splitlines()[0][:120]}"}
    return {"outcome": "read", "seconds": round(seconds, 5), "_out": out}


def measure(path: Path, repeat: int, have_ezc3d: bool) -> dict[str, Any]:
    row: dict[str, Any] = {}
    ours = attempt(lambda: read_c3d_take(path), repeat)
    row["read_c3d_take"] = {k: v for k, v in ours.items() if k != "_out"}
    frames = attempt(lambda: c3d_frames(path), repeat)
    row["c3d_read_frames"] = {k: v for k, v in frames.items() if k != "_out"}
    if have_ezc3d:
        ez = attempt(lambda: ezc3d_points(path), repeat)
        row["ezc3d"] = {k: v for k, v in ez.items() if k != "_out"}
        if ez["outcome"] == "read" and ours["outcome"] == "read":
            take, meta = ours["_out"]
            pts = ez["_out"][:3].transpose(2, 1, 0) * meta.length_scale_to_m  # (frames, points, 3)
            mine = take.values.reshape(meta.n_frames, -1, 3)
            n = min(len(pts), len(mine))
            diff = np.abs(pts[:n, : mine.shape[1]] - mine[:n])
            both = np.isfinite(diff)
            row["ezc3d"]["max_abs_diff_m"] = float(diff[both].max()) if both.any() else None
            row["ezc3d"]["same_gaps"] = bool(
                np.array_equal(np.isnan(pts[:n, : mine.shape[1]]), np.isnan(mine[:n]))
            )
    return row


def write_long_take(path: Path, n_frames: int, n_markers: int) -> None:
    import c3d

    rng = np.random.default_rng(0)
    pts = np.zeros((n_frames, n_markers, 5), np.float32)
    pts[..., :3] = rng.normal(500.0, 300.0, (n_frames, n_markers, 3))
    pts[..., 3] = 0.1
    writer = c3d.Writer(point_rate=120.0, point_scale=-0.1)
    writer.set_point_labels([f"Rod:M{k:02d}" for k in range(n_markers)])
    empty = np.zeros((0, 0), np.float32)
    writer.add_frames([(pts[k], empty) for k in range(n_frames)])
    with path.open("wb") as fh, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        writer.write(fh)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--markers", type=int, default=20)
    parser.add_argument("--samples", type=Path, default=SAMPLES, help="a folder of .c3d files")
    args = parser.parse_args()
    try:
        import ezc3d  # noqa: F401

        have_ezc3d = True
    except ImportError:
        have_ezc3d = False
    out: dict[str, Any] = {
        "versions": {
            d: (importlib.metadata.version(d) if installed_bytes(d) is not None else None)
            for d in ("c3d", "ezc3d")
        },
        "installed_bytes": {d: installed_bytes(d) for d in ("c3d", "ezc3d")},
        "samples": {},
    }
    if args.samples.is_dir():
        for path in sorted(args.samples.glob("*.c3d")):
            out["samples"][path.name] = measure(path, args.repeat, have_ezc3d)
    with tempfile.TemporaryDirectory() as tmp:
        n_frames = int(args.minutes * 60 * 120)
        long_take = Path(tmp) / "long.c3d"
        write_long_take(long_take, n_frames, args.markers)
        out["long_take"] = {
            "frames": n_frames,
            "markers": args.markers,
            "bytes": long_take.stat().st_size,
            **measure(long_take, args.repeat, have_ezc3d),
        }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
