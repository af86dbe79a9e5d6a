"""The run plan: which takes a run analyses, where each cast's loop stands, what it refuses."""

from __future__ import annotations

import hashlib
import json
import os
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
    (tmp_path / "trials.tsv").touch()  # a sheet set in the config must exist
    return cfg


def _takes(tmp_path: Path, *names: str, suffix: str = ".csv") -> None:
    (tmp_path / "raw").mkdir(exist_ok=True)
    for n in names:
        (tmp_path / "raw" / f"{n}{suffix}").write_text(n)  # each its own content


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
        with pytest.raises(ConfigError, match=r"plays results/trajectories/forward_iter2\.csv"):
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


class TestRawFolderEntries:
    """Silent empties: what the lab drops in is a take, or a refused row; never nothing."""

    def test_a_cast_typo_is_refused_naming_the_configured_casts(self, tmp_path) -> None:
        _takes(tmp_path, *ITER0, "foward_iter0_3")
        plan = RunPlan(_cfg(tmp_path, casts=["forward"]))
        (reason,) = [r for e, r in plan.refused if e == "foward_iter0_3"]
        assert "cast 'foward' is not configured" in reason
        assert "casts: back, forward, table1" in reason  # every preset of the casts section

    def test_other_files_are_refused_and_no_synthetic_lab(self, tmp_path) -> None:
        (tmp_path / "raw").mkdir()
        (tmp_path / "raw" / "notes.tsv").write_text("x")
        (tmp_path / "raw" / ".gitkeep").touch()
        plan = RunPlan(_cfg(tmp_path, casts=["forward"]))
        assert not plan.synthetic and plan.trials == []
        assert plan.refused == [
            ("notes.tsv", f"{tmp_path}/raw/notes.tsv: a file, not a take: only .csv and .c3d "
             "are read"),
        ]  # fmt: skip

    def test_only_hidden_files_is_empty(self, tmp_path) -> None:
        (tmp_path / "raw").mkdir()
        (tmp_path / "raw" / ".gitkeep").touch()
        assert RunPlan(_cfg(tmp_path, casts=["forward"])).synthetic

    def test_c3d_takes(self, tmp_path) -> None:
        _takes(tmp_path, *ITER0[:2])
        _takes(tmp_path, *ITER0[2:], suffix=".c3d")
        plan = RunPlan(_cfg(tmp_path, casts=["forward"]))
        assert plan.trials == sorted(ITER0)
        assert plan.take_file("forward_iter0_probe_fast") == (
            f"{tmp_path}/raw/forward_iter0_probe_fast.c3d"
        )
        assert plan.casts["forward"].next_iteration == 1
        assert sorted(plan.take_files()) == sorted(
            f"{tmp_path}/raw/{t}{'.c3d' if 'probe' in t else '.csv'}" for t in ITER0
        )


class TestSameContent:
    def test_a_copy_and_a_link_count_once(self, tmp_path) -> None:
        _takes(tmp_path, *ITER0)
        raw = tmp_path / "raw"
        (raw / "forward_iter0_3.csv").write_bytes((raw / "forward_iter0_1.csv").read_bytes())
        os.symlink(raw / "forward_iter0_2.csv", raw / "forward_iter0_0.csv")
        plan = RunPlan(_cfg(tmp_path, casts=["forward"]))
        assert plan.trials == [
            "forward_iter0_0",
            "forward_iter0_1",
            "forward_iter0_probe_fast",
            "forward_iter0_probe_slow",
        ]
        reasons = dict(plan.refused)
        assert set(reasons) == {"forward_iter0_2", "forward_iter0_3"}
        # sorted by name: the link forward_iter0_0 comes first, so it is the take
        assert "the same content as take forward_iter0_0" in reasons["forward_iter0_2"]
        assert "a take counts once, as forward_iter0_1" in reasons["forward_iter0_3"]
        assert reasons["forward_iter0_3"].startswith(f"{raw}/forward_iter0_3.csv: ")

    def test_a_refused_name_does_not_hide_its_copy(self, tmp_path) -> None:
        """The first name of a content is the first one the plan places."""
        _takes(tmp_path, "forward_iter0_1")
        raw = tmp_path / "raw"
        (raw / "aaa_typo.csv").write_bytes((raw / "forward_iter0_1.csv").read_bytes())
        plan = RunPlan(_cfg(tmp_path, casts=["forward"]))
        assert plan.trials == ["forward_iter0_1"]
        assert "not named as the plan names takes" in dict(plan.refused)["aaa_typo"]

    def test_an_unreadable_take_is_refused(self, tmp_path) -> None:
        if os.geteuid() == 0:
            pytest.skip("root reads any file")
        _takes(tmp_path, "forward_iter0_1")
        (tmp_path / "raw" / "forward_iter0_1.csv").chmod(0)
        plan = RunPlan(_cfg(tmp_path, casts=["forward"]))
        assert "cannot be read" in dict(plan.refused)["forward_iter0_1"]


class TestManifests:
    def test_the_workflow_plan_names_manifests(self, tmp_path) -> None:
        _takes(tmp_path, *ITER0)
        (tmp_path / "trials.tsv").write_text("trial\tnotes\n")
        sums = tmp_path / "sums"
        plan = RunPlan(_cfg(tmp_path, casts=["forward"]), checksums=sums, write_checksums=True)
        assert plan.take_inputs(["forward_iter0_1"]) == [f"{sums}/takes/forward_iter0_1.json"]
        assert plan.sheet_inputs() == [f"{sums}/trials_sheet.json"]
        doc = json.loads((sums / "takes" / "forward_iter0_1.json").read_text())
        assert doc["sha256"] == hashlib.sha256(b"forward_iter0_1").hexdigest()
        assert doc["file"] == f"{tmp_path}/raw/forward_iter0_1.csv"

    def test_a_plain_plan_writes_nothing(self, tmp_path) -> None:
        _takes(tmp_path, *ITER0)
        sums = tmp_path / "sums"
        plan = RunPlan(_cfg(tmp_path, casts=["forward"]), checksums=sums)
        assert not sums.exists()
        assert plan.take_inputs(["forward_iter0_1"]) == [f"{tmp_path}/raw/forward_iter0_1.csv"]

    def test_synthetic_takes_are_their_own_inputs(self, tmp_path) -> None:
        sums = tmp_path / "sums"
        plan = RunPlan(_cfg(tmp_path, casts=["forward"]), checksums=sums, write_checksums=True)
        assert plan.take_inputs(["forward_iter0_1"]) == ["results/synthetic/forward_iter0_1.csv"]


class TestTrialsSheetPath:
    def test_a_missing_sheet_other_than_the_default_stops(self, tmp_path) -> None:
        cfg = _cfg(tmp_path, casts=["forward"])
        cfg["workflow"]["trials_sheet"] = str(tmp_path / "trails.tsv")
        with pytest.raises(ConfigError, match=r"workflow.trials_sheet: '.*trails.tsv' does not"):
            RunPlan(cfg)

    def test_a_folder_is_not_a_sheet(self, tmp_path) -> None:
        cfg = _cfg(tmp_path, casts=["forward"])
        (tmp_path / "sheet.tsv").mkdir()
        cfg["workflow"]["trials_sheet"] = str(tmp_path / "sheet.tsv")
        with pytest.raises(ConfigError, match=r"is not a file"):
            RunPlan(cfg)

    def test_the_default_may_be_missing(self, tmp_path, monkeypatch) -> None:
        monkeypatch.chdir(tmp_path)
        cfg = _cfg(tmp_path, casts=["forward"])
        cfg["workflow"]["trials_sheet"] = "config/trials.tsv"
        assert RunPlan(cfg).sheet == {}

    def test_a_file_that_is_not_a_tsv_is_not_read(self, tmp_path) -> None:
        secret = tmp_path / "secret"
        secret.write_text("root:$6$SECRETHASH:19000:0:99999:7:::\n")
        cfg = _cfg(tmp_path, casts=["forward"])
        cfg["workflow"]["trials_sheet"] = str(secret)
        with pytest.raises(ConfigError, match=r"not read: a trials sheet is .* \*\.tsv") as e:
            RunPlan(cfg)
        assert "SECRET" not in str(e.value) and "root:" not in str(e.value)


class TestCommandedCast:
    def _sheet(self, tmp_path: Path, base: str) -> dict:
        _takes(tmp_path, *ITER0)
        rows = "".join(f"{t}\tforward\t0\t{base}\n" for t in ITER0)
        (tmp_path / "trials.tsv").write_text("trial\tcast\titeration\ttrajectory\n" + rows)
        return _cfg(tmp_path, casts=["forward"])

    @pytest.mark.parametrize(
        "base",
        ["results/trajectories/forward_iter0.csv", "results/trajectories/forward_iter1.csv",
         "reports/x.csv"],
        ids=["iteration-0-itself", "a-later-iteration", "reports"],
    )  # fmt: skip
    def test_a_workflow_output_is_refused(self, tmp_path, base) -> None:
        with pytest.raises(ConfigError, match=r"iteration 0 plays the lab's own commanded cast"):
            RunPlan(self._sheet(tmp_path, base))

    def test_a_missing_file_is_refused(self, tmp_path, monkeypatch) -> None:
        monkeypatch.chdir(tmp_path)
        with pytest.raises(ConfigError, match=r"take 'forward_iter0_1'.*'mine.csv' does not exist"):
            RunPlan(self._sheet(tmp_path, "mine.csv"))

    def test_the_base_is_an_input_of_iteration_0(self, tmp_path, monkeypatch) -> None:
        monkeypatch.chdir(tmp_path)
        (tmp_path / "mine.csv").write_text("t_s\n")
        plan = RunPlan(
            self._sheet(tmp_path, "mine.csv"), checksums=tmp_path / "sums", write_checksums=True
        )
        assert plan.step_inputs("forward", 0)["base"] == [f"{tmp_path}/sums/bases/forward.json"]
        assert plan.step_inputs("forward", 1)["base"] == []
        assert plan.step_args("forward", 0)[-4:-2] == ["--trajectory", "mine.csv"]


class TestStepHash:
    def test_commanded_cast_ignores_what_the_takes_and_designs_read(self, tmp_path) -> None:
        """Iteration 0's file reruns on the arm, casts and limits, not on shaping or analysis."""
        base = RunPlan(_cfg(tmp_path, casts=["forward"]))
        cfg = _cfg(tmp_path, casts=["forward"])
        cfg["shaping"]["beta"] = 0.4
        cfg["analysis"]["window_s"] = 1.0
        other = RunPlan(cfg)
        assert other.step_hash(0) == base.step_hash(0)
        assert other.step_hash(1) != base.step_hash(1)
        cfg["limits"]["wrist"]["velocity_max_deg_s"] = 900.0
        assert RunPlan(cfg).step_hash(0) != base.step_hash(0)
