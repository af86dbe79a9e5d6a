"""Benchmark: read_motive_csv vs pandas.read_csv on the data block of the same file.

Writes (in a temporary folder) a synthetic 10-minute take at 120 Hz with 20
labeled markers (format 1.25, Millimeters, CRLF, about 2 % empty cells), then
times, best of ``--repeat`` interleaved runs each:

* ``read_motive_csv(path)`` (header, validation, unit conversion, DataFrame);
* ``pandas.read_csv(path, skiprows=<first data line - 1>, header=None)``.

Prints one JSON object: read_motive_csv_s, pandas_read_csv_s, ratio, frames,
markers (the target: ratio <= 2).

Usage: ``python benchmarks/bench_read.py [--minutes 10] [--markers 20] [--repeat 5]``
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from flycast_analysis.io import read_motive_csv


def write_take(path: Path, n_frames: int, n_markers: int, rate_hz: float, seed: int = 0) -> int:
    """Write a 1.25 markers-only take; return the 0-based index of the first data line."""
    rng = np.random.default_rng(seed)
    names = [f"Rod:M{k + 1:02d}" for k in range(n_markers)]
    ids = [f'"{0x85EF0000 + k:X}:90AFB54A3B8C2980"' for k in range(n_markers)]
    meta = (
        "Format Version,1.25,Take Name,bench,Take Notes,,Capture Frame Rate,120.000000,"
        "Export Frame Rate,120.000000,Capture Start Time,2026-01-01 10.00.00.000 AM,"
        f"Capture Start Frame,1000,Total Frames in Take,{n_frames},"
        f"Total Exported Frames,{n_frames},Rotation Type,Quaternion,Length Units,Millimeters,"
        "Coordinate Space,Global"
    )
    head = [
        meta,
        "",
        ",Type," + ",".join(["Marker"] * 3 * n_markers),
        ",Name," + ",".join(n for n in names for _ in range(3)),
        ",ID," + ",".join(i for i in ids for _ in range(3)),
        ",Parent," + "," * (3 * n_markers - 1),
        ",," + ",".join(["Position"] * 3 * n_markers),
        "Frame,Time (Seconds)," + ",".join(["X", "Y", "Z"] * n_markers),
    ]
    t = np.arange(n_frames) / rate_hz
    values = 1000.0 * rng.standard_normal((n_frames, 3 * n_markers)) + 500.0
    cells = np.char.mod("%.6f", values).astype(object)
    # Occlusions: ~2 % of marker-frames empty (all three axes).
    occluded = rng.random((n_frames, n_markers)) < 0.02
    cells[np.repeat(occluded, 3, axis=1)] = ""
    frame_cells = np.char.mod("%d", np.arange(n_frames)).astype(object)
    time_cells = np.char.mod("%.6f", t).astype(object)
    table = np.column_stack([frame_cells, time_cells, cells])
    with path.open("w", encoding="utf-8", newline="") as fh:
        fh.write("\r\n".join(head) + "\r\n")
        for row in table:
            fh.write(",".join(row) + "\r\n")
    return len(head)


def best_of_interleaved(fns: list, repeat: int) -> list[float]:
    """Best time of each function, runs interleaved so machine load hits both alike."""
    best = [float("inf")] * len(fns)
    for _ in range(repeat):
        for k, fn in enumerate(fns):
            t0 = time.perf_counter()
            fn()
            best[k] = min(best[k], time.perf_counter() - t0)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--markers", type=int, default=20)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    rate = 120.0
    n_frames = round(args.minutes * 60 * rate)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "take.csv"
        first_data = write_take(path, n_frames, args.markers, rate)
        data, _ = read_motive_csv(path)
        assert data.shape == (n_frames, 3 * args.markers), data.shape
        ours, theirs = best_of_interleaved(
            [
                lambda: read_motive_csv(path),
                lambda: pd.read_csv(path, skiprows=first_data, header=None),
            ],
            args.repeat,
        )
        size_mb = path.stat().st_size / 1e6
    print(
        json.dumps(
            {
                "read_motive_csv_s": round(ours, 4),
                "pandas_read_csv_s": round(theirs, 4),
                "ratio": round(ours / theirs, 3),
                "frames": n_frames,
                "markers": args.markers,
                "file_mb": round(size_mb, 1),
            }
        )
    )


if __name__ == "__main__":
    main()
