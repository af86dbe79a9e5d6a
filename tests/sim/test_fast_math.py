"""Tests of the batch kernel's branch-free exp and normal CDF against numpy's and scipy's."""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest
from scipy.special import ndtr

from flycast_analysis.sim._lane_math import exp as _exp
from flycast_analysis.sim._lane_math import ndtr as _ndtr

#: Largest measured distance from np.exp [ulp] (over [-745, 709], subnormals included).
EXP_ULP = 1
#: Largest measured distance from scipy.special.ndtr [ulp] (over [-40, 40]): the
#: same cephes arithmetic, so the differences come from exp.
NDTR_ULP = 4


@numba.njit(error_model="numpy")
def _exp_array(x):  # type: ignore[no-untyped-def]
    out = np.empty_like(x)
    for i in range(x.size):
        out[i] = _exp(x[i])
    return out


@numba.njit(error_model="numpy")
def _ndtr_array(a):  # type: ignore[no-untyped-def]
    out = np.empty_like(a)
    for i in range(a.size):
        out[i] = _ndtr(a[i])
    return out


def _ulp(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance in units in the last place of values of one sign (subnormals count too)."""
    assert np.all(np.signbit(a) == np.signbit(b))
    return np.abs(a.view(np.int64) - b.view(np.int64))


def test_exp_within_an_ulp_of_numpy() -> None:
    # the kernel's arguments, -z²/2 and -x², over the range a cast reaches
    x = np.linspace(-40.0, 0.0, 1_000_001)
    got = _exp_array(x)
    assert _ulp(got, np.exp(x)).max() <= EXP_ULP
    assert np.mean(got == np.exp(x)) > 0.85
    # the whole finite range, into the subnormals
    wide = np.linspace(-745.0, 709.7, 1_000_001)
    assert _ulp(_exp_array(wide), np.exp(wide)).max() <= EXP_ULP


def test_exp_agrees_with_libm_pointwise() -> None:
    x = np.random.default_rng(0).uniform(-50.0, 50.0, 20_000)
    libm = np.array([math.exp(v) for v in x])
    assert _ulp(_exp_array(x), libm).max() <= EXP_ULP


def test_exp_overflows_and_underflows_as_numpy() -> None:
    x = np.array([709.78, 709.79, 1e3, np.inf, -745.13, -745.14, -1e3, -np.inf, 0.0, 1e-300])
    with np.errstate(over="ignore"):
        want = np.exp(x)
    got = _exp_array(x)
    np.testing.assert_array_equal(got, want)
    assert np.isnan(_exp_array(np.array([np.nan]))[0])


def test_ndtr_within_a_few_ulp_of_scipy() -> None:
    a = np.linspace(-40.0, 40.0, 1_000_001)
    got = _ndtr_array(a)
    want = ndtr(a)
    assert _ulp(got, want).max() <= NDTR_ULP
    assert np.mean(got == want) > 0.9
    # absolute: one ulp of 1 at most near 1, far less in the lower tail
    assert np.abs(got - want).max() <= 2.0**-53
    lower = a < -1.0
    assert np.abs(got[lower] - want[lower]).max() <= 1e-16


def test_ndtr_random_arguments() -> None:
    # off the grid, around the switches between the rational forms (|x| = 1, 8)
    rng = np.random.default_rng(1)
    a = np.concatenate([rng.uniform(-40.0, 40.0, 100_000), rng.normal(0.0, 2.0, 100_000)])
    a = np.concatenate([a, np.sqrt(2.0) * np.array([-8.0, -1.0, 1.0, 8.0])])
    assert _ulp(_ndtr_array(a), ndtr(a)).max() <= NDTR_ULP


@pytest.mark.parametrize(
    "a", [-np.inf, -38.5, -37.6, -37.5, -1e-300, 0.0, 1e-300, 9.0, 40.0, np.inf]
)
def test_ndtr_limits_as_scipy(a: float) -> None:
    # below ~-37.52 cephes' erfc underflows to 0; subnormal results just above
    got = _ndtr_array(np.array([a]))[0]
    want = ndtr(a)
    assert got == want or _ulp(np.array([got]), np.array([want]))[0] <= NDTR_ULP


def test_ndtr_nan() -> None:
    assert np.isnan(_ndtr_array(np.array([np.nan]))[0])
