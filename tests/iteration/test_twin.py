"""The twin update, run as the lab's loop on a rod the config does not describe.

The plant is the package's simulator playing a rod whose masses are 15 % above
the config's (the twin starts from the config's rod, as a lab's would), with
+-1 % take-to-take variation; each take is measured as the analysis measures a
lab's. Every goal is asserted on the plant's own tip (the rod without the
variation, W = 1.2 s from the end of each file), not on the loop's numbers. The
independent check with MuJoCo as the lab is tests/workflow/test_lab_loop.py.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from flycast_analysis.analysis import residual_peak_to_peak
from flycast_analysis.config import load_config
from flycast_analysis.errors import LoopError
from flycast_analysis.io import JointLimits, check_trajectory
from flycast_analysis.iteration import (
    LoopContext,
    LoopSettings,
    SimulatorPlant,
    TwinCalibration,
    TwinUpdate,
    iterate,
    loop_step,
    play_iteration,
    time_scaled,
)
from flycast_analysis.shaping import ShapingSettings, sample_trajectory
from flycast_analysis.sim import ArmParams, RodParams, cast_from_config, simulate_cast

W = 1.2


def truth_p2p(rod: RodParams, arm: ArmParams, traj) -> float:
    """The plant's own tip: the point-set diameter over W from the file's end [m]."""
    end = float(traj.t_end_s)
    sim = simulate_cast(rod, arm, traj, dt_s=1e-3, duration_s=end + W + 0.2)
    return residual_peak_to_peak(sim.tip_x, sim.tip_y, sim.t, end, W).value_m


@pytest.fixture(scope="module")
def setup():
    cfg = load_config(None)
    model = RodParams.from_config(cfg["rod"])
    arm = ArmParams.from_config(cfg["arm"])
    ctx = LoopContext(
        model,
        arm,
        JointLimits.from_config(cfg["limits"]),
        LoopSettings.from_config(cfg["loop"]),
        ShapingSettings.from_config(cfg["shaping"], terminal_key="robot_terminal"),
        W,
        1e-3,
        "forward",
    )
    lab = replace(model, mass=model.mass * 1.15, inertia=model.inertia * 1.15)
    start = sample_trajectory(cast_from_config(cfg, "forward"), 1e-3, name="forward_iter0")
    return cfg, ctx, lab, arm, start


@pytest.fixture(scope="module")
def loop(setup):
    _, ctx, lab, arm, start = setup
    plant = SimulatorPlant(lab, arm, jitter_frac=0.01, seed=3, after_end_s=2.5)
    return iterate(plant, TwinUpdate(ctx), ctx, start, 3), plant


class TestLoopOnAnUndescribedRod:
    def test_reductions_measured_on_the_plants_tip(self, setup, loop) -> None:
        _, _, lab, arm, start = setup
        res, _ = loop
        p0 = truth_p2p(lab, arm, start)
        red = [100 * (1 - truth_p2p(lab, arm, it.trajectory) / p0) for it in res.history[1:]]
        assert red[2] >= 95.0, red  # iteration 3
        assert max(red) >= 97.0, red
        # no file more than 2 points worse than the best before it
        for k in range(1, len(red)):
            assert red[k] >= max(red[:k]) - 2.0, red

    def test_the_iteration_3_file_on_rods_off_by_10_percent(self, setup, loop) -> None:
        _, _, lab, arm, start = setup
        res, _ = loop
        last = res.history[3].trajectory
        for s in (0.81, 1.21):  # first mode about -10 % / +10 %
            r = replace(lab, stiffness=lab.stiffness * s)
            red = 1 - truth_p2p(r, arm, last) / truth_p2p(r, arm, start)
            assert red >= 0.85, (s, red)

    def test_the_cast_before_the_rsp_and_the_tip_speed_at_it(self, setup, loop) -> None:
        _, _, lab, arm, start = setup
        res, _ = loop
        t_s = float(res.history[1].record["twin"]["t_s"])
        a = simulate_cast(lab, arm, start, 1e-3, 3.0)
        b = simulate_cast(lab, arm, res.history[3].trajectory, 1e-3, 3.0)
        pre = a.t <= t_s
        moved = np.hypot(b.tip_x[pre] - a.tip_x[pre], b.tip_y[pre] - a.tip_y[pre])
        assert moved.max() <= 1e-3
        k = int(np.searchsorted(a.t, t_s))

        def speed(s) -> float:
            return math.hypot(*(np.gradient(c, s.t)[k] for c in (s.tip_x, s.tip_y)))

        assert speed(b) == pytest.approx(speed(a), rel=0.01)

    def test_takes_and_the_plan(self, loop) -> None:
        res, plant = loop
        # iterations 0 ... 3: two repeats and two probes each
        assert res.takes == 16 <= 24
        assert plant.casts_played == 16
        assert {tk.purpose for tk in res.history[2].takes} == {"repeat", "probe_slow", "probe_fast"}

    def test_the_record_carries_the_calibration(self, loop) -> None:
        res, _ = loop
        tw = res.history[1].record["twin"]
        cal = tw["calibration"]
        assert cal["rms_m"] < cal["rms_start_m"]
        assert cal["rms_m"] <= 0.08
        # masses 15 % up, read by a stiffness-only twin as stiffness ~13 % down (k / m)
        assert np.mean(cal["stiffness_scale"]) == pytest.approx(1 / 1.15, rel=0.05)
        # each later step restores the twin from the record, not by calibrating again
        assert res.history[2].record["twin"]["calibration"] == cal


class TestRefusals:
    def test_a_calibration_that_does_not_fit_is_refused_with_its_number(self, setup) -> None:
        _, ctx, lab, arm, start = setup
        tight = replace(
            ctx,
            settings=replace(
                ctx.settings, twin=replace(ctx.settings.twin, calibration_max_rms_m=1e-4)
            ),
        )
        plant = SimulatorPlant(lab, arm, jitter_frac=0.01, seed=3, after_end_s=2.5)
        it0 = play_iteration(plant, 0, start, TwinUpdate(tight), tight)
        with pytest.raises(LoopError, match=r"calibration refused: .* by 0\.\d+ m RMS .*0\.0001 m"):
            loop_step([it0], TwinUpdate(tight), tight)

    def test_a_missing_probe_is_named(self, setup, loop) -> None:
        _, ctx, *_ = setup
        res, _ = loop
        it1 = res.history[1]
        no_probe = replace(it1, takes=tuple(t for t in it1.takes if t.purpose != "probe_slow"))
        with pytest.raises(LoopError, match="iteration 1 has no accepted probe_slow take"):
            loop_step([res.history[0], no_probe], TwinUpdate(ctx), ctx)

    def test_a_restored_calibration_must_be_whole(self, setup) -> None:
        _, ctx, *_ = setup
        with pytest.raises(LoopError, match="not a twin calibration record"):
            TwinCalibration.from_dict(ctx.model, {"stiffness_scale": [1.0, 1.0]})


@pytest.fixture(scope="module")
def bounded(setup, loop):
    """Iteration 1 designed again under a bound of 30 deg and 150 deg/s on the correction."""
    _, ctx, *_ = setup
    res, _ = loop
    c = replace(ctx, settings=replace(ctx.settings, correction_max_deg=30.0,
                                      correction_rate_max_deg_s=150.0))  # fmt: skip
    it0 = replace(res.history[0], record={"twin": res.history[1].record["twin"]})
    return c, loop_step([it0], TwinUpdate(c), c), res.history[0].trajectory


class TestBudget:
    """The lab's bound on the correction is a constraint of the design, honoured by the file."""

    def test_the_written_file_keeps_the_bounds(self, bounded) -> None:
        _, design, start = bounded
        traj = design.trajectory
        q0, qd0, _ = start.evaluate(traj.t)
        corr = np.degrees(np.abs(traj.q[:, 2] - q0[:, 2]))
        rate = np.degrees(np.abs(traj.qd[:, 2] - qd0[:, 2]))
        assert corr.max() <= 30.0 + 1e-6
        assert rate.max() <= 150.0 + 1e-6
        assert design.record["peak_correction_deg"] <= 30.0 + 1e-6

    def test_every_file_it_makes_passes_the_checks(self, bounded) -> None:
        c, design, _ = bounded
        for scale in (1.0, 1.0 - c.settings.twin.band, 1.0 + c.settings.twin.band):
            tr = design.trajectory if scale == 1.0 else time_scaled(design.trajectory, scale, 1e-3)
            assert check_trajectory(tr.t, tr.q, tr.qd, tr.qdd, c.limits, 1000.0) == []
