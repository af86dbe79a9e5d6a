"""Tests of flycast_analysis.studies: a shaping step, the simulator loop, shaping from trials."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from flycast_analysis.analysis import tip_lag
from flycast_analysis.config import load_config
from flycast_analysis.errors import (
    ConfigError,
    ShapingError,
)
from flycast_analysis.io import check_trajectory
from flycast_analysis.shaping import (
    ShapingSettings,
    kkt_step,
    sample_on_grid,
    sample_trajectory,
)
from flycast_analysis.sim import ArmParams, RodParams, cast_from_config
from flycast_analysis.studies import study_settings


@pytest.fixture(scope="module")
def cfg():
    return load_config()


@pytest.fixture(scope="module")
def setup(cfg):
    st = study_settings(cfg)
    return st


@pytest.fixture(scope="module")
def iteration0(setup):
    """The study's cast played once on the simulator (the loop's iteration 0)."""
    return setup.nominal()


@pytest.fixture(scope="module")
def nominal(iteration0):
    """Its take, as the studies read it: the trajectory, the simulation, the measurement."""
    tk = iteration0.takes[0]

    class Nominal:
        trajectory = iteration0.trajectory
        sim = tk.sim
        measurement = tk.measurement

    return Nominal


def _step(nominal, settings, **kw):
    m = nominal.measurement
    d0, dd0 = m.x0("fit")
    return kkt_step(
        nominal.trajectory,
        t_s=m.rsp.t_s,
        omega_n_rad_s=m.fit.omega_n_rad_s,
        zeta=m.fit.zeta,
        delta0=d0,
        delta_dot0=dd0,
        settings=settings,
        **kw,
    )


class TestTipLag:
    def test_horizontal_rest(self, nominal):
        # At t = 0 the handle is horizontal (theta_1 = 0): the lag is minus the tip's
        # height above the wrist (gravity sag: the tip hangs below, lag > 0).
        sim = nominal.sim
        lag, chord, length = tip_lag(sim)
        assert sim.theta[0, 0] == pytest.approx(0.0, abs=1e-12)
        assert lag[0] == pytest.approx(-(sim.tip_y[0] - sim.joint_y[0, 0]), rel=1e-12)
        assert lag[0] > 0
        np.testing.assert_allclose(
            length, np.hypot(sim.tip_x - sim.joint_x[:, 0], sim.tip_y - sim.joint_y[:, 0])
        )
        assert chord[0] < 0


class TestDetectRspSim:
    def test_nominal(self, nominal):
        rsp = nominal.measurement.rsp
        # the loading bend (about -40 deg at 0.48 s) crosses zero near 0.59 s
        assert 0.55 < rsp.t_s < 0.62
        assert rsp.max_bend_rad < -math.radians(20)

    def test_same_after_shaping(self, nominal, setup):
        step = _step(nominal, setup.shaping)
        take = setup.plant().play(step.trajectory, name="shaped", purpose="repeat")
        # the crossing is interpolated through samples just after t_s, which shaping moves
        assert take.measurement.rsp.t_s == pytest.approx(nominal.measurement.rsp.t_s, abs=1e-6)


class TestSampleOnGrid:
    def test_copies_knots(self, setup):
        tr = sample_trajectory(setup.cast, 1e-3)
        t = np.arange(1000) * 1e-3
        q, qd, qdd = sample_on_grid(tr, t)
        n = tr.t.size
        assert np.array_equal(q[:n], tr.q) and np.array_equal(qd[:n], tr.qd)
        assert np.array_equal(qdd[:n], tr.qdd)
        assert np.all(qd[n:] == 0)  # held after the end


class TestKktStep:
    def test_before_rsp_bit_identical(self, nominal, setup):
        step = _step(nominal, setup.shaping)
        new = step.trajectory
        t_s = nominal.measurement.rsp.t_s
        before = new.t < t_s
        q, qd, qdd = setup.cast.evaluate(new.t[before])
        assert np.array_equal(new.q[before], q)
        assert np.array_equal(new.qd[before], qd)
        assert np.array_equal(new.qdd[before], qdd)
        # shoulder and elbow are never changed
        q_all, qd_all, _ = setup.cast.evaluate(new.t)
        assert np.array_equal(new.q[:, :2], q_all[:, :2])
        assert np.array_equal(new.qd[:, :2], qd_all[:, :2])
        # second step on a sampled trajectory: its samples before t_s are copied exactly
        m = nominal.measurement
        step2 = kkt_step(
            new,
            t_s=t_s,
            omega_n_rad_s=m.fit.omega_n_rad_s,
            zeta=m.fit.zeta,
            delta0=0.0,
            delta_dot0=-1.0,
            settings=setup.shaping,
        )
        k = int(np.sum(before))
        assert np.array_equal(step2.trajectory.q[:k], new.q[:k])
        assert np.array_equal(step2.trajectory.qdd[:k], new.qdd[:k])

    def test_velocity_terminal_is_continuous_and_stops(self, nominal, setup):
        sh = replace(setup.shaping, design=replace(setup.shaping.design, terminal="velocity"))
        step = _step(nominal, sh)
        tr = step.trajectory
        end = step.t_s + step.T_s
        k = int(np.searchsorted(tr.t, end))
        assert abs(tr.qd[min(k, tr.t.size - 1), 2]) < 1e-6
        assert check_trajectory(tr.t, tr.q, tr.qd, tr.qdd, None, 1000.0) == []

    def test_grid_and_interval(self, nominal, setup):
        step = _step(nominal, setup.shaping)
        dt = np.diff(step.trajectory.t)
        np.testing.assert_allclose(dt, 1e-3, rtol=1e-9)
        fit = nominal.measurement.fit
        if setup.shaping.interval_reading == "period_multiple":
            T = setup.shaping.period_multiple * 2 * math.pi / fit.omega_d_rad_s
            assert step.T_s == pytest.approx(T, abs=1e-3)
        assert step.trajectory.t[-1] >= step.t_s + step.T_s - 1e-12

    def test_T_too_short(self, nominal, setup):
        sh = replace(setup.shaping, interval_reading="period_multiple", period_multiple=0.01)
        with pytest.raises(ShapingError, match=r"too short|T ="):
            _step(nominal, sh)

    @pytest.mark.parametrize(
        "field,value",
        [
            ("zeta", math.nan),
            ("zeta", 1.5),
            ("omega_n_rad_s", -1.0),
            ("delta0", math.inf),
            ("t_s", -0.1),
        ],
        ids=["zeta-nan", "zeta-over", "omega-negative", "delta0-inf", "t_s-negative"],
    )
    def test_exceptions(self, nominal, setup, field, value):
        m = nominal.measurement
        kw = dict(
            t_s=m.rsp.t_s,
            omega_n_rad_s=m.fit.omega_n_rad_s,
            zeta=m.fit.zeta,
            delta0=0.0,
            delta_dot0=-1.0,
        )
        kw[field] = value
        with pytest.raises(ShapingError):
            kkt_step(nominal.trajectory, settings=setup.shaping, **kw)


class TestShapingSettings:
    def test_from_config(self, cfg):
        s = ShapingSettings.from_config(cfg["shaping"])
        assert s.gamma_in == cfg["shaping"]["gamma_in"]
        assert s.design.terminal == cfg["shaping"]["terminal"]
        r = ShapingSettings.from_config(cfg["shaping"], terminal_key="robot_terminal")
        assert r.design.terminal == "velocity"

    def test_exceptions(self, cfg):
        with pytest.raises(ConfigError, match="shaping"):
            ShapingSettings.from_config({**cfg["shaping"], "gamma_in": 0.0})
        with pytest.raises(ConfigError, match=r"shaping\.grid_dt_s"):
            ShapingSettings.from_config(
                {k: v for k, v in cfg["shaping"].items() if k != "grid_dt_s"}
            )


class TestStudyLoop:
    """A study plays the loop engine on the simulator (the paper's update, every iteration kept)."""

    def test_keeps_every_iteration(self, setup, iteration0):
        res = setup.run(2, nominal=iteration0)
        assert [r.n for r in res.records] == [0, 1, 2]
        assert res.records[0].step is not None and res.records[-1].step is None
        tb = res.table("arm_stop")
        assert tb["n_max"] == [0, 1, 2]
        assert all(v is not None and v > 0 for v in tb["peak_to_peak_m"])
        # each iteration simulates the previous iteration's shaped trajectory
        assert res.records[1].trajectory is res.records[0].step.trajectory

    def test_reduces_peak_to_peak(self, setup, iteration0):
        # with the defaults each of three shapings reduces the peak-to-peak and the third
        # leaves at most 1/3 of it (measured: 3.43 -> 1.66 -> 0.86 -> 0.44 m)
        res = setup.run(3, nominal=iteration0)
        p = res.table(setup.reading)["peak_to_peak_m"]
        assert p[3] < p[2] < p[1] < p[0]
        assert p[3] <= (1 - 2 / 3) * p[0]

    def test_exceptions(self, cfg):
        with pytest.raises(ConfigError, match="x0_source"):
            study_settings(cfg, x0_source="guess")

    def test_failure_stops_or_raises(self, setup, iteration0):
        bad = replace(setup.shaping, interval_reading="period_multiple", period_multiple=0.01)
        res = setup.run(2, shaping=bad, nominal=iteration0, on_failure="stop")
        assert len(res.records) == 1 and "iteration 1" in (res.stopped or "")
        with pytest.raises(ShapingError, match="iteration 1"):
            setup.run(2, shaping=bad, nominal=iteration0)

    def test_table2_numbers_are_the_engines(self, setup, iteration0):
        """The studies' loop is the engine the lab's loop runs (one copy of the loop): the
        paper's update played by the engine gives the Table 2 numbers measured before the
        engine existed (3.4337 -> 1.6563 -> 0.8617 m, to 1e-4 m)."""
        res = setup.run(2, nominal=iteration0)
        p = res.table(setup.reading)["peak_to_peak_m"]
        assert p == pytest.approx([3.4337, 1.6563, 0.8617], abs=1e-4)
        assert res.update == "paper"


class TestTable2Requirement:
    # >= 80 % below n_max = 0 at the best n_max (the paper: 2.804 -> 0.470 m,
    # 83 %), and the paper's trend: the minimum at n_max = 3, rising after it.
    # Measured with the defaults: 3.43 -> 1.66 -> 0.86 -> 0.44 -> 0.47 -> 0.48 m (87 %).
    def test_80_percent_reduction(self, setup):
        res = setup.run(5)
        p = res.table(setup.reading)["peak_to_peak_m"]
        best = min(range(1, 6), key=lambda n: p[n])
        assert p[best] <= 0.2 * p[0]
        assert best == 3 and p[4] > p[3]


class TestPaperUpdateFromTakes:
    """The paper's update reads the takes' identified models: their mean, as the old
    shape_from_trial did, and the KKT step it gives is the simulator's own step."""

    def test_one_take_gives_the_simulators_step(self, setup, iteration0, nominal):
        from flycast_analysis.iteration import LoopContext, PaperUpdate

        ctx = LoopContext(setup.rod, setup.arm, setup.limits, setup.loop, setup.shaping,
                          setup.window_s, 1e-3, "table1")  # fmt: skip
        d = PaperUpdate(ctx).design([iteration0], 0)
        step = _step(nominal, setup.shaping)
        assert np.array_equal(d.trajectory.q, step.trajectory.q)
        assert d.record["identified"]["takes"] == ["nominal"]

    def test_mean_of_the_repeats(self, setup, iteration0):
        from dataclasses import replace as rp

        from flycast_analysis.iteration import Iteration, LoopContext, PaperUpdate

        tk = iteration0.takes[0]
        other = rp(tk, name="b", rsp_time_s=tk.rsp_time_s + 0.002,
                   model=rp(tk.model, zeta=tk.model.zeta * 1.5))  # fmt: skip
        it = Iteration(0, iteration0.trajectory, (tk, other))
        ctx = LoopContext(setup.rod, setup.arm, setup.limits, setup.loop, setup.shaping,
                          setup.window_s, 1e-3, "table1")  # fmt: skip
        rec = PaperUpdate(ctx).design([it], 0).record["identified"]
        assert rec["zeta"] == pytest.approx(1.25 * tk.model.zeta)
        assert rec["rsp_time_s"] == pytest.approx(tk.rsp_time_s + 0.001)

    def test_a_take_without_a_model_is_named(self, setup, iteration0):
        from dataclasses import replace as rp

        from flycast_analysis.errors import LoopError
        from flycast_analysis.iteration import Iteration, LoopContext, PaperUpdate

        it = Iteration(0, iteration0.trajectory, (rp(iteration0.takes[0], name="x", model=None),))
        ctx = LoopContext(setup.rod, setup.arm, setup.limits, setup.loop, setup.shaping,
                          setup.window_s, 1e-3, "table1")  # fmt: skip
        with pytest.raises(LoopError, match="not identified: x"):
            PaperUpdate(ctx).design([it], 0)


def test_rod_and_arm_from_config(cfg):
    # guards the fixtures' assumption: the Table 1 rod on the default arm
    assert RodParams.from_config(cfg["rod"]).n_links == 5
    assert ArmParams.from_config(cfg["arm"]).angle_reading == "absolute"
    assert cast_from_config(cfg, "table1").t_end_s == 0.8
