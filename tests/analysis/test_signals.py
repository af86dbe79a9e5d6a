"""Tests of the measurement steps a Motive take and a simulated cast share (analysis._signals)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pandas as pd
import pytest

from flycast_analysis.analysis import RodSignals, identify_after
from flycast_analysis.errors import DataQualityWarning, IdentificationError

FS = 120.0
F_D, ZETA, L2 = 1.8, 0.05, 2.5


def _signals(duration_s: float = 3.0) -> RodSignals:
    """A rod whose lag deflection rings at F_D, ZETA from t = 0.5 s (exact, no noise)."""
    t = np.arange(round(duration_s * FS)) / FS
    wd = 2 * math.pi * F_D
    wn = wd / math.sqrt(1 - ZETA**2)
    r = np.clip(t - 0.5, 0.0, None)
    lag = 0.3 * np.exp(-ZETA * wn * r) * np.cos(wd * r + 0.4)
    z = np.zeros_like(t)
    return RodSignals(t, z, z, lag, np.full_like(t, L2), z, z)


def _quiet(fn, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataQualityWarning)
        return fn(*args, **kwargs)


class TestRodSignals:
    def test_from_track(self):
        track = pd.DataFrame(
            {k: np.arange(4.0) + i for i, k in enumerate(
                ("t", "handle_angle", "chord_angle", "lag_deflection_m", "chord_length_m",
                 "tip_x", "tip_y"))}
        )  # fmt: skip
        s = RodSignals.from_track(track)
        np.testing.assert_array_equal(s.t, [0, 1, 2, 3])
        np.testing.assert_array_equal(s.tip_y, [6, 7, 8, 9])

    def test_exceptions(self):
        with pytest.raises(KeyError, match="lag_deflection_m"):
            RodSignals.from_track(
                pd.DataFrame({"t": [0.0], "handle_angle": [0.0], "chord_angle": [0.0]})
            )


class TestIdentifyAfter:
    def test_known_answer(self):
        fit = _quiet(identify_after, _signals(), 0.5, 1.5, "nls")
        assert fit.f_d_hz == pytest.approx(F_D, rel=1e-3)
        assert fit.zeta == pytest.approx(ZETA, abs=1e-3)
        assert fit.L2_m == L2

    @pytest.mark.parametrize(
        ("step", "n"), [(1, 121), (2, 61), (3, 41)], ids=["all", "half", "third"]
    )
    def test_record_bounds_inclusive(self, step, n):
        # [0.5, 1.5] s at 120 Hz holds samples 60 ... 180 (1.5 s itself is in, within round-off)
        fit = _quiet(identify_after, _signals(), 0.5, 1.5, "nls", step)
        assert fit.n_samples == n

    def test_empty(self):
        with pytest.raises(IdentificationError):
            identify_after(_signals(), 0.5, 0.4, "nls")
