"""The run plan: which takes a run analyses, where each cast's loop stands, what it refuses."""

from __future__ import annotations

from pathlib import Path

import pytest

from flycast_analysis.config import load_config
from flycast_analysis.errors import ConfigError
from flycast_analysis.run import RunPlan, take_metadata


def _cfg(tmp_path: Path, **workflow) -> dict:
    cfg = load_config(None)
    cfg["workflow"] = {
        **cfg["workflow"],
        "raw_dir": str(tmp_path / "raw"),
        "trials_sheet": str(tmp_path / "trials.tsv"),
        **workflow,
    }
    (tmp_path / "raw").mkdir(exist_ok=True)
    return cfg


def _takes(tmp_path: Path, *names: str) -> None:
    (tmp_path / "raw").mkdir(exist_ok=True)
    for n in names:
        (tmp_path / "raw" / f"{n}.csv").write_text("x")


ITER0 = (
    "forward_iter0_1",
    "forward_iter0_2",
    "forward_iter0_probe_slow",
    "forward_iter0_probe_fast",
)


class TestSynthetic:
    def test_empty_folder_plays_the_lab(self, tmp_path) -> None:
        plan = RunPlan(_cfg(tmp_path, synthetic_iterations=2, casts=["forward"]))
        assert plan.synthetic
        # iterations 0, 1, 2: two repeats and two probes each (loop.repeats, the twin)
        assert len(plan.trials) == 12
        assert plan.casts["forward"].next_iteration == 3
        assert plan.take_trajectory("forward_iter2_probe_fast") == (
            "results/trajectories/forward_iter2_probe_fast.csv"
        )
        assert plan.take_file("forward_iter0_1") == "results/synthetic/forward_iter0_1.csv"
        # files of iterations 0 ... 3, each with its two probes
        assert len(plan.loop_files()) == 4 * 3
        assert set(plan.loop_files()) < set(plan.targets())

    def test_batches_never_mix_iterations(self, tmp_path) -> None:
        plan = RunPlan(_cfg(tmp_path, synthetic_iterations=1, casts=["forward", "back"]))
        for batch in plan.analysis_batches():
            assert len({(plan.meta[t].cast, plan.meta[t].iteration) for t in batch}) == 1


class TestRaw:
    def test_no_takes_plans_the_first_ones(self, tmp_path) -> None:
        cfg = _cfg(tmp_path, casts=["forward"])
        cfg["workflow"]["synthetic"] = {
            **cfg["workflow"]["synthetic"],
            "enabled_when_no_raw": False,
        }
        plan = RunPlan(cfg)
        assert not plan.synthetic and plan.trials == []
        assert plan.casts["forward"].next_iteration == 0
        assert plan.loop_files() == [
            "results/trajectories/forward_iter0.csv",
            "results/trajectories/forward_iter0_probe_slow.csv",
            "results/trajectories/forward_iter0_probe_fast.csv",
        ]

    def test_a_complete_iteration_moves_the_loop_on(self, tmp_path) -> None:
        _takes(tmp_path, *ITER0, "forward_iter1_1")
        plan = RunPlan(_cfg(tmp_path, casts=["forward"]))
        loop = plan.casts["forward"]
        assert loop.next_iteration == 1  # iteration 1 is not all recorded yet
        ins = plan.step_inputs("forward", 1)
        assert sorted(Path(a).stem for a in ins["analyses"]) == sorted(ITER0)
        assert ins["history"] == ["results/trajectories/forward_iter0.csv"]

    def test_a_take_of_an_iteration_the_loop_has_not_reached_is_refused(self, tmp_path) -> None:
        _takes(tmp_path, *ITER0, "forward_iter2_1")
        plan = RunPlan(_cfg(tmp_path, casts=["forward"]))
        assert "forward_iter2_1" not in plan.trials
        (reason,) = [r for e, r in plan.refused if e == "forward_iter2_1"]
        assert (
            "iteration 2" in reason and "at iteration 1" in reason and "next_trials.csv" in reason
        )

    def test_a_take_missing_from_the_plan_is_refused_with_the_reason(self, tmp_path) -> None:
        _takes(tmp_path, "take07", *ITER0)
        plan = RunPlan(_cfg(tmp_path, casts=["forward"]))
        (reason,) = [r for e, r in plan.refused if e == "take07"]
        assert "not named as the plan names takes" in reason
        assert "take07" not in plan.trials

    def test_a_sheet_row_places_a_take(self, tmp_path) -> None:
        _takes(tmp_path, "take07")
        (tmp_path / "trials.tsv").write_text("trial\tcast\titeration\ntake07\tforward\t0\n")
        plan = RunPlan(_cfg(tmp_path, casts=["forward"]))
        assert plan.trials == ["take07"]
        assert plan.meta["take07"].iteration == 0 and plan.meta["take07"].source == "sheet"

    def test_unknown_cast(self, tmp_path) -> None:
        _takes(tmp_path, "sidecast_iter0_1")
        plan = RunPlan(_cfg(tmp_path, casts=["forward"]))
        (reason,) = [r for e, r in plan.refused if e == "sidecast_iter0_1"]
        assert "cast 'sidecast' is not configured" in reason


class TestTakeMetadata:
    def test_sheet_trajectory_of_a_later_iteration_must_be_the_loops_own(self) -> None:
        sheet = {"t1": {"trial": "t1", "cast": "forward", "iteration": "2", "trajectory": "x.csv"}}
        with pytest.raises(ConfigError, match="plays results/trajectories/forward_iter2.csv"):
            take_metadata("t1", sheet, "trials.tsv")

    def test_legacy_condition(self) -> None:
        sheet = {"t1": {"trial": "t1", "cast": "back", "condition": "after"}}
        m = take_metadata("t1", sheet)
        assert (m.cast, m.iteration, m.purpose, m.condition) == ("back", 1, "repeat", "after")

    def test_iteration_0_may_name_the_labs_own_cast(self) -> None:
        sheet = {
            "t1": {"trial": "t1", "cast": "forward", "iteration": "0", "trajectory": "mine.csv"}
        }
        m = take_metadata("t1", sheet)
        assert m.base == "mine.csv"
        assert m.trajectory == "results/trajectories/forward_iter0.csv"
