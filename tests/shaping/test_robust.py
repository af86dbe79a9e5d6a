"""The robust KKT rows, the free-decay identification of shaped casts, the classic input shapers."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from flycast_analysis import shaping
from flycast_analysis.analysis import SecondOrderModel, fit_second_order
from flycast_analysis.errors import IdentificationError
from flycast_analysis.shaping import (
    SHAPERS,
    convolve_cast,
    residual_ratio,
    sensitivity_kernels,
    shaper,
    transition_sensitivity,
)

MODEL = SecondOrderModel(11.3, 0.011, 0.7)


# ------------------------------------------------------------ sensitivity rows
@pytest.mark.parametrize("zeta", [0.0, 0.011, 0.3])
def test_sensitivity_kernels_match_finite_differences(zeta: float) -> None:
    m = SecondOrderModel(11.3, zeta, 0.7)
    T = 1.1
    tau = np.linspace(0, T, 201)
    h = 1e-4 * m.omega_n_rad_s

    def k(w: float) -> tuple[np.ndarray, np.ndarray]:
        return shaping.kernels(SecondOrderModel(w, zeta, 0.7), tau, T)

    (dg, dh), (d2g, d2h) = sensitivity_kernels(m, T - tau, order=2)
    gp, hp = k(m.omega_n_rad_s + h)
    gm, hm = k(m.omega_n_rad_s - h)
    g0, h0 = k(m.omega_n_rad_s)
    np.testing.assert_allclose(dg, (gp - gm) / (2 * h), atol=2e-6 * np.max(np.abs(dg)))
    np.testing.assert_allclose(dh, (hp - hm) / (2 * h), atol=2e-6 * np.max(np.abs(dh)))
    np.testing.assert_allclose(d2g, (gp - 2 * g0 + gm) / h**2, atol=1e-4 * np.max(np.abs(d2g)))
    np.testing.assert_allclose(d2h, (hp - 2 * h0 + hm) / h**2, atol=1e-4 * np.max(np.abs(d2h)))


def test_transition_sensitivity_matches_expm() -> None:
    T, h = 0.83, 1e-4

    def phi(w: float) -> np.ndarray:
        A, _ = shaping.state_matrices(SecondOrderModel(w, 0.05, 1.0))
        return scipy.linalg.expm(A * T)

    w = MODEL.omega_n_rad_s
    d1, d2 = transition_sensitivity(SecondOrderModel(w, 0.05, 1.0), T, order=2)
    np.testing.assert_allclose(d1, (phi(w + h) - phi(w - h)) / (2 * h), rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(
        d2, (phi(w + h) - 2 * phi(w) + phi(w - h)) / h**2, rtol=1e-3, atol=1e-5
    )


def _terminal(model: SecondOrderModel, x0: np.ndarray, t: np.ndarray, u: np.ndarray):
    return shaping.residual_state(model, x0, t, u, quadrature="exact")


def test_robust_design_zeroes_state_and_its_frequency_derivative() -> None:
    """On an exact second-order plant: x(T) = 0 at omega_n; |x(T)| grows ~ e^2 (not ~ e) off it."""
    x0 = np.array([0.0, -12.0])
    T = 2 * 2 * math.pi / MODEL.omega_d_rad_s
    t = shaping.design_grid(T, 1e-3)
    u_nom = np.zeros_like(t)
    res = {}
    for design in ("paper", "robust"):
        d = shaping.ShapingDesign(
            m=10, lambdas=(1e-3, 1e-4, 1e-6), terminal="velocity", quadrature="exact", design=design
        )
        c = shaping.design_correction(MODEL, x0, t, u_nom, d, wrist_rate_at_end=0.0)
        u = u_nom + c.polynomial()(t)
        res[design] = [
            float(
                np.linalg.norm(
                    _terminal(
                        SecondOrderModel(MODEL.omega_n_rad_s * (1 + e), MODEL.zeta, MODEL.gamma_in),
                        x0,
                        t,
                        u,
                    )
                    * [1, 1 / MODEL.omega_n_rad_s]
                )
            )
            for e in (0.0, 0.05, 0.1, -0.1)
        ]
        assert abs(c.delta_rate_rad_s) < 1e-9  # zero net wrist-rate change
    free = np.linalg.norm(_terminal(MODEL, x0, t, u_nom) * [1, 1 / MODEL.omega_n_rad_s])
    # O(h^2) of sampling the polynomial on the 1 ms grid for the check, not of the design
    assert res["robust"][0] < 1e-4 * free
    # second order in the error: doubling e quadruples the residual (within 25 %)
    assert 3.0 < res["robust"][2] / res["robust"][1] < 5.0
    # and at +-10 % the robust residual is well below the paper design's
    assert res["robust"][2] < 0.5 * res["paper"][2]
    assert res["robust"][3] < 0.5 * res["paper"][3]


# ------------------------------------------------------------- input shapers
@pytest.mark.parametrize("name", sorted(SHAPERS))
@pytest.mark.parametrize("zeta", [0.0, 0.011, 0.1])
def test_shapers_sum_to_one_and_cancel_at_design(name: str, zeta: float) -> None:
    A, t = shaper(name, 1.8, zeta)
    assert A.sum() == pytest.approx(1.0, abs=1e-12)
    assert t[0] == 0.0 and np.all(np.diff(t) > 0)
    v = residual_ratio(A, t, 1.8, zeta)
    if name == "ei":
        assert v == pytest.approx(0.05, abs=0.01)  # EI: V at the design frequency
    else:
        assert v < 1e-12


def test_zvd_flatter_than_zv() -> None:
    for e in (-0.1, 0.1):
        vz = residual_ratio(*shaper("zv", 1.8, 0.011), 1.8 * (1 + e), 0.011)
        vd = residual_ratio(*shaper("zvd", 1.8, 0.011), 1.8 * (1 + e), 0.011)
        assert vd < 0.25 * vz


def test_zv_cancels_a_second_order_plant_in_time_domain() -> None:
    """A step convolved with ZV leaves no residual oscillation of the design mode."""
    from scipy.signal import lsim

    wn, z = 2 * math.pi * 1.8, 0.011
    A, ti = shaper("zv", 1.8, z)
    t = np.arange(0, 4, 1e-4)
    u = sum(a * (t >= tt) for a, tt in zip(A, ti, strict=True))
    _, y, _ = lsim(([wn**2], [1, 2 * z * wn, wn**2]), u, t)
    late = y[t > 1.0]
    assert np.max(np.abs(late - 1.0)) < 1e-3


def test_convolve_cast_keeps_end_angles_and_lengthens() -> None:
    from flycast_analysis.config import load_config
    from flycast_analysis.sim import cast_from_config

    cast = cast_from_config(load_config(None), "table1")
    A, ti = shaper("zvd", 1.8, 0.011)
    sh = convolve_cast(cast, A, ti, 1e-3)
    assert sh.t_end_s == pytest.approx(cast.t_end_s + ti[-1], abs=1e-3)
    q_end = cast.evaluate(np.array([cast.t_end_s]))[0][0]
    np.testing.assert_allclose(sh.q[-1], q_end, atol=1e-9)


# ------------------------------------------------------ free-decay identification
def test_free_decay_fit_of_noisy_damped_sinusoid() -> None:
    rng = np.random.default_rng(0)
    f, z, L2 = 1.78, 0.0115, 2.5
    wn = 2 * math.pi * f / math.sqrt(1 - z * z)
    t = np.arange(0, 1.25, 1 / 120)
    # the bend angle rings as the damped sinusoids; the tip deflection is L2 sin(bend)
    d = 0.12 + 0.64 * np.exp(-z * wn * t) * np.cos(2 * math.pi * f * t + 0.4)
    d += 0.08 * np.exp(-0.033 * 40 * t) * np.sin(2 * math.pi * 6.3 * t)  # a second mode
    y = L2 * np.sin(d) + rng.normal(0, 1e-3, t.size)
    fit = fit_second_order(t, y, L2, method="free")
    assert fit.method == "free"
    assert fit.f_d_hz == pytest.approx(f, rel=1e-3)
    assert fit.zeta == pytest.approx(z, abs=1e-3)
    # the reported error covers the actual one
    assert abs(fit.zeta - z) <= 3 * fit.stderr["zeta"] + 1e-4
    assert fit.drift_m_s == 0.0


def test_free_decay_reports_the_first_mode_when_the_second_is_larger() -> None:
    t = np.arange(0, 1.25, 1 / 120)
    d = 0.12 * np.exp(-0.12 * t) * np.cos(11.2 * t) + 0.4 * np.exp(-1.3 * t) * np.sin(39.0 * t)
    fit = fit_second_order(t, 2.5 * np.sin(d), 2.5, method="free")
    assert fit.omega_d_rad_s == pytest.approx(11.2, rel=2e-3)


def test_free_decay_refuses_a_growing_record() -> None:
    t = np.arange(0, 1.25, 1 / 120)
    y = np.exp(0.5 * t) * np.cos(11.2 * t)
    with pytest.raises(IdentificationError, match="grows"):
        fit_second_order(t, y, 2.5, method="free")


# ------------------------------------------------------------------- ILC pieces
def test_kappa_is_the_real_least_squares_gain() -> None:
    from flycast_analysis.iteration._ilc import secant_gain

    assert secant_gain(complex(1.5, -3.0), complex(1.0, -2.0), 1.0) == pytest.approx(1.5)
    # a pure phase error has no real gain component: the old estimate is kept
    assert secant_gain(complex(0.0, 1.0), complex(1.0, 0.0), 0.7) == 0.7
    assert secant_gain(complex(-2.0, 0.0), complex(1.0, 0.0), 1.0) == pytest.approx(-2.0)


def test_x0_sensitivity_matches_finite_difference_of_the_model() -> None:
    from flycast_analysis.shaping import x0_sensitivity

    ts = 0.59
    t = np.linspace(0, ts, 591)
    u = 60 * np.exp(-((t - 0.45) ** 2) / (2 * 0.06**2)) - 30 * np.exp(-((t - 0.55) ** 2) / 0.002)

    def x_model(w: float) -> np.ndarray:
        m = SecondOrderModel(w, 0.011, 1.0)
        g, h = shaping.kernels(m, t, ts)
        wt = shaping.trapezoid_weights(t)
        return np.array([wt @ (g * u), wt @ (h * u)])

    w0, dw = 11.1, 1e-4
    fd = (x_model(w0 + dw) - x_model(w0 - dw)) / (2 * dw)
    got = x0_sensitivity(SecondOrderModel(w0, 0.011, 0.7), t, u, x_model(w0))
    np.testing.assert_allclose(got, fd, rtol=1e-5)


@pytest.fixture(scope="module")
def robust_iterations():
    import dataclasses
    import warnings as _w

    from flycast_analysis.config import load_config
    from flycast_analysis.errors import DataQualityWarning
    from flycast_analysis.studies import study_settings

    cfg = load_config(None)
    st = study_settings(cfg, sysid_method="free", x0_source="measured", design="robust")
    # the ILC update (the twin's, the default, has tests/iteration/test_twin.py)
    st = dataclasses.replace(st, duration_s=4.0, robust_iteration="ilc")
    with _w.catch_warnings():
        _w.simplefilter("ignore", DataQualityWarning)
        return st.run(3, on_failure="stop")


def test_robust_iteration_is_never_worse_and_keeps_the_cast_before_the_rsp(
    robust_iterations,
) -> None:
    recs = robust_iterations.records
    p = [r.measurement.p2p_stop.value_m for r in recs]
    best = p[0]
    for r, v in zip(recs[1:], p[1:], strict=True):
        # an iteration more than loop.worse_by_points (1 point of iteration 0) above the
        # best is refused, and the loop steps back from the best instead of keeping it
        assert (r.status == "refused") == (v > best + 0.01 * p[0])
        if r.status != "refused":
            best = min(best, v)
    assert best < 0.25 * p[0]
    # the tip before the RSP is the nominal's (<= 1 mm)
    t_s = recs[0].measurement.rsp.t_s
    k = int(np.searchsorted(recs[0].sim.t, t_s))
    for r in recs[1:]:
        d = np.hypot(
            r.sim.tip_x[:k] - recs[0].sim.tip_x[:k], r.sim.tip_y[:k] - recs[0].sim.tip_y[:k]
        )
        assert float(np.max(d)) <= 1e-3
    # the rod's damping is re-identified on the shaped casts (within 0.03)
    for r in recs[1:]:
        assert r.measurement.fit is not None and r.measurement.fit.zeta <= 0.03


# ------------------------------------------------------------- config and study
@pytest.mark.parametrize(
    ("key", "value", "match"),
    [
        ("design", "bogus", "shaping.design"),
        ("robot_design", "bogus", "shaping.robot_design"),
        ("robust_order", 3, "shaping.robust_order"),
        ("robust_x0", "bogus", "shaping.robust_x0"),
        ("robust_period_multiple", -1.0, "shaping.robust_period_multiple"),
    ],
)
def test_robust_config_keys_are_checked(key: str, value: object, match: str) -> None:
    from flycast_analysis.config import load_config
    from flycast_analysis.errors import ConfigError
    from flycast_analysis.shaping import ShapingSettings

    sec = {**load_config(None)["shaping"], key: value}
    tk = "robot_terminal" if key == "robot_design" else "terminal"
    with pytest.raises(ConfigError, match=match):
        ShapingSettings.from_config(sec, terminal_key=tk)


def test_defaults_robot_robust_studies_paper() -> None:
    from flycast_analysis.config import load_config
    from flycast_analysis.shaping import ShapingSettings

    sec = load_config(None)["shaping"]
    assert ShapingSettings.from_config(sec).design.design == "paper"
    assert ShapingSettings.from_config(sec, terminal_key="robot_terminal").design.design == "robust"


@pytest.mark.parametrize("error", [-0.2, 0.1])
def test_stiffness_scale_moves_the_first_mode_by_the_error(error: float) -> None:
    import dataclasses

    from flycast_analysis.config import load_config
    from flycast_analysis.iteration import stiffness_scale_for
    from flycast_analysis.sim import RodParams, linear_modes

    rod = RodParams.from_config(load_config(None)["rod"])
    s = stiffness_scale_for(rod, error, math.pi / 2)
    f0 = linear_modes(rod, math.pi / 2)[0].f_n_hz
    f1 = linear_modes(dataclasses.replace(rod, stiffness=rod.stiffness * s), math.pi / 2)[0].f_n_hz
    assert f1 / f0 == pytest.approx(1 + error, rel=1e-6)


@pytest.mark.slow
def test_robustness_cli_writes_its_json(tmp_path) -> None:
    import json

    from flycast_analysis.cli import main

    out = tmp_path / "rob.json"
    assert main(["study", "robustness", "-o", str(out), "--n", "1"]) == 0
    d = json.loads(out.read_text())
    assert d["omega_error_pct"] == [-20.0, -10.0, -5.0, 0.0, 5.0, 10.0, 20.0]
    assert set(d["methods"]) == {"paper_1", "paper_n", "robust_1", "robust_n", "zv", "zvd", "ei"}
    for m in d["methods"].values():
        assert len(m["peak_to_peak_m"]) == 7 and len(m["reduction"]) == 7
    for c in d["cast_cost"].values():
        for k in ("tip_speed_at_rsp_m_s", "rsp_time_s", "added_duration_s",
                  "peak_wrist_rate_rad_s", "peak_wrist_acc_rad_s2"):  # fmt: skip
            assert k in c
    assert (tmp_path / "rob_sensitivity.png").exists()
    # ZVD at the design point: the classic result, > 90 % on the nominal rod
    assert d["methods"]["zvd"]["reduction"][3] > 0.9
