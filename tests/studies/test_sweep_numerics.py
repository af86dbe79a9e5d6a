"""Known answers for the vectorised numerics of the sweep's hot path.

The vectorised modes model and Jacobian against a per-mode loop and central
finite differences; the MINPACK call of ``nls_modes`` against the
``least_squares(method="lm")`` call it replaced; the point-set diameter
against brute force over all pairs.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import least_squares

from flycast_analysis.analysis import point_set_diameter
from flycast_analysis.analysis._sysid_methods import (
    linear_amplitudes,
    modes_jacobian,
    modes_model,
    nls_modes,
)


def _loop_model(p, t, n_modes):
    out = p[0] + p[1] * t
    for k in range(n_modes):
        a, b, al, w = p[2 + 4 * k : 6 + 4 * k]
        out = out + np.exp(-al * t) * (a * np.cos(w * t) + b * np.sin(w * t))
    return out


def _record(seed: int, n_modes: int):
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.5, 400)
    p = [0.01, 0.002]
    for k in range(n_modes):
        p += [0.3 / (k + 1), 0.1 * rng.standard_normal(), 0.8 + k, 9.0 * (2 * k + 1)]
    p_true = np.asarray(p)
    y = _loop_model(p_true, t, n_modes) + 1e-3 * rng.standard_normal(t.size)
    return t, y, p_true


@pytest.mark.parametrize("n_modes", [1, 2, 3])
def test_model_equals_per_mode_loop(n_modes):
    t, _y, p = _record(n_modes, n_modes)
    np.testing.assert_allclose(
        modes_model(p, t, n_modes), _loop_model(p, t, n_modes), rtol=0, atol=1e-15
    )


@pytest.mark.parametrize("n_modes", [1, 2, 3])
def test_jacobian_matches_central_differences(n_modes):
    t, _y, p = _record(10 + n_modes, n_modes)
    J = modes_jacobian(p, t, n_modes)
    assert J.shape == (t.size, p.size)
    for i in range(p.size):
        h = 1e-6 * max(abs(p[i]), 1.0)
        dp = np.zeros_like(p)
        dp[i] = h
        fd = (_loop_model(p + dp, t, n_modes) - _loop_model(p - dp, t, n_modes)) / (2 * h)
        # central differences: error O(h^2 y''') plus round-off eps*|y|/h ~ 1e-10
        np.testing.assert_allclose(J[:, i], fd, rtol=0, atol=1e-7 * max(1.0, np.abs(fd).max()))


@pytest.mark.parametrize("n_modes", [1, 2])
def test_nls_equals_least_squares_lm(n_modes):
    t, y, p_true = _record(20 + n_modes, n_modes)
    poles = [(p_true[4 + 4 * k] * 1.2, p_true[5 + 4 * k] * 1.02) for k in range(n_modes)]
    p0 = linear_amplitudes(t, y, poles)
    ref = least_squares(
        lambda p: _loop_model(p, t, n_modes) - y,
        p0,
        jac=lambda p: modes_jacobian(p, t, n_modes),
        x_scale=np.maximum(np.abs(p0), 1e-6),
        method="lm",
        xtol=1e-12,
        ftol=1e-12,
        gtol=1e-12,
        max_nfev=2000,
    ).x
    got = nls_modes(t, y, p0, n_modes)
    # the same MINPACK call on the same values: equal up to round-off
    np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-12)
    # and it found the generating parameters (noise 1e-3 on amplitude 0.3)
    np.testing.assert_allclose(got[4::4], p_true[4::4], rtol=0.05)


def _point_sets():
    rng = np.random.default_rng(7)
    u = np.sort(rng.uniform(0, 2 * np.pi, 3000))
    yield "gaussian", rng.standard_normal((2000, 2))
    yield "circle", np.column_stack([np.cos(u), np.sin(u)])  # every point on the hull
    yield "thin ellipse", np.column_stack([3.0 * np.cos(u), 1e-3 * np.sin(u)])
    yield "square grid", np.stack(np.meshgrid(np.arange(40.0), np.arange(40.0)), -1).reshape(-1, 2)
    s = np.linspace(0, 1, 2500)  # a tip-like loop: a damped spiral
    r = np.exp(-2 * s)
    yield "spiral", np.column_stack([r * np.cos(25 * s), 0.3 * r * np.sin(25 * s)])


@pytest.mark.parametrize(("name", "pts"), list(_point_sets()))
def test_diameter_equals_brute_force(name, pts, monkeypatch):
    d, i, j = point_set_diameter(pts)
    # independent: all pairs of all points
    d2 = np.sum((pts[:, None, :] - pts[None, :, :]) ** 2, axis=-1)
    ref = float(np.sqrt(d2.max()))
    assert d == pytest.approx(ref, rel=1e-14), name
    assert i < j and np.hypot(*(pts[i] - pts[j])) == d
    # exactly the pair the all-hull-pairs search returns (ties included: circle, grid)
    from flycast_analysis.analysis import _metrics

    monkeypatch.setattr(_metrics, "_BRUTE_FORCE_HULL", 10**9)
    assert point_set_diameter(pts) == (d, i, j), name


@pytest.mark.parametrize("n_modes", [1, 2, 3])
def test_compiled_kernels_bitwise_equal_numpy(n_modes):
    from flycast_analysis.analysis._sysid_kernels import jacobian_t_kernel, residual_kernel
    from flycast_analysis.analysis._sysid_methods import _mode_terms

    t, y, p = _record(30 + n_modes, n_modes)
    p = p * (1 + 0.1 * np.random.default_rng(n_modes).standard_normal(p.size))
    a, b, e, c, s = _mode_terms(p, t, n_modes)
    r = residual_kernel(p, t, y, a[:, 0], b[:, 0], e, c, s)
    JT = jacobian_t_kernel(p.size, t, a[:, 0], b[:, 0], e, c, s)
    assert np.array_equal(r, modes_model(p, t, n_modes) - y)
    assert np.array_equal(JT, modes_jacobian(p, t, n_modes).T)


def test_nls_same_bits_with_and_without_the_kernels(monkeypatch):
    import sys

    import numba  # noqa: F401 (loaded: nls_modes takes the compiled path)

    t, y, _p = _record(41, 2)
    p0 = linear_amplitudes(t, y, [(1.0, 9.5), (2.5, 26.0)])
    compiled = nls_modes(t, y, p0, 2)
    monkeypatch.delitem(sys.modules, "numba")  # nls_modes now takes the numpy path
    assert np.array_equal(nls_modes(t, y, p0, 2), compiled)


@pytest.mark.parametrize("n", [2, 3, 50, 145, 512])
def test_all_pairs_diameter_equals_the_hull_search(n, monkeypatch):
    """A small set is searched over all pairs (no scipy.spatial): the same pair as the hull's."""
    from flycast_analysis.analysis import _metrics

    rng = np.random.default_rng(n)
    s = np.linspace(0, 1, n)  # a tip-like window: a damped swing plus marker noise
    pts = np.column_stack([np.exp(-2 * s) * np.cos(25 * s), 0.3 * np.sin(25 * s)])
    pts += 1e-4 * rng.standard_normal(pts.shape)
    small = point_set_diameter(pts)
    d2 = np.sum((pts[:, None] - pts[None]) ** 2, axis=-1)
    assert small[0] == pytest.approx(float(np.sqrt(d2.max())), rel=1e-15)
    assert d2[small[1], small[2]] == d2.max() and small[1] < small[2]
    monkeypatch.setattr(_metrics, "_BRUTE_FORCE_POINTS", 1)
    assert point_set_diameter(pts) == small
