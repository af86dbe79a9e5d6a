"""The plan's take names and what an iteration still needs (iteration._plan)."""

from __future__ import annotations

import pytest

from flycast_analysis.iteration import (
    PROBES,
    TakeName,
    iteration_takes,
    parse_take_name,
    trajectory_path,
)


class TestParseTakeName:
    @pytest.mark.parametrize(
        ("name", "want"),
        [
            ("forward_iter0_1", TakeName("forward", 0, "repeat")),
            ("forward_iter3_2", TakeName("forward", 3, "repeat")),
            ("forward_iter1_probe_slow", TakeName("forward", 1, "probe_slow")),
            ("forward_iter1_probe_fast_2", TakeName("forward", 1, "probe_fast")),
            ("back_iter12_morning-a", TakeName("back", 12, "repeat")),
            ("forward_before_7", TakeName("forward", 0, "repeat")),
            ("forward_after_x", TakeName("forward", 1, "repeat")),
            ("my-cast_iter2_probe_slow", TakeName("my-cast", 2, "probe_slow")),
        ],
        ids=lambda v: v if isinstance(v, str) else "",
    )
    def test_names(self, name: str, want: TakeName) -> None:
        assert parse_take_name(name) == want

    @pytest.mark.parametrize("name", ["take07", "forward_1", "forward_iterX_1", "forward_iter1_"])
    def test_not_a_plan_name(self, name: str) -> None:
        assert parse_take_name(name) is None


class TestIterationTakes:
    def test_a_fresh_iteration(self) -> None:
        rows = iteration_takes("forward", 2, 2, PROBES)
        assert [r.take for r in rows] == [
            "forward_iter2_1",
            "forward_iter2_2",
            "forward_iter2_probe_slow",
            "forward_iter2_probe_fast",
        ]
        assert [r.trajectory for r in rows] == [
            "results/trajectories/forward_iter2.csv",
            "results/trajectories/forward_iter2.csv",
            "results/trajectories/forward_iter2_probe_slow.csv",
            "results/trajectories/forward_iter2_probe_fast.csv",
        ]
        assert {r.iteration for r in rows} == {2}
        assert [r.purpose for r in rows] == ["repeat", "repeat", "probe_slow", "probe_fast"]

    def test_what_is_recorded_is_not_asked_again(self) -> None:
        have = ["forward_iter1_1", "forward_iter1_probe_fast", "forward_before_9", "back_iter1_2"]
        rows = iteration_takes("forward", 1, 2, PROBES, have=have)
        assert [r.take for r in rows] == ["forward_iter1_2", "forward_iter1_probe_slow"]

    def test_a_refused_take_is_replaced_under_a_new_name(self) -> None:
        have = [
            "forward_iter1_1",
            "forward_iter1_2",
            "forward_iter1_probe_slow",
            "forward_iter1_probe_fast",
        ]
        ok = ["forward_iter1_1", "forward_iter1_probe_fast"]
        rows = iteration_takes("forward", 1, 2, PROBES, have=have, accepted=ok)
        assert [r.take for r in rows] == ["forward_iter1_3", "forward_iter1_probe_slow_2"]

    def test_legacy_before_takes_count_for_iteration_0(self) -> None:
        rows = iteration_takes("forward", 0, 2, (), have=["forward_before_a", "forward_before_b"])
        assert rows == []

    def test_trajectory_path(self) -> None:
        assert trajectory_path("back", 0) == "results/trajectories/back_iter0.csv"
        assert trajectory_path("back", 4, "probe_fast") == (
            "results/trajectories/back_iter4_probe_fast.csv"
        )
