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
    LoopSettings,
    Take,
    best_iteration,
    iterate,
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

    def design(self, history, base) -> Design:  # noqa: ANN001
        self.calls.append(("design", base))
        level = float(history[base].trajectory.q[0, 2]) - self.step
        return Design(_traj(level), {"level": level})

    def blend(self, history, base, last, fraction) -> Design:  # noqa: ANN001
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

    def play(self, trajectory, *, name, purpose) -> Take:  # noqa: ANN001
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
            def design(self, history, base):  # noqa: ANN001
                raise LoopError("no model")

        res = iterate(FakePlant(), Broken(), ctx, _traj(10.0), 3)
        assert res.stopped == "designing iteration 1: no model"
        assert len(res.history) == 1
        with pytest.raises(LoopError, match="designing iteration 1: no model"):
            iterate(FakePlant(), Broken(), ctx, _traj(10.0), 3, on_failure="raise")
