"""Benchmark: ``flycast analyze`` on a 30-minute take.

Writes (in a temporary folder, deleted afterwards) a 30-minute take at 120 Hz
(216,000 frames) with 20 labeled markers, format 1.25, Millimeters, CRLF:

* the 6 rod markers Rod:J0 ... Rod:J4, Rod:Tip and Arm:Shoulder, Arm:Elbow
  from one simulated forward cast (Table 1 rod, default config) exported by
  :func:`export_motive_csv` for its first ``--cast-s`` seconds; after that the
  caster holds the rod still (the mean pose of the last simulated second,
  which the cast's vibration has decayed to) and sways slowly: a rigid
  translation of every marker (5 mm, 0.23 Hz and 0.07 Hz, faded in over 2 s),
  which keeps the handle angle, so the take has exactly one cast;
* 12 extra labeled markers Body:M01 ... Body:M12 on the caster's body (slow
  sinusoidal motion), about 1 % of their frames occluded (empty cells);
* 0.1 mm Gaussian noise on every coordinate; a few short (<= 4 frame) rod
  occlusions after the cast, filled by the track's gap filling.

Then it runs ``python -m flycast_analysis.cli analyze TAKE.csv --json OUT.json``
in a subprocess and measures its wall time and peak RSS
(``resource.getrusage(RUSAGE_CHILDREN).ru_maxrss``). Prints one JSON object:
frames, markers, wall_s, peak_rss_mib, target_wall_s (60), target_rss_mib
(2048), ok, plus exit_code, file_mib, write_s and the analysed RSP time and
f_d (a sanity check that the cast was found).

Usage: ``python benchmarks/bench_scale.py [--minutes 30] [--rate-hz 120] [--keep DIR]``
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from flycast_analysis.config import load_config
from flycast_analysis.io import export_motive_csv, marker_positions, read_motive_csv
from flycast_analysis.sim import ArmParams, RodParams, cast_from_config, simulate_cast

TARGET_WALL_S = 60.0
TARGET_RSS_MIB = 2048.0
N_EXTRA = 12
SWAY_MM = 5.0


def cast_markers(cast_s: float, rate_hz: float, tmp: Path) -> tuple[list[str], np.ndarray]:
    """Names and world positions (n, k, 3) [mm] of the exported cast (noise free)."""
    cfg = load_config()
    rod, arm = RodParams.from_config(cfg["rod"]), ArmParams.from_config(cfg["arm"])
    res = simulate_cast(rod, arm, cast_from_config(cfg, "forward"), dt_s=1e-3, duration_s=cast_s)
    p = tmp / "cast.csv"
    info = export_motive_csv(res.to_frame(), p, rate_hz=rate_hz, noise_mm=0.0, units="mm")
    data, _ = read_motive_csv(p)
    names = list(info.markers)
    pos = np.stack([marker_positions(data, n) for n in names], axis=1) * 1000.0
    return names, pos


def build_positions(
    n_frames: int, rate_hz: float, cast: np.ndarray, seed: int = 0
) -> tuple[np.ndarray, int]:
    """World positions (n_frames, 20, 3) [mm] with NaN occlusions; and the cast's frame count."""
    rng = np.random.default_rng(seed)
    n_cast, k_cast, _ = cast.shape
    k = k_cast + N_EXTRA
    pos = np.empty((n_frames, k, 3))
    pos[:n_cast, :k_cast] = cast
    hold = cast[-round(rate_hz) :].mean(axis=0)  # the rod at rest after the cast
    t = np.arange(n_frames) / rate_hz
    tail = t[n_cast:] - t[n_cast]
    fade = np.clip(tail / 2.0, 0.0, 1.0) ** 2
    sway = np.zeros((tail.size, 3))
    sway[:, 0] = SWAY_MM * fade * np.sin(2 * math.pi * 0.23 * tail)
    sway[:, 1] = 0.4 * SWAY_MM * fade * np.sin(2 * math.pi * 0.07 * tail + 1.0)
    sway[:, 2] = 0.6 * SWAY_MM * fade * np.sin(2 * math.pi * 0.11 * tail + 2.0)
    pos[n_cast:, :k_cast] = hold[None] + sway[:, None, :]
    # body markers around the shoulder, slow independent motion
    shoulder = cast[0, k_cast - 2]
    offs = rng.uniform(-300, 300, (N_EXTRA, 3)) + np.array([0.0, -400.0, 0.0])
    freqs = rng.uniform(0.05, 0.5, (N_EXTRA, 3))
    phase = rng.uniform(0, 2 * math.pi, (N_EXTRA, 3))
    for m in range(N_EXTRA):
        pos[:, k_cast + m] = (
            shoulder + offs[m] + 20.0 * np.sin(2 * math.pi * freqs[m] * t[:, None] + phase[m])
        )
    pos += 0.1 * rng.standard_normal(pos.shape)
    occ = np.zeros((n_frames, k), dtype=bool)
    occ[:, k_cast:] = rng.random((n_frames, N_EXTRA)) < 0.01
    for _ in range(50):  # short rod occlusions after the cast (filled by the track)
        i = int(rng.integers(n_cast + 10, n_frames - 10))
        occ[i : i + int(rng.integers(1, 5)), int(rng.integers(0, k_cast - 2))] = True
    pos[np.repeat(occ[:, :, None], 3, axis=2)] = np.nan
    return pos, n_cast


def write_take(path: Path, names: list[str], pos: np.ndarray, rate_hz: float) -> None:
    """Write a Motive 1.25 markers-only CSV (mm, CRLF) in chunks."""
    n, k, _ = pos.shape
    ids = [f'"{0x85EF0000 + j:X}:90AFB54A3B8C2980"' for j in range(k)]
    meta = (
        "Format Version,1.25,Take Name,bench_scale,Take Notes,,Capture Frame Rate,"
        f"{rate_hz:.6f},Export Frame Rate,{rate_hz:.6f},Capture Start Time,"
        f"2026-01-01 10.00.00.000 AM,Capture Start Frame,0,Total Frames in Take,{n},"
        f"Total Exported Frames,{n},Rotation Type,Quaternion,Length Units,Millimeters,"
        "Coordinate Space,Global"
    )
    head = [
        meta,
        "",
        ",Type," + ",".join(["Marker"] * 3 * k),
        ",Name," + ",".join(m for m in names for _ in range(3)),
        ",ID," + ",".join(i for i in ids for _ in range(3)),
        ",Parent," + "," * (3 * k - 1),
        ",," + ",".join(["Position"] * 3 * k),
        "Frame,Time (Seconds)," + ",".join(["X", "Y", "Z"] * k),
    ]
    fmt = "%d,%.6f," + ",".join(["%.6f"] * 3 * k)
    flat = pos.reshape(n, 3 * k)
    t = np.arange(n) / rate_hz
    with open(path, "w", encoding="ascii", newline="") as fh:
        fh.write("\r\n".join(head) + "\r\n")
        step = 20_000
        for a in range(0, n, step):
            rows = [
                fmt % (i, ti, *vals)
                for i, ti, vals in zip(
                    range(a, min(a + step, n)),
                    t[a : a + step],
                    flat[a : a + step].tolist(),
                    strict=True,
                )
            ]
            fh.write(("\r\n".join(rows) + "\r\n").replace("nan", ""))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=30.0)
    ap.add_argument("--rate-hz", type=float, default=120.0)
    ap.add_argument("--cast-s", type=float, default=8.0, help="simulated cast record [s]")
    ap.add_argument("--keep", metavar="DIR", help="keep the take and result in DIR")
    args = ap.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="bench-scale-"))
    try:
        names, cast = cast_markers(args.cast_s, args.rate_hz, tmp)
        n_frames = round(args.minutes * 60 * args.rate_hz)
        pos, _ = build_positions(n_frames, args.rate_hz, cast)
        names += [f"Body:M{m + 1:02d}" for m in range(N_EXTRA)]
        take = tmp / "take_30min.csv"
        t0 = time.perf_counter()
        write_take(take, names, pos, args.rate_hz)
        write_s = time.perf_counter() - t0
        del pos
        out = tmp / "take_30min.json"
        cmd = [
            sys.executable,
            "-m",
            "flycast_analysis.cli",
            "analyze",
            str(take),
            "--json",
            str(out),
        ]
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        wall = time.perf_counter() - t0
        rss_mib = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0  # KiB on Linux
        res = json.loads(out.read_text()) if proc.returncode == 0 else {}
        report = {
            "frames": n_frames,
            "markers": len(names),
            "wall_s": round(wall, 2),
            "peak_rss_mib": round(rss_mib, 1),
            "target_wall_s": TARGET_WALL_S,
            "target_rss_mib": TARGET_RSS_MIB,
            "ok": bool(proc.returncode == 0 and wall < TARGET_WALL_S and rss_mib < TARGET_RSS_MIB),
            "exit_code": proc.returncode,
            "file_mib": round(take.stat().st_size / 2**20, 1),
            "write_s": round(write_s, 1),
            "rsp_time_s": res.get("rsp_time_s"),
            "f_d_hz": res.get("f_d_hz"),
            "n_warnings": len(res.get("warnings", [])),
        }
        if proc.returncode != 0:
            report["stderr"] = proc.stderr.strip()[-2000:]
        if args.keep:
            keep = Path(args.keep)
            keep.mkdir(parents=True, exist_ok=True)
            shutil.copy2(take, keep / take.name)
            if out.exists():
                shutil.copy2(out, keep / out.name)
        print(json.dumps(report))
        return 0 if report["ok"] else 1
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
