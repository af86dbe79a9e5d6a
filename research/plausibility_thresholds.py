"""The measurements behind the plausibility thresholds of ``analysis`` (defaults.yaml): prints JSON.

Not a timing benchmark. Question: on simulated takes of the Table 1 rod (0.1 mm
noise, 120 Hz, yaw 30 deg unless said), what do the quantities the checks of
``flycast_analysis/analysis/_plausibility.py`` read come to on good takes and
on the wrong ones? Run ``python research/plausibility_thresholds.py [--shaped-dir
DIR]`` (about 5 s once numba's cache is warm); the shaped casts are
tests/data/shaped/*.csv plus every ``*.csv`` in DIR (e.g. files of ``flycast
shape --simulate --cast C --iteration K --out DIR/X.csv`` under other shaping
configs: the 18 files below add robot_design paper, paper with
robot_terminal velocity+acceleration, and interval_reading fixed_end).

Result (2026-12-18, on 84d7a5e plus this branch): rod length (95th percentile
of the chord / sum(rod.length_mm)) 0.9995-1.0001, median 0.9586-0.9999; out of plane
1e-4 m right, 0.61-0.70 cos(yaw) m with the wrong up axis, 0.013-0.015 m per
degree of tilt; the longest sub-threshold pause inside a shaped cast 0.025 s
(18 files), two casts back to back 0.32 s; the Time-column rate of a 1.23
(ms-rounded) export within 3e-6 (2 s) and 4e-5 (0.5 s) of the export rate.
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
import warnings
from pathlib import Path

import numpy as np

from flycast_analysis.analysis import AnalysisSettings, angular_speed, track_columns
from flycast_analysis.config import load_config
from flycast_analysis.io import MotiveTake, export_motive_csv, read_motive_take
from flycast_analysis.sim import (
    ArmParams,
    RodParams,
    SampledTrajectory,
    cast_from_config,
    simulate_cast,
)

SHAPED = Path(__file__).resolve().parents[1] / "tests" / "data" / "shaped"


class _Then:
    """Cast ``a``, then cast ``b`` from ``t2`` on (``b`` starts where ``a`` ends)."""

    name = "two casts"

    def __init__(self, a, b, t2):
        self.a, self.b, self.t2 = a, b, t2

    @property
    def t_end_s(self):
        return self.t2 + self.b.t_end_s

    def evaluate(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        qa, qda, qdda = self.a.evaluate(t)
        qb, qdb, qddb = self.b.evaluate(t - self.t2)
        qb0 = self.b.evaluate(np.zeros(1))[0][0]
        late = (t >= self.t2)[:, None]
        return (
            np.where(late, qa + qb - qb0, qa),
            np.where(late, qda + qdb, qda),
            np.where(late, qdda + qddb, qdda),
        )


def _rotated(take: MotiveTake, matrix: np.ndarray) -> MotiveTake:
    """Every position rotated by ``matrix`` (world coordinates)."""
    v = take.values.copy()
    where = {k: i for i, k in enumerate(take.keys)}
    for (typ, name, field, axis), i in where.items():
        if field == "Position" and axis == "X":
            cols = [i, where[(typ, name, field, "Y")], where[(typ, name, field, "Z")]]
            v[:, cols] = take.values[:, cols] @ matrix.T
    return MotiveTake(t=take.t, values=v, keys=take.keys)


Z_UP = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])  # (x, y, z) -> (x, -z, y)


def _track(take, meta, up="Y"):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return track_columns(take, meta, up_axis=up, tip_fallback="refuse")


def _inner_pause_s(track, s: AnalysisSettings) -> float:
    """The longest sub-threshold run of the handle speed between its first and last motion [s]."""
    t = track["t"]
    w = np.abs(angular_speed(t, track["handle_angle"], smooth_s=s.arm_stop_smooth_s))
    moving = np.flatnonzero(w >= s.arm_stop_threshold_rad_s)
    if moving.size == 0:
        return 0.0
    quiet = w[moving[0] : moving[-1]] < s.arm_stop_threshold_rad_s
    edges = np.diff(np.concatenate([[0], quiet.astype(np.int8), [0]]))
    runs = np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)
    return float(runs.max() if runs.size else 0) * float(np.median(np.diff(t)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shaped-dir", type=Path, help="more shaped trajectory CSVs")
    args = ap.parse_args()
    cfg = load_config()
    s = AnalysisSettings.from_config(cfg)
    rod, arm = RodParams.from_config(cfg["rod"]), ArmParams.from_config(cfg["arm"])
    tmp = Path(tempfile.mkdtemp())

    def take_of(traj, duration_s, **kw):
        sim = simulate_cast(rod, arm, traj, 1e-3, duration_s).to_frame()
        export_motive_csv(sim, tmp / "t.csv", **kw)
        return read_motive_take(tmp / "t.csv")

    casts = {c: cast_from_config(cfg, c) for c in ("forward", "back", "table1")}
    shaped = sorted(SHAPED.glob("*.csv")) + (
        sorted(args.shaped_dir.glob("*.csv")) if args.shaped_dir else []
    )
    out: dict = {"rod_length_ratio": {}, "out_of_plane_m": {}, "inner_pause_s": {}}
    for name, traj, dur in [(c, x, 2.0) for c, x in casts.items()] + [
        (f"shaped:{p.stem}", SampledTrajectory.from_csv(p), 4.5) for p in shaped
    ]:
        take, meta = take_of(traj, dur)
        track, _ = _track(take, meta)
        chord = track["chord_length_m"][np.isfinite(track["chord_length_m"])]
        out["rod_length_ratio"][name] = {
            "p95": round(float(np.percentile(chord, 95)) / s.rod_length_m, 4),
            "median": round(float(np.median(chord)) / s.rod_length_m, 4),
        }
        out["inner_pause_s"][name] = round(_inner_pause_s(track, s), 4)
    for c in casts:
        row = {}
        for yaw in (0.0, 30.0, 60.0, 85.0, 86.0, 90.0):
            take, meta = take_of(casts[c], 2.0, yaw_deg=yaw)
            right = _track(take, meta)[1].rms_out_of_plane_m
            wrong = _track(_rotated(take, Z_UP), meta)[1].rms_out_of_plane_m
            row[f"yaw {yaw:g}"] = {"right": round(right, 5), "wrong_axis": round(wrong, 4)}
        take, meta = take_of(casts[c], 2.0)
        yaw = math.radians(30.0)
        ex = np.array([math.cos(yaw), 0.0, -math.sin(yaw)])
        for deg in (1.0, 3.0, 5.0):
            a = math.radians(deg)  # Rodrigues: rotation by a about the cast direction e_x
            k = np.array([[0, -ex[2], ex[1]], [ex[2], 0, -ex[0]], [-ex[1], ex[0], 0]])
            r = np.eye(3) + math.sin(a) * k + (1 - math.cos(a)) * k @ k
            rms = _track(_rotated(take, r), meta)[1].rms_out_of_plane_m
            row[f"tilt {deg:g} deg"] = round(rms, 4)
        out["out_of_plane_m"][c] = row
    fwd, back = casts["forward"], casts["back"]
    out["two_casts_pause_s"] = {}
    for gap in (0.0, 0.5):
        take, meta = take_of(_Then(fwd, back, 0.8 + gap), 2.8 + gap)
        out["two_casts_pause_s"][f"back {gap:g} s after the forward's end"] = round(
            _inner_pause_s(_track(take, meta)[0], s), 4
        )
    out["time_column_rate_error"] = {}
    for dur in (0.5, 2.0):
        _, meta = take_of(fwd, dur, format_version="1.23")
        err = abs(meta.export_rate_hz / meta.time_column_rate_hz - 1)
        out["time_column_rate_error"][f"1.23, {dur:g} s"] = float(f"{err:.2g}")
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
