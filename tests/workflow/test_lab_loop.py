"""The lab's loop as a lab runs it, with an independent lab: the files the plan lists, played.

A copy of the project with an empty raw folder and no synthetic lab runs the
workflow; the lab (``tests/lab_rig.py``: MuJoCo, its own arm kinematics, a rod
whose masses and inertias are 15 % above the config's, +-1 % take-to-take
variation) plays every file ``next_trials.csv`` lists and saves each take under
the name it gives, as a Motive 1.25 export; the workflow runs again, until the
takes of iteration 2 are recorded. Every number asserted is measured on the
lab's own tip (W = 1.2 s from the end of each file), except the report's, which
is compared with it. The whole five-rod, two-cast, three-iteration measurement
is ``research/lab_loop_hidden_rods.py`` (docs/lab-loop.md).
"""

from __future__ import annotations

import math
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest
from lab_loop import LabLoop, copy_project, read_csv, run_lab_loop
from lab_rig import LabRig, hidden_rod

pytestmark = [pytest.mark.workflow, pytest.mark.mujoco]

CAST = "forward"
LAST = 2
#: The takes of one iteration: loop.repeats (2) and the twin's two probes.
TAKES_PER_ITERATION = 4


@pytest.fixture(scope="module")
def lab(tmp_path_factory) -> tuple[Path, LabRig, LabLoop]:
    project = copy_project(
        tmp_path_factory.mktemp("labloop") / "project",
        {
            "workflow": {
                "casts": [CAST],
                "studies": False,
                "synthetic": {"enabled_when_no_raw": False},
            }
        },
    )
    rig = LabRig(hidden_rod("m115"), seed=5)
    loop = run_lab_loop(project, rig, last=LAST, extra_args=("results/tables/next_trials.csv",))
    return project, rig, loop


def test_the_plan_asks_for_each_iterations_takes_once(lab) -> None:
    _, _, loop = lab
    assert len(loop.takes) == len(set(loop.takes)) == TAKES_PER_ITERATION * (LAST + 1)
    for k in range(LAST + 1):
        purposes = sorted(p for c, i, p, _ in loop.purposes.values() if i == k)
        assert purposes == ["probe_fast", "probe_slow", "repeat", "repeat"], (k, purposes)


def test_every_listed_file_passes_the_checks(lab) -> None:
    project, _, loop = lab
    flycast = Path(sys.executable).parent / "flycast"
    for trajectory in sorted({t for *_, t in loop.purposes.values()}):
        proc = subprocess.run(
            [flycast, "check-trajectory", trajectory, "--config", "results/config/resolved.yaml"],
            cwd=project, capture_output=True, text=True,
        )  # fmt: skip
        assert proc.returncode == 0, (trajectory, proc.stderr)


def test_reductions_on_the_labs_tip(lab) -> None:
    _, _, loop = lab
    reductions = [loop.reduction_pct(CAST, k) for k in range(1, LAST + 1)]
    # the goals at iteration 3 and at the best iteration (95 %, 97 %): iterations 1 and 2
    # measured 97.7-99.7 % on the five hidden rods (docs/lab-loop.md)
    assert min(reductions) >= 95.0, reductions
    assert max(reductions) >= 97.0, reductions
    best = -math.inf
    for r in reductions:
        assert r >= best - 2.0, reductions  # never more than 2 points below the best before
        best = max(best, r)


def test_the_report_agrees_with_the_lab(lab) -> None:
    _, _, loop = lab
    for k in range(1, LAST + 1):
        assert abs(loop.report_reduction_pct(CAST, k) - loop.reduction_pct(CAST, k)) <= 2.0, k


def test_the_tables_count_each_iterations_repeats(lab) -> None:
    project, _, _ = lab
    rows = read_csv(project / "results/tables/peak_to_peak_summary.csv")
    n = {int(r["iteration"]): int(r["n"]) for r in rows if r["cast"] == CAST}
    assert n == {k: 2 for k in range(LAST + 1)}, n


def test_the_last_file_on_rods_off_by_10_percent(lab) -> None:
    project, rig, _ = lab
    start = project / "results/trajectories" / f"{CAST}_iter0.csv"
    last = project / "results/trajectories" / f"{CAST}_iter{LAST}.csv"
    for scale in (0.81, 1.21):  # the first mode -10 % / +10 %
        rod = replace(rig.rod, stiffness=rig.rod.stiffness * scale)
        p0 = rig.peak_to_peak(rig.simulate(start, rod))
        p_last = rig.peak_to_peak(rig.simulate(last, rod))
        assert 1.0 - p_last / p0 >= 0.85, (scale, p_last / p0)
