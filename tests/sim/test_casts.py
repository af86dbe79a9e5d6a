"""Tests of flycast_analysis.sim: Gaussian casts and sampled trajectories."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from flycast_analysis.config import load_config
from flycast_analysis.errors import ConfigError, TrajectoryError
from flycast_analysis.sim import (
    TRAJECTORY_CSV_COLUMNS,
    GaussianCast,
    JointTrajectory,
    SampledTrajectory,
    cast_from_config,
    list_casts,
)

CFG = load_config()


def _table1() -> GaussianCast:
    return cast_from_config(CFG, "table1")


def _write_csv(path, t, q, qd, qdd, header=TRAJECTORY_CSV_COLUMNS):
    rows = [",".join(header)]
    for k in range(len(t)):
        vals = [t[k], *q[k], *qd[k], *qdd[k]]
        rows.append(",".join(repr(float(v)) for v in vals))
    path.write_text("\n".join(rows) + "\n")
    return path


class TestGaussianCastFromConfig:
    def test_table1(self):
        c = _table1()
        np.testing.assert_allclose(np.degrees(c.theta_scale), [10, 30, 90], rtol=1e-14)
        np.testing.assert_allclose(c.mu, [0.36, 0.40, 0.48], rtol=1e-14)
        np.testing.assert_allclose(c.sigma, [0.08, 0.08, 0.08], rtol=1e-14)
        assert c.t_end_s == 0.8
        assert c.name == "table1"
        assert isinstance(c, JointTrajectory)

    def test_forward_and_back_share_end_angles(self):
        fwd, back = cast_from_config(CFG, "forward"), cast_from_config(CFG, "back")
        np.testing.assert_allclose(np.degrees(fwd.theta0), [10, 60, 95], rtol=1e-14)
        np.testing.assert_allclose(back.theta0, fwd.theta0 + fwd.theta_scale, rtol=1e-14)
        np.testing.assert_allclose(back.theta_scale, -fwd.theta_scale, rtol=1e-14)

    @pytest.mark.parametrize(
        ("key", "value", "match"),
        [
            (
                "sigma_frac",
                [0.1, -0.1, 0.1],
                r"casts\.table1\.sigma_frac\[1\] must be > 0, got -0\.1",
            ),
            (
                "sigma_frac",
                [0.0, 0.1, 0.1],
                r"casts\.table1\.sigma_frac\[0\] must be > 0, got 0\.0",
            ),
            ("t_end_s", 0.0, r"casts\.table1\.t_end_s must be a number > 0, got 0\.0"),
            ("t_end_s", -1, r"casts\.table1\.t_end_s must be a number > 0, got -1"),
            ("mu_frac", [0.5, 0.5], r"casts\.table1\.mu_frac must be a list of 3 numbers"),
            ("theta0_deg", [0, "x", 0], r"casts\.table1\.theta0_deg must be a list of 3"),
        ],
        ids=["negative-sigma", "zero-sigma", "zero-t_end", "negative-t_end", "short-mu", "text"],
    )
    def test_exceptions(self, key, value, match):
        entry = dict(CFG["casts"]["table1"], **{key: value})
        with pytest.raises(ConfigError, match=match):
            GaussianCast.from_config(entry, key="casts.table1")

    def test_unknown_key(self):
        entry = dict(CFG["casts"]["table1"], sigma_s=[0.1, 0.1, 0.1])
        with pytest.raises(ConfigError, match=r"unknown config key casts\.table1\.sigma_s"):
            GaussianCast.from_config(entry, key="casts.table1")

    def test_constructor_refuses_bad_sigma(self):
        c = _table1()
        with pytest.raises(TrajectoryError, match="sigma must be > 0"):
            GaussianCast(c.theta0, c.theta_scale, c.mu, -c.sigma, c.t_end)


class TestGaussianCastEvaluate:
    def test_eq1_peak_and_start(self):
        c = _table1()
        _, qd, _ = c.evaluate(c.mu)
        peak = c.theta_scale / (math.sqrt(2 * math.pi) * c.sigma)
        np.testing.assert_allclose(np.diag(qd), peak, rtol=1e-14)
        q0, _, _ = c.evaluate([0.0])
        np.testing.assert_allclose(q0[0], c.theta0, atol=1e-15)

    def test_angle_is_integral_of_rate(self):
        c = _table1()
        for t in (0.2, 0.45, 0.8):
            q, _, _ = c.evaluate([t])
            for i in range(3):
                integral, _ = quad(lambda s, i=i: c.evaluate([s])[1][0, i], 0.0, t, epsabs=1e-13)
                assert q[0, i] - c.theta0[i] == pytest.approx(integral, abs=1e-10)

    def test_derivatives_match_finite_differences(self):
        # Central differences with h = 1e-6 s: truncation ~ h^2 |q'''| / 6 <
        # 1e-12 * 2e4 ~ 2e-8; tolerance 1e-6 [rad/s, rad/s^2] relative to peaks
        # of ~8 rad/s and ~80 rad/s^2.
        c = _table1()
        h = 1e-6
        t = np.linspace(0.01, 0.79, 157)
        q_p, qd_p, _ = c.evaluate(t + h)
        q_m, qd_m, _ = c.evaluate(t - h)
        _, qd, qdd = c.evaluate(t)
        np.testing.assert_allclose(qd, (q_p - q_m) / (2 * h), atol=1e-6)
        np.testing.assert_allclose(qdd, (qd_p - qd_m) / (2 * h), atol=1e-5)

    def test_hold_after_t_end(self):
        c = _table1()
        q_end, qd_end, _ = c.evaluate([c.t_end])
        t = np.array([0.8000001, 0.9, 1.5, 100.0])
        q, qd, qdd = c.evaluate(t)
        np.testing.assert_allclose(q, np.repeat(q_end, 4, axis=0), rtol=0, atol=0)
        assert np.all(qd == 0) and np.all(qdd == 0)
        # The stop is a velocity step, below 1e-3 of the peak rate (sigma = 0.1 t_end).
        peak = np.abs(c.theta_scale) / (math.sqrt(2 * math.pi) * c.sigma)
        assert np.all(np.abs(qd_end[0]) < 1e-3 * peak)

    def test_hold_before_start(self):
        c = _table1()
        q, qd, qdd = c.evaluate([-1.0, -1e-9])
        np.testing.assert_allclose(q, np.repeat(c.theta0[None], 2, axis=0), atol=1e-15)
        assert np.all(qd == 0) and np.all(qdd == 0)

    @pytest.mark.parametrize("name", ["table1", "forward", "back"])
    def test_total_rotation_close_to_scale(self, name):
        c = cast_from_config(CFG, name)
        q_end, _, _ = c.evaluate([c.t_end])
        np.testing.assert_allclose(q_end[0] - c.theta0, c.total_rotation(), rtol=1e-13)
        np.testing.assert_allclose(c.total_rotation(), c.theta_scale, rtol=1e-4)

    def test_to_dict(self):
        d = _table1().to_dict()
        assert d["kind"] == "gaussian"
        assert d["sigma_s"] == pytest.approx([0.08] * 3)


class TestSampledTrajectory:
    def test_reproduces_gaussian_at_1khz(self):
        # Quintic Hermite error <= max|q^(6)| h^6 / 46080 ~ 1e-15 rad at h = 1 ms;
        # we ask 1e-9 rad between knots (and the rates/accelerations too).
        c = _table1()
        s = SampledTrajectory.from_gaussian(c, 1e-3)
        t = np.arange(0, 800) * 1e-3 + 0.5e-3  # mid-knot, the worst place
        a, b = c.evaluate(t), s.evaluate(t)
        np.testing.assert_allclose(b[0], a[0], atol=1e-9, rtol=0)
        np.testing.assert_allclose(b[1], a[1], atol=1e-9, rtol=0)
        np.testing.assert_allclose(b[2], a[2], atol=1e-6, rtol=0)

    def test_error_follows_h6(self):
        c = _table1()
        t = np.linspace(0.0, 0.8, 4001)
        errs = []
        for h in (0.02, 0.01):
            s = SampledTrajectory.from_gaussian(c, h)
            errs.append(np.abs(s.evaluate(t)[0] - c.evaluate(t)[0]).max())
        assert errs[0] / errs[1] == pytest.approx(64, rel=0.3)

    def test_exact_for_quintic(self):
        coef = np.array([[0.3, -1.0, 2.0, 0.5, -4.0, 1.5]] * 3).T * np.array([1.0, 0.5, -2.0])

        def poly(t, d):
            p = np.polynomial.polynomial
            return np.stack([p.polyval(t, p.polyder(coef[:, i], d)) for i in range(3)], axis=-1)

        knots = np.array([0.0, 0.3, 1.0])
        s = SampledTrajectory(knots, poly(knots, 0), poly(knots, 1), poly(knots, 2))
        t = np.linspace(0.0, 1.0, 37)
        for d in range(3):
            np.testing.assert_allclose(s.evaluate(t)[d], poly(t, d), atol=1e-12)

    def test_hold_outside(self):
        t = np.array([0.1, 0.2, 0.3])
        q = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [2.0, 3.0, 4.0]])
        qd = np.ones((3, 3))
        s = SampledTrajectory(t, q, qd, np.zeros((3, 3)))
        qq, qqd, qqdd = s.evaluate([0.0, 0.05, 0.35, 5.0])
        np.testing.assert_allclose(qq, [q[0], q[0], q[-1], q[-1]], rtol=0)
        assert np.all(qqd == 0) and np.all(qqdd == 0)
        np.testing.assert_allclose(s.evaluate([0.3])[1], qd[-1:], rtol=0)  # at the last knot
        assert s.t_end_s == 0.3

    @pytest.mark.parametrize(
        ("t", "q", "match"),
        [
            ([0.0, 0.2, 0.1], np.zeros((3, 3)), r"increase strictly: t\[2\] = 0\.1"),
            ([0.0, 0.1, 0.1], np.zeros((3, 3)), r"increase strictly"),
            ([0.0, 0.1, 0.2], np.zeros((3, 2)), r"q must have shape \(3, 3\)"),
            (
                [0.0, 0.1, 0.2],
                np.array([[0, 0, 0], [0, np.nan, 0], [0, 0, 0]]),
                r"q\[1, 1\] is not finite",
            ),
            ([0.0], np.zeros((1, 3)), r"needs >= 2 times"),
        ],
        ids=["decreasing", "repeated", "shape", "nan", "too-short"],
    )
    def test_exceptions(self, t, q, match):
        n = len(t)
        with pytest.raises(TrajectoryError, match=match):
            SampledTrajectory(np.array(t), q, np.zeros((n, 3)), np.zeros((n, 3)))


class TestReadTrajectoryCsv:
    def test_round_trip(self, tmp_path):
        c = _table1()
        s = SampledTrajectory.from_gaussian(c, 0.01)
        p = _write_csv(tmp_path / "traj.csv", s.t, s.q, s.qd, s.qdd)
        r = SampledTrajectory.from_csv(p)
        np.testing.assert_allclose(r.q, s.q, rtol=1e-15)
        np.testing.assert_allclose(r.qdd, s.qdd, rtol=1e-15)
        assert r.source == str(p)
        assert r.to_dict()["n_samples"] == s.t.size

    def test_missing_column(self, tmp_path):
        header = list(TRAJECTORY_CSV_COLUMNS)
        header[8] = "alpha_e"
        p = _write_csv(
            tmp_path / "t.csv",
            [0, 1],
            np.zeros((2, 3)),
            np.zeros((2, 3)),
            np.zeros((2, 3)),
            header=header,
        )
        with pytest.raises(
            TrajectoryError, match=r"t\.csv: line 1: missing column\(s\) alpha_e_rad_s2"
        ):
            SampledTrajectory.from_csv(p)

    def test_bad_cell_names_line_and_column(self, tmp_path):
        p = _write_csv(
            tmp_path / "t.csv", [0, 1, 2], np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3))
        )
        lines = p.read_text().splitlines()
        cells = lines[2].split(",")
        cells[3] = "abc"
        lines[2] = ",".join(cells)
        p.write_text("\n".join(lines) + "\n")
        with pytest.raises(
            TrajectoryError, match=r"t\.csv: row 2 \(line 3\), column theta_w_rad: .*'abc'"
        ):
            SampledTrajectory.from_csv(p)

    def test_not_monotonic_names_file(self, tmp_path):
        p = _write_csv(
            tmp_path / "t.csv", [0, 2, 1], np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3))
        )
        with pytest.raises(TrajectoryError, match=r"t\.csv: .*does not increase"):
            SampledTrajectory.from_csv(p)

    def test_empty(self, tmp_path):
        p = tmp_path / "e.csv"
        p.write_text("")
        with pytest.raises(TrajectoryError, match="empty file"):
            SampledTrajectory.from_csv(p)


class TestCastFromConfig:
    def test_unknown_lists_known(self):
        with pytest.raises(
            ConfigError, match=r"unknown cast 'lift' \(known casts: back, forward, table1\)"
        ):
            cast_from_config(CFG, "lift")


class TestListCasts:
    def test_presets(self):
        assert list_casts(CFG) == ["back", "forward", "table1"]
