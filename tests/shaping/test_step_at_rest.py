"""Every shaped robot trajectory ends at rest: kkt_step on its own, no simulator.

The model parameters below are those the simulator identifies on the Table 1
cast in iterations 1 and 2 (``flycast shape --simulate`` sidecar): they give a
second correction interval T = 0.513 s shorter than the first, 0.570 s, the
case that left iterations 3-5 ending with the wrist turning.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from flycast_analysis.config import load_config
from flycast_analysis.io import (
    REST_ACCELERATION_DEG_S2,
    REST_VELOCITY_DEG_S,
    JointLimits,
    check_trajectory,
    round_as_written,
)
from flycast_analysis.shaping import ShapingSettings, kkt_step
from flycast_analysis.sim import cast_from_config

T_S = 0.5893780542  # RSP [s]
MODEL_1 = dict(omega_n_rad_s=11.13985, zeta=0.14787, delta0=-0.0858, delta_dot0=-10.45)
MODEL_2 = dict(omega_n_rad_s=12.37950, zeta=0.15130, delta0=0.0679, delta_dot0=-10.87)


@pytest.fixture(scope="module")
def cfg():
    return load_config()


@pytest.fixture(scope="module")
def limits(cfg):
    return JointLimits.from_config(cfg["limits"])


def _settings(cfg, **over):
    """The robot's settings with the paper's design, unless overridden.

    (The case of a file that once ended with the wrist turning.)
    """
    sec = {**cfg["shaping"], "robot_design": "paper", **over}
    return ShapingSettings.from_config(sec, terminal_key="robot_terminal", grid_dt_s=1e-3)


def _assert_at_rest(tr, limits):
    """The written (%.9g) last row is at rest and the whole file passes the checks."""
    t, q, qd, qdd = (round_as_written(a) for a in (tr.t, tr.q, tr.qd, tr.qdd))
    assert np.all(np.rad2deg(np.abs(qd[-1])) < REST_VELOCITY_DEG_S)
    assert np.all(np.rad2deg(np.abs(qdd[-1])) < REST_ACCELERATION_DEG_S2)
    assert check_trajectory(t, q, qd, qdd, limits, 1000.0) == []


class TestKktStepEndsAtRest:
    @pytest.mark.parametrize("terminal", ["velocity", "velocity+acceleration"])
    def test_shorter_interval_than_previous(self, cfg, limits, terminal):
        settings = _settings(cfg, robot_terminal=terminal)
        cast = cast_from_config(cfg, "table1")
        first = kkt_step(cast, t_s=T_S, settings=settings, **MODEL_1)
        second = kkt_step(first.trajectory, t_s=T_S, settings=settings, **MODEL_2)
        assert second.T_s < first.T_s - 0.05  # 0.513 s after 0.570 s
        # The file runs on to the first step's end, past t_s + T of the second ...
        assert second.trajectory.t[-1] == first.trajectory.t[-1]
        end2 = T_S + second.T_s
        assert second.trajectory.t[-1] > end2 + 0.05
        # ... where the nominal (the first shaped trajectory) still turns fast: a
        # wrist row aimed at t_s + T would leave the file ending at minus this rate.
        _, qd_nom, _ = first.trajectory.evaluate([end2])
        assert abs(np.rad2deg(qd_nom[0, 2])) > 10.0
        tr = second.trajectory
        assert abs(tr.qd[-1, 2]) < 1e-9  # [rad/s]: the row targets the last sample
        assert tr.qdd[-1, 2] == first.trajectory.qdd[-1, 2]  # the nominal's: u_corr(T) = 0
        _assert_at_rest(tr, limits)

    def test_shorter_interval_robust_design(self, cfg, limits):
        """The robust design (3 periods, extra rows) ends at rest the same way."""
        settings = _settings(cfg, robot_design="robust")
        cast = cast_from_config(cfg, "table1")
        first = kkt_step(cast, t_s=T_S, settings=settings, **MODEL_1)
        second = kkt_step(first.trajectory, t_s=T_S, settings=settings, **MODEL_2)
        assert second.T_s < first.T_s
        tr = second.trajectory
        t, q, qd, qdd = (round_as_written(a) for a in (tr.t, tr.q, tr.qd, tr.qdd))
        assert np.all(np.rad2deg(np.abs(qd[-1])) < REST_VELOCITY_DEG_S)
        assert np.all(np.rad2deg(np.abs(qdd[-1])) < REST_ACCELERATION_DEG_S2)
        # the made-up models' corrections exceed the placeholder angle limits: check the rest
        wide = replace(
            limits,
            angle_min_rad=np.full(3, -10.0),
            angle_max_rad=np.full(3, 10.0),
        )
        assert check_trajectory(t, q, qd, qdd, wide, 1000.0) == []

    def test_longer_interval_than_previous(self, cfg, limits):
        """The other order: the new interval extends the file; it ends at t_s + T, at rest."""
        settings = _settings(cfg)
        cast = cast_from_config(cfg, "table1")
        first = kkt_step(cast, t_s=T_S, settings=settings, **MODEL_2)
        second = kkt_step(first.trajectory, t_s=T_S, settings=settings, **MODEL_1)
        assert second.trajectory.t[-1] > first.trajectory.t[-1]
        _assert_at_rest(second.trajectory, limits)

    def test_fixed_end_stops_on_the_cast_end(self, cfg, limits):
        """fixed_end: t_s + T is the Gaussian cast's end, where its tails still move a little.

        The wrist row cancels the Gaussian's own rate there (0.15 deg/s); the
        last accelerations are its tails (7.5 deg/s^2 at the wrist), inside
        the at-rest bound. The short interval needs a jerk above the default
        placeholder, so the check here uses a 1e7 deg/s^3 jerk limit.
        """
        settings = _settings(cfg, interval_reading="fixed_end")
        cast = cast_from_config(cfg, "table1")
        step = kkt_step(cast, t_s=T_S, settings=settings, **MODEL_1)
        tr = step.trajectory
        assert tr.t[-1] == pytest.approx(cast.t_end_s, abs=1e-12)
        _, qd_c, _ = cast.evaluate([cast.t_end_s])
        assert np.rad2deg(abs(qd_c[0, 2])) > 0.1  # the tail the row must cancel
        assert abs(tr.qd[-1, 2]) < 1e-9
        wide = replace(limits, jerk_max_rad_s3=np.full(3, np.deg2rad(1e7)))
        _assert_at_rest(tr, wide)

    def test_paper_terminal_ends_moving(self, cfg, limits):
        """The studies' reading leaves the wrist at beta dv: refused as a robot file."""
        settings = _settings(cfg, robot_terminal="paper")
        step = kkt_step(cast_from_config(cfg, "table1"), t_s=T_S, settings=settings, **MODEL_1)
        tr = step.trajectory
        problems = check_trajectory(tr.t, tr.q, tr.qd, tr.qdd, limits, 1000.0)
        assert any("wrist velocity" in p and "at the last row, not at rest" in p for p in problems)
