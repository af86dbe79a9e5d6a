"""flycast_analysis.filters against the scipy.signal routines they replace (independent code)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal as ss

from flycast_analysis.analysis import (
    butter_lowpass_sos,
    find_peaks_prominence,
    savgol_filter_interp,
    sosfiltfilt,
)


@pytest.mark.parametrize("order", [2, 4, 6])
@pytest.mark.parametrize(("cutoff", "fs"), [(10.0, 120.0), (3.0, 240.0), (50.0, 120.0)])
def test_butter_sections_match_scipy(order, cutoff, fs):
    np.testing.assert_allclose(
        butter_lowpass_sos(order, cutoff, fs),
        ss.butter(order, cutoff, fs=fs, output="sos"),
        rtol=1e-12,
        atol=1e-14,
    )


@pytest.mark.parametrize("order", [1, 3, 4, 5])
def test_sosfiltfilt_matches_scipy(order):
    rng = np.random.default_rng(order)
    x = rng.standard_normal((300, 3)).cumsum(axis=0)
    sos = butter_lowpass_sos(order, 8.0, 120.0)
    want = ss.sosfiltfilt(ss.butter(order, 8.0, fs=120.0, output="sos"), x, axis=0)
    got = sosfiltfilt(sos, x)
    assert np.max(np.abs(got - want)) <= 1e-12 * np.max(np.abs(want))
    np.testing.assert_allclose(sosfiltfilt(sos, x[:, 1]), got[:, 1], rtol=0, atol=1e-15)


def test_lowpass_gain_at_dc_and_cutoff():
    """Butterworth: unity gain at DC, 1/sqrt(2) at the cutoff (analytic)."""
    fs, fc = 120.0, 10.0
    sos = butter_lowpass_sos(4, fc, fs)
    for f, want in ((0.0, 1.0), (fc, 1 / math.sqrt(2))):
        z = np.exp(2j * math.pi * f / fs)
        h = np.prod([(s[0] + s[1] / z + s[2] / z**2) / (1 + s[4] / z + s[5] / z**2) for s in sos])
        assert abs(h) == pytest.approx(want, rel=1e-12)


@pytest.mark.parametrize("window", [3, 5, 11, 31])
@pytest.mark.parametrize("deriv", [0, 1, 2])
def test_savgol_matches_scipy(window, deriv):
    x = np.random.default_rng(window).standard_normal(200).cumsum()
    want = ss.savgol_filter(x, window, 2, deriv=deriv, delta=0.01, mode="interp")
    got = savgol_filter_interp(x, window, 2, deriv=deriv, delta=0.01)
    assert np.max(np.abs(got - want)) <= 1e-12 * np.max(np.abs(want))


def test_savgol_derivative_of_a_parabola_is_exact():
    t = np.arange(50) * 0.01
    d = savgol_filter_interp(3 * t**2 - t, 7, 2, deriv=1, delta=0.01)
    np.testing.assert_allclose(d, 6 * t - 1, atol=1e-10)


def test_find_peaks_matches_scipy_on_random_and_plateau_records():
    rng = np.random.default_rng(7)
    for trial in range(1500):
        n = int(rng.integers(1, 80))
        # integer-valued records have many plateaus and ties
        x = rng.integers(0, 6, n).astype(float) if trial % 2 else rng.standard_normal(n)
        p = float(rng.uniform(0, 3))
        want = ss.find_peaks(x, prominence=p)[0]
        np.testing.assert_array_equal(find_peaks_prominence(x, p), want, err_msg=f"{x} {p}")


def test_find_peaks_prominence_of_a_known_record():
    x = np.array([0.0, 3.0, 1.0, 2.0, 0.5, 4.0, 0.0])
    # prominences: index 1 -> 2.5, index 3 -> 1, index 5 -> 4
    np.testing.assert_array_equal(find_peaks_prominence(x, 1.0), [1, 3, 5])
    np.testing.assert_array_equal(find_peaks_prominence(x, 1.5), [1, 5])
