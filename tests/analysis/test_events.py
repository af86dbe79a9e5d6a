"""Tests of flycast_analysis.analysis: RSP and arm stop on analytic signals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flycast_analysis.analysis import (
    ARM_STOP_SMOOTH_S,
    ARM_STOP_THRESHOLD_RAD_S,
    angular_speed,
    detect_arm_stop,
    detect_rod_straight,
    wrap_angle,
)
from flycast_analysis.errors import EventNotFound

FS = 120.0
HANDLE_M = 0.328  # J0-J1, Table 1
NOISE_M = 1e-4


def bend_signal(t, *, t_max=0.4, f=1.5, alpha=1.0, amp=0.6):
    """amp e^{-alpha (t - t_max)} cos(2 pi f (t - t_max)).

    max |bend| at t_max (for t >= t_max - 0.05); first zero crossing after it at
    t_max + 1 / (4 f).
    """
    tau = t - t_max
    return amp * np.exp(-alpha * tau) * np.cos(2 * math.pi * f * tau)


class TestWrapAngle:
    def test_range(self):
        a = np.array([-3 * math.pi, -math.pi, 0.0, math.pi, 3 * math.pi + 0.1])
        w = wrap_angle(a)
        assert np.all(w > -math.pi) and np.all(w <= math.pi)
        np.testing.assert_allclose(w, [math.pi, math.pi, 0.0, math.pi, -math.pi + 0.1], atol=1e-12)


class TestDetectRodStraight:
    @pytest.mark.parametrize("phase", [0.0, 0.23, 0.5, 0.77], ids=lambda p: f"phase{p}")
    def test_subframe_accuracy(self, phase):
        # the grid starts at a fraction of a frame, so the crossing is between samples
        t = (np.arange(240) + phase) / FS + 0.35
        handle = 1.2 + 0.8 * (t - t[0])  # a handle turning counter-clockwise ...
        chord = handle - bend_signal(t)  # ... with the rod lagging behind it
        ev = detect_rod_straight(t, handle, chord)
        t0 = 0.4 + 1 / (4 * 1.5)
        assert ev.t_s == pytest.approx(t0, abs=1e-4)  # << one frame (8.3 ms)
        assert abs(t[ev.index] - t0) <= 0.5 / FS + 1e-9  # the nearest sample
        assert ev.max_bend_rad == pytest.approx(-0.6, rel=0.01)
        assert ev.slope_rad_s > 0
        assert ev.confidence > 0.99

    def test_loading_bend_not_counterflex(self):
        # The rod lags a counter-clockwise handle by 0.3 rad, straightens at
        # t = 0.5 s, then counter-flexes to +0.9 rad (a hard stop). The RSP is
        # the straightening after the *loading* bend, not a crossing after the
        # larger counter-flex.
        t = np.arange(240) / FS
        handle = 2.0 * np.clip(t, 0.0, 0.6)
        bend = np.where(
            t < 0.5, -0.3 * np.sin(math.pi * t / 0.5), 0.9 * np.sin(math.pi * (t - 0.5) / 0.4)
        )
        bend = np.where(t > 0.9, -0.2 * np.sin(math.pi * (t - 0.9) / 0.4), bend)
        ev = detect_rod_straight(t, handle, handle + bend)
        assert ev.t_s == pytest.approx(0.5, abs=1e-3)
        assert ev.max_bend_rad == pytest.approx(-0.3, rel=0.01)
        assert ev.confidence > 0.99

    def test_noise_within_a_millisecond(self):
        rng = np.random.default_rng(1)
        t = np.arange(240) / FS + 0.35
        handle = np.full(t.size, 1.0) + math.sqrt(2) * NOISE_M / HANDLE_M * rng.standard_normal(
            t.size
        )
        chord = handle + bend_signal(t) + 1e-4 * rng.standard_normal(t.size)
        ev = detect_rod_straight(t, handle, chord)
        assert ev.t_s == pytest.approx(0.4 + 1 / 6, abs=1e-3)
        assert 0.5 < ev.confidence <= 1.0

    def test_confidence_drops_with_noise(self):
        rng = np.random.default_rng(2)
        t = np.arange(240) / FS + 0.35
        chord = bend_signal(t) + 0.05 * rng.standard_normal(t.size)
        ev = detect_rod_straight(t, np.zeros(t.size), chord)
        assert ev.confidence < 0.5

    def test_angles_across_pi(self):
        t = np.arange(240) / FS + 0.35
        handle = math.pi - 0.05 + 0.0 * t
        chord = wrap_angle(handle + bend_signal(t))  # jumps across +-pi
        ev = detect_rod_straight(t, handle, chord)
        assert ev.t_s == pytest.approx(0.4 + 1 / 6, abs=1e-4)

    def test_negative_bend(self):
        t = np.arange(240) / FS + 0.35
        ev = detect_rod_straight(t, np.zeros(t.size), -bend_signal(t))
        assert ev.max_bend_rad < 0
        assert ev.t_s == pytest.approx(0.4 + 1 / 6, abs=1e-4)

    def test_nan_samples_skipped(self):
        t = np.arange(240) / FS + 0.35
        chord = bend_signal(t)
        chord[10:14] = np.nan
        ev = detect_rod_straight(t, np.zeros(t.size), chord)
        assert ev.t_s == pytest.approx(0.4 + 1 / 6, abs=1e-4)

    def test_empty(self):
        with pytest.raises(EventNotFound, match="too short"):
            detect_rod_straight([], [], [])

    @pytest.mark.parametrize(
        ("chord", "match"),
        [
            (lambda t: 0.5 * np.exp(-((t - 0.5) ** 2) / 0.01) + 0.1, "never straightens"),
            (lambda t: 0.01 * np.sin(2 * math.pi * t), "no cast"),
        ],
        ids=["never-straightens", "no-cast"],
    )
    def test_exceptions(self, chord, match):
        t = np.arange(240) / FS
        with pytest.raises(EventNotFound, match=match):
            detect_rod_straight(t, np.zeros(t.size), chord(t))

    def test_length_mismatch(self):
        with pytest.raises(EventNotFound, match="lengths differ"):
            detect_rod_straight(np.arange(10.0), np.zeros(10), np.zeros(9))


def handle_from_noisy_markers(theta, rng):
    """Handle angle seen through two markers 0.328 m apart with 0.1 mm noise per axis."""
    n = theta.size
    p0 = NOISE_M * rng.standard_normal((n, 2))
    p1 = HANDLE_M * np.column_stack([np.cos(theta), np.sin(theta)]) + NOISE_M * rng.standard_normal(
        (n, 2)
    )
    d = p1 - p0
    return np.unwrap(np.arctan2(d[:, 1], d[:, 0]))


class TestDetectRodStraightExtremeInput:
    """Regressions found by tests/analysis/test_pipeline_fuzz.py."""

    def test_huge_time_scale(self):
        # a take whose Export Frame Rate reads 1e-300 Hz has t ~ 1e300 s: the cubic
        # refinement overflowed and np.polyfit raised LinAlgError
        t = np.arange(240) / FS
        handle = 1.2 + 0.8 * t
        chord = handle - bend_signal(t)
        with np.errstate(over="ignore"):  # numpy's own overflow notes are allowed
            ev = detect_rod_straight(t * 1e300, handle, chord)
        assert ev.t_s / 1e300 == pytest.approx(0.4 + 1 / 6, abs=1 / FS)
        assert math.isfinite(ev.slope_rad_s * 1e300)

    def test_infinite_time_refused(self):
        t = np.arange(240) / FS
        t[-1] = math.inf
        chord = 0.8 * t - bend_signal(np.arange(240) / FS)
        with pytest.raises(EventNotFound, match="finite"):
            detect_rod_straight(t, 0.8 * t, chord)


class TestAngularSpeed:
    def test_noise_sd_as_documented(self):
        # docstring numbers: 4.3e-4 rad angle noise -> 3.8e-3 rad/s after the 0.1 s SG derivative
        rng = np.random.default_rng(0)
        t = np.arange(12000) / FS
        ang = handle_from_noisy_markers(np.full(t.size, 0.7), rng)
        assert np.std(ang) == pytest.approx(math.sqrt(2) * NOISE_M / HANDLE_M, rel=0.05)
        w = angular_speed(t, ang, smooth_s=ARM_STOP_SMOOTH_S)
        assert np.std(w) == pytest.approx(3.8e-3, rel=0.1)
        assert ARM_STOP_THRESHOLD_RAD_S >= 10 * np.std(w)

    def test_ramp(self):
        t = np.arange(200) / FS
        np.testing.assert_allclose(angular_speed(t, 0.3 * t, smooth_s=0.1), 0.3, rtol=1e-9)


class TestDetectArmStop:
    def test_static_noise_never_trips(self):
        # pure 0.1 mm noise on static markers over 10 s, 20 seeds
        t = np.arange(1200) / FS
        for seed in range(20):
            ang = handle_from_noisy_markers(np.full(t.size, 1.1), np.random.default_rng(seed))
            w = angular_speed(t, ang, smooth_s=ARM_STOP_SMOOTH_S)
            assert np.max(np.abs(w)) < ARM_STOP_THRESHOLD_RAD_S
            ev = detect_arm_stop(t, ang, after_t_s=0.0)
            assert ev.method == "threshold"
            assert ev.t_s == t[0]

    def test_decelerating_handle(self):
        # handle turns at 3 rad/s with a smooth stop ending at 1.0 s
        t = np.arange(360) / FS
        s = np.clip((t - 0.6) / 0.4, 0, 1)
        rate = 3.0 * np.where(t < 0.6, 1.0, 1 - (3 * s**2 - 2 * s**3))
        theta = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) / FS)])
        ang = handle_from_noisy_markers(theta, np.random.default_rng(3))
        ev = detect_arm_stop(t, ang, after_t_s=0.5)
        assert ev.method == "threshold"
        assert 0.9 < ev.t_s < 1.06
        assert t[ev.index] == ev.t_s

    def test_after_t_s(self):
        t = np.arange(360) / FS
        ev = detect_arm_stop(t, np.zeros(t.size), after_t_s=1.234)
        assert ev.t_s == t[np.searchsorted(t, 1.234)]

    def test_hold(self):
        # stops at 1 s, turns again from 2 s: with hold_s = 0.5 the stop is found
        t = np.arange(360) / FS
        rate = np.where((t > 1.0) & (t < 2.0), 0.0, 1.0)
        theta = np.cumsum(rate) / FS
        ev = detect_arm_stop(t, theta, after_t_s=0.0, hold_s=0.5)
        assert ev.method == "threshold"
        assert 1.0 < ev.t_s < 1.1
        with pytest.raises(EventNotFound, match="never stops"):
            detect_arm_stop(t, theta, after_t_s=0.0)

    def test_fallback(self):
        t = np.arange(360) / FS
        ev = detect_arm_stop(t, 0.5 * t, after_t_s=0.2, fallback_t_s=0.7)
        assert ev.method == "fallback"
        assert ev.t_s == 0.7

    def test_exceptions(self):
        t = np.arange(360) / FS
        with pytest.raises(EventNotFound, match="never stops"):
            detect_arm_stop(t, 0.5 * t, after_t_s=0.2)
        with pytest.raises(EventNotFound, match="threshold"):
            detect_arm_stop(t, 0.5 * t, after_t_s=0.2, threshold_rad_s=0.0)
        with pytest.raises(EventNotFound, match="too short"):
            detect_arm_stop([], [], after_t_s=0.0)
