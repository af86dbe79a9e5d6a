"""Tests of flycast_analysis.analysis: diameter vs brute force, windows, deflection stats."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flycast_analysis.analysis import (
    WINDOW_S,
    decay_rate,
    deflection_stats,
    point_set_diameter,
    residual_peak_to_peak,
)
from flycast_analysis.errors import DataQualityWarning, TrackError


def brute_diameter(p):
    d = np.sqrt(((p[:, None, :] - p[None, :, :]) ** 2).sum(-1))
    return float(d.max())


class TestPointSetDiameter:
    @pytest.mark.parametrize("n", [3, 4, 10, 100, 500])
    @pytest.mark.parametrize("seed", range(5))
    def test_vs_brute_force(self, n, seed):
        p = np.random.default_rng(seed).normal(size=(n, 2)) * [1.0, 0.3]
        d, i, j = point_set_diameter(p)
        assert d == pytest.approx(brute_diameter(p), rel=1e-12)
        assert math.hypot(*(p[i] - p[j])) == pytest.approx(d, rel=1e-12)

    @pytest.mark.parametrize(
        "p",
        [
            np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [0.5, 0.5]]),  # collinear
            np.array([[1.0, 2.0], [1.0, 2.0], [1.0, 2.0]]),  # one point, repeated
            np.array([[0.0, 0.0], [3.0, 4.0]]),  # two points
            np.array([[0.0, 0.0], [0.0, 1e-15], [2.0, 0.0]]),  # nearly collinear
        ],
        ids=["collinear", "repeated", "two", "near-collinear"],
    )
    def test_degenerate(self, p):
        d, _i, _j = point_set_diameter(p)
        assert d == pytest.approx(brute_diameter(p), abs=1e-12)

    def test_single_point(self):
        assert point_set_diameter([[1.0, 2.0]]) == (0.0, 0, 0)

    def test_empty(self):
        with pytest.raises(TrackError, match="empty"):
            point_set_diameter(np.zeros((0, 2)))

    def test_exceptions(self):
        with pytest.raises(TrackError, match="shape"):
            point_set_diameter(np.zeros((4, 3)))

    @pytest.mark.parametrize("bad", [np.nan, np.inf])
    def test_non_finite_refused(self, bad):
        p = np.random.default_rng(0).normal(size=(10, 2))
        p[4, 1] = bad
        with pytest.raises(TrackError, match="finite"):
            point_set_diameter(p)

    def test_huge_coordinates_no_overflow(self):
        # regression (fuzz): squared distances of 1e200 m points overflowed to inf
        p = np.random.default_rng(1).normal(size=(50, 2))
        _d0, i0, j0 = point_set_diameter(p)
        d, i, j = point_set_diameter(p * 1e200)
        assert d == pytest.approx(brute_diameter(p) * 1e200, rel=1e-12)
        assert (i, j) == (i0, j0)


class TestResidualPeakToPeak:
    def test_circle(self):
        t = np.arange(240) / 120
        x, y = 0.4 * np.cos(2 * math.pi * t), 1.0 + 0.4 * np.sin(2 * math.pi * t)
        r = residual_peak_to_peak(x, y, t, 0.2, 1.2)
        assert r.value_m == pytest.approx(0.8, rel=1e-3)
        assert r.t_start_s == 0.2 and r.t_end_s == pytest.approx(1.4)
        assert math.dist(r.point_a, r.point_b) == pytest.approx(r.value_m)
        assert not r.clipped

    def test_window_selects(self):
        # a large excursion outside the window does not count
        t = np.arange(240) / 120
        x = np.where(t < 0.5, 5.0 * t, 0.1 * np.sin(2 * math.pi * 2 * t))
        r = residual_peak_to_peak(x, np.zeros(t.size), t, 0.5, 1.0)
        assert r.value_m == pytest.approx(0.2, rel=1e-3)
        assert 0.5 <= t[r.i_a] <= 1.5 and 0.5 <= t[r.i_b] <= 1.5

    def test_default_window(self):
        assert WINDOW_S == 1.2

    def test_warnings(self):
        t = np.arange(240) / 120
        x, y = np.sin(3 * t), np.cos(3 * t)
        x[50] = np.nan
        with pytest.warns(DataQualityWarning, match="NaN"):
            r = residual_peak_to_peak(x, y, t, 0.0, 1.0)
        assert r.n_nan == 1
        with pytest.warns(DataQualityWarning, match="clipped"):
            r = residual_peak_to_peak(np.sin(3 * t), y, t, 1.5, 1.2)
        assert r.clipped

    def test_empty(self):
        t = np.arange(10.0)
        with pytest.raises(TrackError, match="no finite tip sample"):
            residual_peak_to_peak(np.full(10, np.nan), np.zeros(10), t, 0.0, 5.0)

    def test_exceptions(self):
        with pytest.raises(TrackError, match="window_s"):
            residual_peak_to_peak(np.zeros(3), np.zeros(3), np.arange(3.0), 0.0, 0.0)
        with pytest.raises(TrackError, match="differ"):
            residual_peak_to_peak(np.zeros(3), np.zeros(2), np.arange(3.0), 0.0, 1.0)


class TestDeflectionStats:
    def test_sinusoid(self):
        t = np.arange(600) / 120
        d = 0.02 + 0.3 * np.sin(2 * math.pi * 2 * t)
        s = deflection_stats(d, t, 0.0, 2.0)
        assert s.range_m == pytest.approx(0.6, rel=1e-3)
        assert s.rms_m == pytest.approx(0.3 / math.sqrt(2), rel=1e-2)
        assert s.decay_rate_1_s == pytest.approx(0.0, abs=1e-3)

    def test_decay_rate(self):
        t = np.arange(240) / 120
        y = 0.3 * np.exp(-0.9 * t) * np.cos(2 * math.pi * 1.8 * t)
        rate, n = decay_rate(t, y)
        assert rate == pytest.approx(0.9, rel=0.03)
        assert n >= 5

    def test_too_few_swings(self):
        t = np.arange(60) / 120
        rate, _ = decay_rate(t, np.sin(2 * math.pi * t))
        assert math.isnan(rate)
        assert (
            deflection_stats(np.sin(2 * math.pi * t), t, 0.0, 1.0).to_dict()["decay_rate_1_s"]
            is None
        )

    def test_empty(self):
        with pytest.raises(TrackError, match="no finite deflection"):
            deflection_stats(np.full(5, np.nan), np.arange(5.0), 0.0, 10.0)
