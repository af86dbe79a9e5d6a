"""Question: does the lab's loop, run exactly as next_trials.csv says, meet its goals on rods the
config does not describe, with an independent simulator as the lab?

For each rod (Table 1; stiffness x1.25; stiffness x0.8 with damping x2; masses x1.15; tip link +8 %)
and each cast (forward, back), a copy of the project runs the workflow on an empty raw folder; the
lab (tests/lab_rig.py: MuJoCo, its own arm kinematics, takes exported as Motive 1.25 at 120 Hz
with 0.1 mm noise, +-1 % take-to-take variation, the recording starting 0.25 s before the robot
moves) records every take the plan lists, and the workflow runs again, until iteration 3's takes
are recorded. Measured on the lab's own tip (W = 1.2 s from the end of each file):

* the reduction per iteration (mean of the repeats against iteration 0's);
* the iteration-3 file played on the same rod with its stiffness x0.81 and x1.21;
* the takes recorded; the tip before the RSP; the tip speed at the RSP;
* the report's per-iteration reduction against the lab's.

Run: python research/lab_loop_hidden_rods.py [--rods table1,k125] [--casts forward] [--jobs 2]
Prints one JSON object. The dated result is docs/data/hidden-rods.json (docs/lab-loop.md quotes it).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from lab_loop import copy_project, loop_json, run_lab_loop  # noqa: E402
from lab_rig import HIDDEN_RODS, LabRig, hidden_rod  # noqa: E402


def one(kind: str, cast: str, last: int = 3) -> dict:
    with tempfile.TemporaryDirectory() as d:
        proj = copy_project(
            Path(d) / "proj",
            {"workflow": {"casts": [cast], "studies": False,
                          "synthetic": {"enabled_when_no_raw": False}}},
        )  # fmt: skip
        rig = LabRig(hidden_rod(kind), seed=1)
        loop = run_lab_loop(proj, rig, last=last, extra_args=("results/tables/next_trials.csv",))
        out = {"rod": kind, "cast": cast, **loop_json(loop)}
        # the iteration-3 file on the rod with its stiffness scaled, against the commanded cast
        f0 = proj / "results" / "trajectories" / f"{cast}_iter0.csv"
        f3 = proj / "results" / "trajectories" / f"{cast}_iter{last}.csv"
        rob = {}
        for s in (0.81, 1.21):
            r = replace(rig.rod, stiffness=rig.rod.stiffness * s)
            p0 = rig.peak_to_peak(rig.simulate(f0, r))
            p3 = rig.peak_to_peak(rig.simulate(f3, r))
            rob[f"k_x{s:g}"] = 100.0 * (1.0 - p3 / p0)
        out["iter3_on_scaled_rods_pct"] = rob
        # the cast before the RSP and the tip speed at the RSP, iteration 3 against 0
        s0, s3 = rig.simulate(f0), rig.simulate(f3)
        t = s0["t"]
        import json as _json

        side = _json.loads((proj / "results" / "trajectories" / f"{cast}_iter1.json").read_text())
        t_rsp = float(side["loop"]["twin"]["t_s"])
        pre = (t >= 0) & (t <= t_rsp)
        dx = s3["jx"][: t.size, -1][pre] - s0["jx"][pre, -1]
        dy = s3["jy"][: t.size, -1][pre] - s0["jy"][pre, -1]
        out["tip_before_rsp_max_mm"] = 1000.0 * float(np.max(np.hypot(dx, dy)))
        v0, v3 = rig.tip_speed_at(s0, t_rsp), rig.tip_speed_at(s3, t_rsp)
        out["tip_speed_at_rsp_m_s"] = [v0, v3]
        out["tip_speed_change_pct"] = 100.0 * (v3 / v0 - 1.0)
        red = out["reduction_pct"][cast]
        out["best_iteration"] = max(red, key=lambda k: red[k])
        out["agreement_points"] = max(
            abs(out["report_reduction_pct"][cast][k] - red[k]) for k in red
        )
        return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rods", default=",".join(HIDDEN_RODS))
    ap.add_argument("--casts", default="forward,back")
    ap.add_argument("--jobs", type=int, default=1)
    args = ap.parse_args()
    combos = [(r, c) for r in args.rods.split(",") for c in args.casts.split(",")]
    with ProcessPoolExecutor(args.jobs) as pool:
        results = list(pool.map(one, *zip(*combos, strict=True)))
    print(json.dumps({"results": results}, indent=1))


if __name__ == "__main__":
    main()
