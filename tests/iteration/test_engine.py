"""The loop engine: the verdicts, the step back after a worse iteration, the whole loop on a plant.

A fake update and a fake plant make the engine's own rules testable with known
answers: the plant's "peak-to-peak" of a file is a number the test chooses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pytest

from flycast_analysis.config import load_config
from flycast_analysis.errors import LoopError
from flycast_analysis.io import JointLimits
from flycast_analysis.iteration import (
    Design,
    Iteration,
    LoopContext,
    LoopRun,
    LoopSettings,
    Take,
    best_iteration,
    iterate,
    iterate_many,
    judge_values,
    loop_step,
)
from flycast_analysis.shaping import ShapingSettings
from flycast_analysis.sim import ArmParams, RodParams, SampledTrajectory


def _traj(level: float, name: str = "f") -> SampledTrajectory:
    """A file whose wrist rests at ``level`` [rad]: the fake plant reads its p2p from it."""
    t = np.arange(11) * 1e-3
    q = np.zeros((11, 3))
    q[:, 2] = level
    return SampledTrajectory(t, q, np.zeros((11, 3)), np.zeros((11, 3)), name=name)


def _take(p2p: float, name: str = "t", purpose: str = "repeat") -> Take:
    z = np.zeros(3)
    return Take(name, purpose, np.arange(3.0), z, z, z, z, z, p2p, 0.5, 0.8)


@pytest.fixture(scope="module")
def ctx() -> LoopContext:
    cfg = load_config(None)
    return LoopContext(
        RodParams.from_config(cfg["rod"]),
        ArmParams.from_config(cfg["arm"]),
        JointLimits.from_config(cfg["limits"]),
        LoopSettings.from_config(cfg["loop"]),
        ShapingSettings.from_config(cfg["shaping"], terminal_key="robot_terminal"),
        1.2,
        1e-3,
        "fake",
    )


class TestJudgeValues:
    def test_accepted_and_refused(self) -> None:
        # iteration 0: 2.0 m; 1: 0.10 m (95 %); 2: 0.13 m (1.5 points above the best: refused);
        # 3: 0.115 m (0.75 points above: accepted, the best stays 0.10)
        v = judge_values([(0, [2.0]), (1, [0.1]), (2, [0.13]), (3, [0.115])], 1.0)
        assert [x.status for x in v] == ["nominal", "accepted", "refused", "accepted"]
        assert v[1].reduction_pct == pytest.approx(95.0)
        assert v[2].points_above_best == pytest.approx(1.5)
        assert v[3].points_above_best == pytest.approx(0.75)
        assert best_iteration(v) == 1
        assert "loop.worse_by_points" in v[2].why

    def test_mean_and_sd_of_the_repeats(self) -> None:
        v = judge_values([(0, [2.0, 2.2]), (1, [0.1, 0.3])], 1.0)
        assert v[0].mean_m == pytest.approx(2.1)
        assert v[1].mean_m == pytest.approx(0.2)
        assert v[1].sd_m == pytest.approx(math.sqrt(0.02))
        assert v[1].n == 2

    def test_unmeasured(self) -> None:
        v = judge_values([(0, [2.0]), (1, [])], 1.0)
        assert v[1].status == "unmeasured"

    def test_all_accepts_every_iteration(self) -> None:
        v = judge_values([(0, [2.0]), (1, [0.1]), (2, [1.0])], 1.0, "all")
        assert [x.status for x in v] == ["nominal", "accepted", "accepted"]


@dataclass
class FakeUpdate:
    """Designs a file whose wrist level is the base's minus ``step`` (blends: convex)."""

    name: str = "fake"
    probes: tuple[str, ...] = ()
    step: float = 1.0
    calls: list[tuple[str, int]] = field(default_factory=list)

    def design(self, history, base) -> Design:
        self.calls.append(("design", base))
        level = float(history[base].trajectory.q[0, 2]) - self.step
        return Design(_traj(level), {"level": level})

    def blend(self, history, base, last, fraction) -> Design:
        self.calls.append(("blend", base))
        a = float(history[base].trajectory.q[0, 2])
        b = float(history[last].trajectory.q[0, 2])
        return Design(_traj(a + fraction * (b - a)), {"level": a + fraction * (b - a)})


class TestLoopStep:
    def test_designs_from_the_best_after_an_accepted_iteration(self, ctx) -> None:
        hist = [
            Iteration(0, _traj(10.0), (_take(2.0),)),
            Iteration(1, _traj(9.0), (_take(0.10),)),
            Iteration(2, _traj(8.0), (_take(0.105),)),  # accepted, not the best
        ]
        upd = FakeUpdate()
        d = loop_step(hist, upd, ctx)
        assert d.record["kind"] == "design"
        assert d.record["base_iteration"] == 1
        assert d.record["level"] == pytest.approx(8.0)  # from iteration 1's file, not 2's
        assert [v["status"] for v in d.record["verdicts"]] == ["nominal", "accepted", "accepted"]

    def test_steps_back_after_a_worse_iteration(self, ctx) -> None:
        hist = [
            Iteration(0, _traj(10.0), (_take(2.0),)),
            Iteration(1, _traj(9.0), (_take(0.10),)),
            Iteration(2, _traj(7.0), (_take(0.50),)),  # 20 points worse: refused
        ]
        d = loop_step(hist, FakeUpdate(), ctx)
        assert d.record["kind"] == "step_back"
        assert d.record["base_iteration"] == 1
        # the best plus loop.step_back (0.5) of the refused step: 9 + 0.5 (7 - 9)
        assert d.record["level"] == pytest.approx(8.0)
        assert d.record["step_fraction"] == pytest.approx(ctx.settings.step_back)
        assert "iteration 2 measures" in d.record["why"]

    def test_two_refusals_halve_again(self, ctx) -> None:
        hist = [
            Iteration(0, _traj(10.0), (_take(2.0),)),
            Iteration(1, _traj(9.0), (_take(0.10),)),
            Iteration(2, _traj(7.0), (_take(0.50),)),
            Iteration(3, _traj(8.0), (_take(0.40),)),  # the step back, worse again
        ]
        d = loop_step(hist, FakeUpdate(), ctx)
        assert d.record["step_fraction"] == pytest.approx(ctx.settings.step_back**2)
        assert d.record["level"] == pytest.approx(9.0 + 0.25 * (8.0 - 9.0))


@dataclass
class FakePlant:
    """p2p = |wrist level| / 10: a file closer to level 0 rings less."""

    played: list[str] = field(default_factory=list)

    def play(self, trajectory, *, name, purpose) -> Take:
        self.played.append(name)
        return _take(abs(float(trajectory.q[0, 2])) / 10.0, name, purpose)


class TestIterate:
    def test_plays_the_plan_and_never_keeps_a_worse_file(self, ctx) -> None:
        # steps of 6 from 10: 4 (accepted), -2 (better: 0.2 m), -8 (worse: refused),
        # then the step back: -2 + 0.5 (-8 + 2) = -5 (still worse than -2: refused)
        plant = FakePlant()
        res = iterate(plant, FakeUpdate(step=6.0), ctx, _traj(10.0), 4)
        levels = [float(it.trajectory.q[0, 2]) for it in res.history]
        assert levels == pytest.approx([10.0, 4.0, -2.0, -8.0, -5.0])
        status = [v.status for v in res.verdicts(ctx.settings.worse_by_points)]
        assert status == ["nominal", "accepted", "accepted", "refused", "refused"]
        assert res.next_design is not None
        assert res.next_design.record["kind"] == "step_back"
        # the plan's names: loop.repeats repeats per iteration, no probes for this update
        assert plant.played[: ctx.settings.repeats] == [
            f"fake_iter0_{i + 1}" for i in range(ctx.settings.repeats)
        ]
        assert res.takes == 5 * ctx.settings.repeats

    def test_an_update_that_cannot_design_stops_the_loop(self, ctx) -> None:
        class Broken(FakeUpdate):
            def design(self, history, base):
                raise LoopError("no model")

        res = iterate(FakePlant(), Broken(), ctx, _traj(10.0), 3)
        assert res.stopped == "designing iteration 1: no model"
        assert len(res.history) == 1
        with pytest.raises(LoopError, match="designing iteration 1: no model"):
            iterate(FakePlant(), Broken(), ctx, _traj(10.0), 3, on_failure="raise")


@dataclass
class FakeBatchPlant(FakePlant):
    """FakePlant that also plays many takes at once; a level of exactly 99 cannot be measured."""

    calls: list[int] = field(default_factory=list)

    def play_many(self, requests):
        self.calls.append(len(requests))
        out = []
        for traj, name, purpose in requests:
            if float(traj.q[0, 2]) == 99.0:
                out.append(LoopError(f"{name}: not measured"))
            else:
                out.append(self.play(traj, name=name, purpose=purpose))
        return out


class TestIterateMany:
    @pytest.mark.parametrize("plant_type", [FakePlant, FakeBatchPlant], ids=["one", "many"])
    def test_each_loop_as_iterate_runs_it(self, ctx, plant_type) -> None:
        starts, steps = (10.0, -3.0, 7.0), (6.0, 1.0, 2.5)
        alone = [
            iterate(FakePlant(), FakeUpdate(step=s), ctx, _traj(x), 4)
            for x, s in zip(starts, steps, strict=True)
        ]
        runs = [
            LoopRun(FakeUpdate(step=s), ctx, _traj(x)) for x, s in zip(starts, steps, strict=True)
        ]
        plant = plant_type()
        many = iterate_many(plant, runs, 4)
        for a, m in zip(alone, many, strict=True):
            assert [float(it.trajectory.q[0, 2]) for it in m.history] == [
                float(it.trajectory.q[0, 2]) for it in a.history
            ]
            assert [it.peak_to_peak()[0] for it in m.history] == [
                it.peak_to_peak()[0] for it in a.history
            ]
            assert m.next_design.record == a.next_design.record
        if plant_type is FakeBatchPlant:
            # every iteration's takes of the three loops in one call
            assert plant.calls == [3 * ctx.settings.repeats] * 5

    def test_a_loop_that_fails_stops_alone(self, ctx) -> None:
        # the second loop's iteration 1 plays level 99: not measured; the others go on
        runs = [
            LoopRun(FakeUpdate(step=1.0), ctx, _traj(10.0)),
            LoopRun(FakeUpdate(step=1.0), ctx, _traj(100.0)),
            LoopRun(FakeUpdate(step=2.0), ctx, _traj(10.0)),
        ]
        plant = FakeBatchPlant()
        a, b, c = iterate_many(plant, runs, 3)
        assert a.stopped is None and c.stopped is None and len(a.history) == 4
        assert b.stopped == "iteration 1: fake_iter1_1: not measured" and len(b.history) == 1
        assert plant.calls[2:] == [2 * ctx.settings.repeats] * 2  # loop b no longer plays
        with pytest.raises(LoopError, match="iteration 1: fake_iter1_1: not measured"):
            iterate_many(FakeBatchPlant(), runs, 3, on_failure="raise")

    def test_first_iteration_given(self, ctx) -> None:
        first = Iteration(0, _traj(10.0), (_take(1.0),))
        runs = [LoopRun(FakeUpdate(step=1.0), ctx, _traj(10.0), first=first)]
        plant = FakeBatchPlant()
        (res,) = iterate_many(plant, runs, 2)
        assert res.history[0] is first
        assert plant.calls == [0, ctx.settings.repeats, ctx.settings.repeats]

    def test_ending_at_the_last_measurement(self, ctx) -> None:
        # design_after_last False: iteration n_max is measured by the plant
        # without identification, and nothing is designed from it, so an
        # update that cannot design past n_max no longer stops the loop
        designs = []

        class Counting(FakeUpdate):
            def design(self, history, base):
                designs.append(len(history))
                if len(history) > 2:
                    raise LoopError("no model")
                return super().design(history, base)

        @dataclass
        class Plant(FakeBatchPlant):
            unidentified: list[str] = field(default_factory=list)

            def without_identification(self):
                outer = self

                class Unidentified(FakeBatchPlant):
                    def play(self, trajectory, *, name, purpose):
                        outer.unidentified.append(name)
                        return FakeBatchPlant.play(self, trajectory, name=name, purpose=purpose)

                return Unidentified()

        plant = Plant()
        full, short = (
            iterate_many(plant, [LoopRun(Counting(step=1.0), ctx, _traj(10.0))], 2, **kw)[0]
            for kw in ({}, {"design_after_last": False})
        )
        assert full.stopped == "designing iteration 3: no model"
        assert short.stopped is None and short.next_design is None
        assert len(short.history) == len(full.history) == 3
        assert [it.peak_to_peak()[0] for it in short.history] == [
            it.peak_to_peak()[0] for it in full.history
        ]
        assert designs == [1, 2, 3, 1, 2]  # no design from the short loop's iteration 2
        assert plant.unidentified == [f"fake_iter2_{i + 1}" for i in range(ctx.settings.repeats)]
