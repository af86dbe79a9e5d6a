"""The robust iteration with a calibrated twin (issue 11): its parts and its product.

The product test plays the trajectories the iteration produces on rods it was
not iterated on (stiffness-scaled, first mode off by -10 / +10 %), against each
rod's own unshaped cast, and checks the issue's goals on the Table 1 rod.
"""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import pytest

from flycast_analysis.config import load_config
from flycast_analysis.errors import ConfigError, DataQualityWarning, ShapingError
from flycast_analysis.shaping import WRIST, WristCorrector, WristPolynomial
from flycast_analysis.sim import linear_modes, simulate_cast
from flycast_analysis.studies import (
    TwinSettings,
    calibrate_twin,
    perturbed_model,
    stiffness_scale_for,
    study_settings,
    tip_track,
)
from flycast_analysis.studies._robustness import tip_p2p


@pytest.fixture(scope="module")
def settings():
    return study_settings(load_config(None), sysid_method="free", x0_source="measured")


# ------------------------------------------------------------------ the correction
def test_wrist_polynomial_joins_c2_at_the_rsp_and_ends_at_rest() -> None:
    shape = WristPolynomial(0.6, 1.1, degree=8)
    t = np.array([0.0, 0.6, 1.7, 2.5])
    b0, b1, b2 = shape.basis(t)
    assert b0.shape == (4, shape.n_coefficients) == (4, 10)
    # before and at the RSP: nothing moves
    np.testing.assert_array_equal(b0[:2], 0.0)
    np.testing.assert_allclose(b1[:2], 0.0, atol=1e-12)
    np.testing.assert_allclose(b2[:2], 0.0, atol=1e-12)
    # at and after t_s + T: only the terminal shift c_0 remains, at rest
    np.testing.assert_allclose(b0[2:, 0], 1.0, atol=1e-12)
    np.testing.assert_allclose(b0[2:, 1:], 0.0, atol=1e-12)
    np.testing.assert_allclose(b1[2:], 0.0, atol=1e-9)
    np.testing.assert_allclose(b2[2:], 0.0, atol=1e-9)


def test_wrist_polynomial_rate_and_acceleration_are_the_derivatives() -> None:
    shape = WristPolynomial(0.5, 1.0, degree=4)
    t = np.linspace(0.55, 1.45, 50)
    h = 1e-6
    b0p, b1p, _ = shape.basis(t + h)
    b0m, b1m, _ = shape.basis(t - h)
    _, b1, b2 = shape.basis(t)
    np.testing.assert_allclose((b0p - b0m) / (2 * h), b1, atol=1e-6)
    np.testing.assert_allclose((b1p - b1m) / (2 * h), b2, atol=1e-5)


def test_wrist_corrector_changes_only_the_wrist_after_the_rsp(settings) -> None:
    cast = settings.cast
    corr = WristCorrector(cast, WristPolynomial(0.59, 1.1))
    c = np.linspace(-0.3, 0.4, 10)
    tr, base = corr.trajectory(c), corr.trajectory(np.zeros(10))
    before = tr.t < 0.59
    np.testing.assert_array_equal(tr.q[before], base.q[before])
    np.testing.assert_array_equal(tr.q[:, :WRIST], base.q[:, :WRIST])
    assert tr.q[-1, WRIST] - base.q[-1, WRIST] == pytest.approx(c[0], abs=1e-12)
    assert tr.qd[-1, WRIST] == pytest.approx(0.0, abs=1e-9)
    with pytest.raises(ShapingError, match="10 finite coefficients"):
        corr.trajectory(np.zeros(9))
    with pytest.raises(ShapingError, match="length T"):
        WristPolynomial(0.5, 0.0)


# ------------------------------------------------------------------ the twin
def test_calibration_recovers_a_stiffer_rods_stiffness(settings) -> None:
    # the model has the truth's structure, its stiffness 1.25x too low everywhere:
    # the tip track of one cast must bring it back (the answer is known: 1.25)
    truth, arm = settings.rod, settings.arm
    model = dataclasses.replace(truth, stiffness=truth.stiffness / 1.25)
    cal = calibrate_twin(model, arm, [tip_track(truth, arm, settings.cast)], evaluations=30)
    np.testing.assert_allclose(cal.stiffness_scale, 1.25, rtol=0.02)
    assert cal.damping_scale == pytest.approx(1.0, rel=0.1)
    assert cal.rms_m < 0.02 * cal.rms_start_m


def test_perturbed_model_changes_the_mode_shapes_not_only_a_frequency(settings) -> None:
    rod = settings.rod
    m = perturbed_model(rod, 15.0)
    np.testing.assert_allclose(m.mass / rod.mass, [1.15, 0.85, 1.15, 0.85, 1.15])
    np.testing.assert_allclose(m.inertia / rod.inertia, [0.85, 1.15, 0.85, 1.15, 0.85])
    np.testing.assert_allclose(m.stiffness / rod.stiffness, [1.15, 0.85, 1.15, 0.85])
    f = [linear_modes(r, math.pi / 2)[0].f_n_hz for r in (rod, m)]
    assert abs(f[1] / f[0] - 1) > 0.01
    np.testing.assert_array_equal(perturbed_model(rod, 0.0).mass, rod.mass)


@pytest.mark.parametrize(
    ("key", "value", "match"),
    [
        ("model_error_pct", 60.0, "studies.twin.model_error_pct"),
        ("band_pct", 0.0, "studies.twin.band_pct"),
        ("band_reading", "bogus", "studies.twin.band_reading"),
        ("design_evaluations", 0, "studies.twin.design_evaluations"),
        ("nominal_weight", -1.0, "studies.twin.nominal_weight"),
    ],
)
def test_twin_config_keys_are_checked(key: str, value: object, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        TwinSettings.from_config({key: value})


def test_unknown_robust_iteration_is_refused() -> None:
    cfg = load_config(None)
    cfg["studies"]["robust_iteration"] = "bogus"
    with pytest.raises(ConfigError, match=r"studies\.robust_iteration"):
        study_settings(cfg)


# ------------------------------------------------------------------ the product
@pytest.fixture(scope="module")
def twin_run(settings):
    st = dataclasses.replace(
        settings,
        shaping=dataclasses.replace(
            settings.shaping, design=dataclasses.replace(settings.shaping.design, design="robust")
        ),
    )
    assert st.robust_iteration == "twin"  # the default of the robust studies
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataQualityWarning)
        return st, st.run(5, on_failure="stop")


def _reduction_on(st, traj, error: float) -> float:
    handle = float(
        simulate_cast(st.rod, st.arm, st.cast, duration_s=st.cast.t_end_s + 0.5).theta[-1, 0]
    )
    rod = dataclasses.replace(
        st.rod, stiffness=st.rod.stiffness * stiffness_scale_for(st.rod, error, handle)
    )
    shaped = tip_p2p(rod, st.arm, traj, window_s=st.window_s)[0]
    return 1.0 - shaped / tip_p2p(rod, st.arm, st.cast, window_s=st.window_s)[0]


def test_twin_iteration_meets_issue_11_goals_on_the_table1_rod(twin_run) -> None:
    st, res = twin_run
    recs = res.records
    p = [r.measurement.p2p_stop.value_m for r in recs]
    # non-increasing: each n within 2 % of the best so far
    best = p[0]
    for v in p[1:]:
        assert v <= best * 1.02
        best = min(best, v)
    # >= 97 % by iteration 3 (the kept one if the iteration stopped before), and
    # iteration 5 no worse than iteration 3
    k3 = min(3, len(recs) - 1)
    assert 1.0 - p[k3] / p[0] >= 0.97
    assert p[-1] <= p[k3] * 1.02
    # the iteration-3 trajectory, played unchanged on rods off by -10 / +10 %
    for error in (-0.1, 0.1):
        assert _reduction_on(st, recs[k3].trajectory, error) >= 0.85, error


def test_twin_iteration_keeps_the_cast_and_reports_the_rods_damping(twin_run) -> None:
    _, res = twin_run
    recs = res.records
    t_s = recs[0].measurement.rsp.t_s
    k = int(np.searchsorted(recs[0].sim.t, t_s))
    for r in recs[1:]:
        d = np.hypot(
            r.sim.tip_x[:k] - recs[0].sim.tip_x[:k], r.sim.tip_y[:k] - recs[0].sim.tip_y[:k]
        )
        assert float(np.max(d)) <= 1e-3
        # the rod's own damping (Table 1: 0.0115 +/- 0.004), not the arm's motion
        assert r.measurement.fit is not None
        assert abs(r.measurement.fit.zeta - 0.0115) <= 0.004
    # the correction turns the handle faster than the cast did, after the RSP; the
    # RSP detection must still find the cast's own (the first stroke's) RSP
    handle_speed = [np.abs(np.gradient(r.sim.theta[:, 0], r.sim.t)) for r in recs]
    assert handle_speed[1][k:].max() > handle_speed[0].max()
    for r in recs[1:]:
        assert r.measurement.rsp.t_s == pytest.approx(t_s, abs=1e-3)


def test_twin_iteration_says_what_it_spent(twin_run) -> None:
    _, res = twin_run
    d = res.to_dict()["twin"]
    n = len(res.records) - 1
    # nominal + 2 calibration casts, one trial per iteration, 2 probes per update;
    # a halved retry adds one each
    assert d["trials"] >= 3 + n + 2 * (n - 1)
    assert d["calibration"]["rms_m"] < 0.1 * d["calibration"]["rms_start_m"]
    assert len(d["iterations"]) >= n
    assert all(0 < it["peak_correction_deg"] < 180 for it in d["iterations"])


def test_the_ilcs_band_with_the_twin_is_refused(settings) -> None:
    shp = settings.shaping
    st = dataclasses.replace(
        settings,
        shaping=dataclasses.replace(
            shp, design=dataclasses.replace(shp.design, design="robust"), robust_band_pct=10.0
        ),
    )
    with pytest.raises(ConfigError, match=r"shaping\.robust_band_pct = 10"):
        st.run(1)


def test_iterations_json_and_table_carry_the_twin(twin_run) -> None:
    from flycast_analysis.studies import IterationsStudy

    st, res = twin_run
    d = IterationsStudy(res, st).to_dict()
    assert d["twin"]["interval_s"] == pytest.approx(d["T_s"][0])
    assert d["T_s"][-1] is None
    # the interval is 2 damped periods of the calibrated twin's first mode (1.7-1.8 Hz)
    assert 2 / 1.85 < d["twin"]["interval_s"] < 2 / 1.7
