"""Tests of flycast_analysis.shaping (section 4): known answers on an exact second-order plant."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad, solve_ivp

from flycast_analysis.analysis import SecondOrderModel
from flycast_analysis.config import load_config
from flycast_analysis.errors import ConfigError, ShapingError
from flycast_analysis.shaping import (
    Correction,
    ShapingDesign,
    apply_correction,
    basis_integrals,
    bernstein_basis,
    design_correction,
    design_grid,
    difference_matrix,
    interval_T,
    kernels,
    propagate_piecewise_linear,
    residual_state,
    solve_kkt,
    state_matrices,
    trapezoid_weights,
)

# The reference case of the report: T = 0.25 s, f_n = 1.5 Hz, m = 8.
MODEL = SecondOrderModel(omega_n_rad_s=2 * math.pi * 1.5, zeta=0.05, gamma_in=1.3)
T_REF = 0.25
X0 = np.array([0.1, -0.5])  # [rad, rad/s]
W_END = 0.3  # nominal wrist rate at t_s + T [rad/s]
TERMINALS = ("paper", "velocity", "velocity+acceleration")


def _u_nom(t):
    """A smooth nominal wrist acceleration [rad/s^2]."""
    return 50.0 * np.sin(3.0 * t / T_REF) + 20.0


def _design(terminal="paper", quadrature="trapezoid", **kw):
    return ShapingDesign(m=8, terminal=terminal, quadrature=quadrature, **kw)


def _correct(terminal="paper", quadrature="trapezoid", dt=1e-3, T=T_REF, **kw):
    t = design_grid(T, dt)
    c = design_correction(
        MODEL, X0, t, _u_nom(t), _design(terminal, quadrature, **kw), wrist_rate_at_end=W_END
    )
    return t, c


def _plant_terminal_state(t, u_nom, c):
    """x(T) of the exact plant driven by the piecewise-linear u_nom plus the polynomial u_corr.

    By superposition: the exact response to the nominal (augmented expm) plus
    a tight solve_ivp of the smooth polynomial correction from rest.
    """
    A, B = state_matrices(MODEL)
    x_nom = propagate_piecewise_linear(A, B, X0, t, u_nom)
    sol = solve_ivp(
        lambda tt, x: A @ x + B * c.u_at(tt), (0.0, c.T_s), [0.0, 0.0],
        method="DOP853", rtol=1e-13, atol=1e-15,
    )  # fmt: skip
    return x_nom + sol.y[:, -1]


def _matrices(t, c, design):
    """Q, C, d rebuilt independently from the public pieces (trapezoid quadrature)."""
    T, N, m = t[-1], t.size, design.m
    Phi = bernstein_basis(np.arange(N) / (N - 1), m)
    lam0, lam1, lam2 = design.lambdas
    D1, D2 = difference_matrix(N, 1) @ Phi, difference_matrix(N, 2) @ Phi
    Q = lam0 * Phi.T @ Phi + lam1 * D1.T @ D1 + lam2 * D2.T @ D2
    g, h = kernels(MODEL, t, T)
    w = trapezoid_weights(t)
    rows = [w * g @ Phi, w * h @ Phi]
    d = [-c.x_b[0], -c.x_b[1]]
    if design.terminal != "paper":
        rows.append(T * basis_integrals(m))
        d.append(-W_END / design.beta)
    if design.terminal == "velocity+acceleration":
        e = np.zeros(m + 1)
        e[m] = -1.0 / T
        rows.append(e)
        d.append(0.0)
    return Q, np.vstack(rows), np.array(d)


class TestSecondOrderModel:
    def test_frequencies(self):
        m = SecondOrderModel(10.0, 0.6, 2.0)
        assert m.omega_d_rad_s == pytest.approx(8.0)
        assert m.alpha_1_s == pytest.approx(6.0)
        assert m.to_dict() == {"omega_n_rad_s": 10.0, "zeta": 0.6, "gamma_in": 2.0}

    @pytest.mark.parametrize(
        ("args", "match"),
        [((0.0, 0.1, 1.0), "omega_n"), ((1.0, 1.0, 1.0), "zeta"), ((1.0, -0.1, 1.0), "zeta"),
         ((1.0, 0.1, 0.0), "gamma_in"), ((float("nan"), 0.1, 1.0), "omega_n")],
        ids=["omega0", "critical", "negzeta", "gamma0", "nan"],
    )  # fmt: skip
    def test_exceptions(self, args, match):
        with pytest.raises(ShapingError, match=match):
            SecondOrderModel(*args)


class TestStateMatrices:
    def test_poles(self):
        A, B = state_matrices(MODEL)
        poles = np.sort_complex(np.linalg.eigvals(A))
        wd, a = MODEL.omega_d_rad_s, MODEL.alpha_1_s
        np.testing.assert_allclose(poles, [-a - 1j * wd, -a + 1j * wd], rtol=1e-12)
        np.testing.assert_array_equal(B, [0.0, 1.3])


class TestKernels:
    def test_equals_matrix_exponential(self):
        A, B = state_matrices(MODEL)
        tau = np.linspace(0.0, T_REF, 7)
        g, h = kernels(MODEL, tau, T_REF)
        ref = np.array([scipy.linalg.expm(A * (T_REF - x)) @ B for x in tau])
        np.testing.assert_allclose(g, ref[:, 0], rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(h, ref[:, 1], rtol=1e-12, atol=1e-15)

    def test_end_values(self):
        g, h = kernels(MODEL, [T_REF], T_REF)
        assert g[0] == 0.0 and h[0] == pytest.approx(MODEL.gamma_in)

    def test_empty(self):
        g, h = kernels(MODEL, [], 1.0)
        assert g.shape == h.shape == (0,)


class TestBernsteinBasis:
    def test_ends_vanish_and_sum(self):
        s = np.linspace(0.0, 1.0, 11)
        P = bernstein_basis(s, 8)
        assert P.shape == (11, 9)
        np.testing.assert_array_equal(P[[0, -1]], 0.0)
        # Bernstein polynomials are a partition of unity: sum phi_i = s (1 - s).
        np.testing.assert_allclose(P.sum(axis=1), s * (1 - s), atol=1e-15)

    def test_known_value(self):
        # phi_1 of m = 2 at s = 0.5: 0.25 * C(2,1) 0.5 * 0.5 = 0.125
        assert bernstein_basis([0.5], 2)[0, 1] == pytest.approx(0.125)

    def test_empty(self):
        assert bernstein_basis([], 3).shape == (0, 4)

    def test_exceptions(self):
        with pytest.raises(ShapingError, match="integer >= 0"):
            bernstein_basis([0.5], -1)


class TestBasisIntegrals:
    def test_against_quadrature(self):
        ref = [quad(lambda s, i=i: bernstein_basis([s], 6)[0, i], 0, 1)[0] for i in range(7)]
        np.testing.assert_allclose(basis_integrals(6), ref, rtol=1e-12)


class TestDifferenceMatrix:
    def test_known_answers(self):
        k = np.arange(6.0)
        np.testing.assert_array_equal(difference_matrix(6, 1) @ k, np.ones(5))
        np.testing.assert_array_equal(difference_matrix(6, 2) @ k**2, 2 * np.ones(4))
        assert difference_matrix(6, 2).shape == (4, 6)

    @pytest.mark.parametrize(("n", "order"), [(2, 2), (5, 3)], ids=["short", "order3"])
    def test_exceptions(self, n, order):
        with pytest.raises(ShapingError, match="order"):
            difference_matrix(n, order)


class TestResidualState:
    def test_free_response(self):
        t = design_grid(0.4, 1e-3)
        xb = residual_state(MODEL, X0, t, np.zeros_like(t), quadrature="exact")
        A, _ = state_matrices(MODEL)
        np.testing.assert_allclose(xb, scipy.linalg.expm(A * 0.4) @ X0, rtol=1e-12)

    def test_exact_matches_ode_for_linear_input(self):
        # A linear input is its own piecewise-linear interpolant: "exact" is exact.
        t = design_grid(0.3, 1e-2)
        u = 5.0 + 40.0 * t
        A, B = state_matrices(MODEL)
        sol = solve_ivp(lambda tt, x: A @ x + B * (5.0 + 40.0 * tt), (0, 0.3), X0,
                        method="DOP853", rtol=1e-13, atol=1e-15)  # fmt: skip
        xb = residual_state(MODEL, X0, t, u, quadrature="exact")
        np.testing.assert_allclose(xb, sol.y[:, -1], rtol=1e-10)

    def test_trapezoid_converges_to_exact_second_order(self):
        errs = []
        for dt in (2e-3, 1e-3):
            t = design_grid(T_REF, dt)
            u = _u_nom(t)
            ex = residual_state(MODEL, X0, t, u, quadrature="exact")
            errs.append(np.abs(residual_state(MODEL, X0, t, u) - ex).max())
        assert errs[1] < 1e-4 * np.abs(ex).max()
        assert errs[0] / errs[1] == pytest.approx(4.0, rel=0.05)  # O(h^2)

    def test_exceptions(self):
        t = design_grid(T_REF, 1e-3)
        with pytest.raises(ShapingError, match="non-finite"):
            residual_state(MODEL, X0, t, np.full_like(t, np.nan))
        with pytest.raises(ShapingError, match="x0"):
            residual_state(MODEL, [1.0], t, _u_nom(t))
        with pytest.raises(ShapingError, match="quadrature"):
            residual_state(MODEL, X0, t, _u_nom(t), quadrature="simpson")  # type: ignore[arg-type]


class TestDesignCorrection:
    @pytest.mark.parametrize("terminal", TERMINALS)
    def test_exact_plant_reaches_zero(self, terminal):
        t, c = _correct(terminal, "exact")
        x_T = _plant_terminal_state(t, _u_nom(t), c)
        assert np.abs(x_T).max() < 1e-9 * np.abs(c.x_b).max()
        assert np.abs(c.x_T_pred).max() < 1e-12 * np.abs(c.x_b).max()

    @settings(max_examples=12, deadline=None)
    @given(
        f_n=st.floats(0.5, 5.0),
        zeta=st.floats(0.0, 0.9),
        periods=st.floats(0.15, 2.0),
        x0=st.tuples(st.floats(-1, 1), st.floats(-10, 10)),
        terminal=st.sampled_from(TERMINALS),
    )
    def test_exact_plant_reaches_zero_property(self, f_n, zeta, periods, x0, terminal):
        model = SecondOrderModel(2 * math.pi * f_n, zeta, 1.0)
        T = periods / f_n
        t = design_grid(T, T / 200)
        u = 30.0 * np.cos(2.0 * t / T)
        c = design_correction(model, x0, t, u, _design(terminal, "exact"), wrist_rate_at_end=0.5)
        A, B = state_matrices(model)
        x_nom = propagate_piecewise_linear(A, B, np.array(x0), t, u)
        sol = solve_ivp(
            lambda tt, x: A @ x + B * c.u_at(tt), (0.0, T), [0.0, 0.0],
            method="DOP853", rtol=1e-13, atol=1e-14,
        )  # fmt: skip
        assert np.abs(x_nom + sol.y[:, -1]).max() < 1e-9 * np.abs(c.x_b).max() + 1e-14

    def test_trapezoid_on_fine_grid_reaches_zero(self):
        # The paper's quadrature is O(h^2) (8.4e-5 relative at h = 1 ms, this
        # case): at h = 2.5 us the true plant is at rest to 1e-9.
        rel = []
        for dt in (1e-3, 5e-4, 2.5e-6):
            t, c = _correct("paper", "trapezoid", dt=dt)
            x_T = _plant_terminal_state(t, _u_nom(t), c)
            rel.append(np.abs(x_T).max() / np.abs(c.x_b).max())
        assert rel[0] / rel[1] == pytest.approx(4.0, rel=0.05)
        assert rel[2] < 1e-9

    @pytest.mark.parametrize("terminal", TERMINALS)
    def test_vanishes_at_both_ends(self, terminal):
        _, c = _correct(terminal)
        assert c.u_corr[0] == 0.0 and c.u_corr[-1] == 0.0
        assert c.u_at(0.0) == 0.0 and abs(c.u_at(c.T_s)) < 1e-12
        assert np.abs(c.u_corr).max() > 1.0

    @pytest.mark.parametrize("terminal", TERMINALS)
    def test_kkt_conditions(self, terminal):
        t, c = _correct(terminal, beta=0.8)
        Q, C, d = _matrices(t, c, _design(terminal, beta=0.8))
        stat = 2 * Q @ c.coeffs + C.T @ c.multipliers
        assert np.abs(stat).max() < 1e-10 * np.abs(2 * Q @ c.coeffs).max()
        # Each row to round-off relative to its own terms (the slope row has d = 0).
        scale = np.maximum(np.abs(d), np.linalg.norm(C, axis=1) * np.linalg.norm(c.coeffs))
        assert np.all(np.abs(C @ c.coeffs - d) < 1e-10 * scale)
        assert c.cost == pytest.approx(c.coeffs @ Q @ c.coeffs, rel=1e-12)
        assert c.constraint_residual < 1e-12
        assert c.rows == ("delta", "delta_rate", "wrist_rate", "u_corr_slope_T")[: C.shape[0]]

    @pytest.mark.parametrize("terminal", TERMINALS)
    def test_is_the_minimum(self, terminal):
        t, c = _correct(terminal)
        Q, C, _ = _matrices(t, c, _design(terminal))
        Z = scipy.linalg.null_space(C)
        rng = np.random.default_rng(0)
        for _ in range(20):
            size = rng.choice([1e-3, 1.0]) * np.abs(c.coeffs).max()
            z = Z @ rng.standard_normal(Z.shape[1]) * size
            assert (c.coeffs + z) @ Q @ (c.coeffs + z) > c.cost
        # An independent null-space solution gives the same coefficients.
        a_p = np.linalg.lstsq(C, C @ c.coeffs, rcond=None)[0]
        z = np.linalg.solve(Z.T @ Q @ Z, -Z.T @ Q @ a_p)
        np.testing.assert_allclose(
            a_p + Z @ z, c.coeffs, rtol=1e-6, atol=1e-9 * np.abs(c.coeffs).max()
        )

    @pytest.mark.parametrize("beta", [1.0, 0.7])
    def test_terminal_velocity_stops_the_wrist(self, beta):
        t, c = _correct("velocity", "exact", beta=beta)
        # Applied correction beta u_corr cancels the nominal's residual wrist rate exactly.
        assert beta * c.delta_rate_rad_s == pytest.approx(-W_END, rel=1e-12)
        # ... while the model's terminal state is (1 - beta) x_b, as in the paper's eq. 26.
        x_T = _plant_terminal_state(t, _u_nom(t), c)  # beta = 1
        x_beta = (x_T - c.x_b) * beta + c.x_b
        np.testing.assert_allclose(x_beta, (1 - beta) * c.x_b, atol=1e-9 * np.abs(c.x_b).max())

    def test_velocity_acceleration_slope(self):
        _, c = _correct("velocity+acceleration")
        assert abs(c.polynomial(1)(c.T_s)) < 1e-9 * np.abs(c.polynomial(1)(c.t_rel)).max()
        assert c.coeffs[-1] == pytest.approx(0.0, abs=1e-12 * np.abs(c.coeffs).max())

    def test_lambda_1_alone_is_positive_definite(self):
        _, c = _correct(lambdas=(0.0, 1e-4, 0.0))
        assert np.isfinite(c.cost) and c.constraint_residual < 1e-12

    def test_to_dict_is_json(self):
        _, c = _correct("velocity")
        d = json.loads(json.dumps(c.to_dict()))
        assert d["rows"] == ["delta", "delta_rate", "wrist_rate"] and d["m"] == 8
        assert isinstance(c, Correction)

    @pytest.mark.parametrize(
        ("kw", "match"),
        [({"T": 0.05}, "shorter than 0.1 natural periods"),
         ({"T": 0.25, "dt": 0.05}, "needs at least 11"),
         ({"lambdas": (0.0, 0.0, 0.0)}, "lambda_0 > 0"),
         ({"terminal": "velocity", "beta": 0.0}, "beta != 0")],
        ids=["T_short", "grid_coarse", "lambdas_zero", "beta_zero"],
    )  # fmt: skip
    def test_exceptions(self, kw, match):
        with pytest.raises(ShapingError, match=match):
            _correct(**kw)

    def test_exceptions_degree(self):
        t = design_grid(T_REF, 1e-3)
        for m, terminal in ((0, "paper"), (1, "velocity"), (2, "velocity+acceleration")):
            with pytest.raises(ShapingError, match=r"KKT system is singular; set shaping\.m"):
                design_correction(MODEL, X0, t, _u_nom(t), ShapingDesign(m=m, terminal=terminal),
                                  wrist_rate_at_end=0.0)  # fmt: skip
        with pytest.raises(ShapingError, match=r"ill-conditioned.*condition number"):
            design_correction(MODEL, X0, t, _u_nom(t), ShapingDesign(m=30))

    def test_exceptions_inputs(self):
        t = design_grid(T_REF, 1e-3)
        with pytest.raises(ShapingError, match="wrist_rate_at_end"):
            design_correction(MODEL, X0, t, _u_nom(t), _design("velocity"))
        with pytest.raises(ShapingError, match="uniform"):
            design_correction(MODEL, X0, t**1.1, _u_nom(t), _design())
        with pytest.raises(ShapingError, match="u_nom has non-finite"):
            design_correction(MODEL, X0, t, np.where(t > 0.1, np.nan, 0.0), _design())
        with pytest.raises(ShapingError, match="start at 0"):
            design_correction(MODEL, X0, t + 0.1, _u_nom(t), _design())


class TestSolveKkt:
    def test_singular_constraints(self):
        with pytest.raises(ShapingError, match="constraint row is identically zero"):
            solve_kkt(np.eye(3), np.zeros((2, 3)), np.ones(2))

    def test_non_finite(self):
        with pytest.raises(ShapingError, match="non-finite"):
            solve_kkt(np.eye(3) * np.nan, np.ones((1, 3)), np.ones(1))

    def test_known_answer(self):
        # min a.a s.t. sum(a) = 3 -> a = (1, 1, 1), nu = -2
        a, nu, cond = solve_kkt(np.eye(3), np.ones((1, 3)), np.array([3.0]))
        np.testing.assert_allclose(a, 1.0)
        np.testing.assert_allclose(nu, -2.0)
        assert 1.0 <= cond < 10.0


class TestApplyCorrection:
    def _setup(self, terminal="velocity", t_s=0.4234, beta=0.9):
        t = np.arange(0.0, 1.2 + 5e-4, 1e-3)
        q, qd, qdd = np.sin(3 * t), 3 * np.cos(3 * t), -9 * np.sin(3 * t)
        _, c = _correct(terminal, beta=beta)
        return t, (q, qd, qdd), c, apply_correction(t, q, qd, qdd, t_s, c, beta)

    def test_untouched_before_t_s(self):
        t, nom, _, new = self._setup()
        before = t < 0.4234
        for a, b in zip(nom, new, strict=True):
            assert np.array_equal(a[before], b[before])  # bit-identical

    def test_continuity_and_consistency(self):
        t, _, c, (q, qd, qdd) = self._setup()
        # The correction's own contribution is C^1 (indeed C^2) at t_s and t_s + T:
        # it is ~tau^3 at t_s and its jumps over one step match the derivative.
        for k in (np.searchsorted(t, 0.4234), np.searchsorted(t, 0.4234 + c.T_s)):
            dq = q[k] - q[k - 1]
            assert abs(dq - 0.5e-3 * (qd[k] + qd[k - 1])) < 1e-3**2 * np.abs(qdd).max()
            assert abs(qd[k] - qd[k - 1]) < 1e-3 * 1.01 * np.abs(qdd).max()
        # qd is the derivative of q and qdd of qd everywhere: the trapezoid rule
        # error over one step is h^3/12 max|third derivative|.
        h, tau = 1e-3, np.linspace(0, c.T_s, 2001)
        jerk = 0.9 * np.abs(c.polynomial(1)(tau)).max() + 27.0
        snap = 0.9 * np.abs(c.polynomial(2)(tau)).max() + 81.0
        assert np.all(np.abs(np.diff(q) - h * (qd[1:] + qd[:-1]) / 2) <= h**3 / 12 * jerk * 1.01)
        # qdd is only C^0 at t_s and t_s + T (u_corr' jumps there): h^2 |jump| / 4.
        bound = np.full(t.size - 1, h**3 / 12 * snap)
        for k in (np.searchsorted(t, 0.4234), np.searchsorted(t, 0.4234 + c.T_s)):
            bound[k - 1] = h**2 / 4 * jerk
        assert np.all(np.abs(np.diff(qd) - h * (qdd[1:] + qdd[:-1]) / 2) <= bound * 1.01)

    def test_offsets_after_T(self):
        t, (q0, qd0, qdd0), c, (q, qd, qdd) = self._setup(beta=0.9)
        tau = t - 0.4234
        after = tau > c.T_s
        dv, dp = c.delta_rate_rad_s, c.delta_angle_rad
        np.testing.assert_allclose(qd[after] - qd0[after], 0.9 * dv, rtol=1e-12)
        np.testing.assert_allclose(
            q[after] - q0[after], 0.9 * (dp + dv * (tau[after] - c.T_s)), rtol=1e-10
        )
        np.testing.assert_array_equal(qdd[after], qdd0[after])
        # terminal="velocity": beta dv = -W_END (the design's nominal rate at the end)
        assert 0.9 * dv == pytest.approx(-W_END)

    def test_exceptions(self):
        t = np.arange(0.0, 0.5, 1e-3)
        _, c = _correct()
        z = np.zeros_like(t)
        with pytest.raises(ShapingError, match="not inside the trajectory"):
            apply_correction(t, z, z, z, 0.4, c, 1.0)
        with pytest.raises(ShapingError, match="one length"):
            apply_correction(t, z[:-1], z, z, 0.1, c, 1.0)


class TestIntervalT:
    def test_fixed_end(self):
        assert interval_T("fixed_end", t_s=0.55, t_end_s=0.8) == pytest.approx(0.25)

    def test_period_multiple(self):
        wd = 2 * math.pi * 2.0
        T = interval_T("period_multiple", t_s=0.5, omega_d_rad_s=wd, multiple=1.5)
        assert T == pytest.approx(0.75)

    @pytest.mark.parametrize(
        ("kw", "match"),
        [({"reading": "fixed_end", "t_s": 0.9, "t_end_s": 0.8}, "'fixed_end' gives T = -0.1 s"),
         ({"reading": "fixed_end", "t_s": 0.79, "t_end_s": 0.8, "omega_d_rad_s": 9.0}, "too short"),
         ({"reading": "fixed_end", "t_s": 0.5}, "needs t_end_s"),
         ({"reading": "period_multiple", "t_s": 0.5, "omega_d_rad_s": 9.0}, "multiple > 0"),
         ({"reading": "period_multiple", "t_s": 0.5, "omega_d_rad_s": 9.0, "multiple": 0.01},
          "'period_multiple'.*too short"),
         ({"reading": "middle", "t_s": 0.5}, "fixed_end' or 'period_multiple")],
        ids=["negative", "short", "missing_end", "missing_multiple", "short_multiple", "bad"],
    )  # fmt: skip
    def test_exceptions(self, kw, match):
        with pytest.raises(ShapingError, match=match):
            interval_T(**kw)


class TestDesignGrid:
    def test_ends_on_T(self):
        t = design_grid(0.2346, 1e-3)
        assert t[0] == 0.0 and t[-1] == 0.2346 and t.size == 236


class TestShapingDesign:
    def test_from_default_config(self):
        cfg = load_config()["shaping"]
        d = ShapingDesign.from_config(cfg)
        assert d.lambdas == (1e-3, 1e-4, 1e-6) and d.m == 8 and d.terminal == "paper"
        assert ShapingDesign.from_config(cfg, terminal_key="robot_terminal").terminal == "velocity"

    def test_exceptions(self):
        cfg = dict(load_config()["shaping"], terminal="stop")
        with pytest.raises(ConfigError, match=r"shaping\.terminal must be one of"):
            ShapingDesign.from_config(cfg)
        with pytest.raises(ShapingError, match="lambdas"):
            ShapingDesign(lambdas=(1.0, -1.0, 0.0))
