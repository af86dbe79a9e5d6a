"""Issue 11 item 5: time-scaled probe trials and the robust ILC's band rows."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from flycast_analysis import shaping
from flycast_analysis.config import load_config
from flycast_analysis.errors import ConfigError
from flycast_analysis.shaping import ShapingSettings
from flycast_analysis.sim import RodParams, SampledTrajectory, cast_from_config
from flycast_analysis.studies import time_scaled


@pytest.fixture(scope="module")
def cfg():
    return load_config(None)


@pytest.mark.parametrize("c", [0.9, 1.1])
def test_time_scaled_is_the_chain_rule(cfg, c: float) -> None:
    cast = cast_from_config(cfg, "table1")
    probe = time_scaled(cast, c)
    t = np.linspace(0.05, float(cast.t_end_s) - 0.05, 37)
    q, qd, qdd = cast.evaluate(t)
    pq, pqd, pqdd = probe.evaluate(c * t)
    np.testing.assert_allclose(pq, q, atol=1e-9)
    np.testing.assert_allclose(pqd, qd / c, atol=1e-7 * np.max(np.abs(qd)))
    np.testing.assert_allclose(pqdd, qdd / c**2, atol=1e-6 * np.max(np.abs(qdd)))
    assert float(probe.t_end_s) == pytest.approx(c * math.ceil(float(cast.t_end_s) / 1e-3) * 1e-3)


def test_time_scaled_refuses_a_bad_factor(cfg) -> None:
    from flycast_analysis.errors import ShapingError

    with pytest.raises(ShapingError, match="time scale c"):
        time_scaled(cast_from_config(cfg, "table1"), 0.0)


def test_probe_on_the_rod_reproduces_a_stiffer_rod(cfg) -> None:
    """Similarity: the cast slowed by c on the rod ~ the cast on a rod whose first mode is c x.

    Independent of the package's shaping: both sides are plain simulations.
    Gravity and damping break the similarity slightly; measured 0.4 % on p2p.
    """
    from flycast_analysis.sim import ArmParams, simulate_cast
    from flycast_analysis.studies import stiffness_scale_for
    from flycast_analysis.studies._robustness import tip_p2p

    rod = RodParams.from_config(cfg["rod"])
    arm = ArmParams.from_config(cfg["arm"])
    cast = cast_from_config(cfg, "table1")
    c = 1.1
    sim0 = simulate_cast(rod, arm, cast, dt_s=1e-3, duration_s=float(cast.t_end_s) + 1.7)
    s = stiffness_scale_for(rod, c - 1.0, float(sim0.theta[-1, 0]))
    stiff = dataclasses.replace(rod, stiffness=rod.stiffness * s)
    p_stiff, c_stiff = tip_p2p(stiff, arm, cast, window_s=1.2)
    p_probe, c_probe = tip_p2p(rod, arm, time_scaled(cast, c), window_s=1.2 * c)
    assert p_probe == pytest.approx(p_stiff, rel=0.03)
    # the probe rings at the nominal rod's frequency: c x that is the stiff rod's
    assert c * c_probe["f_n_hz"] == pytest.approx(c_stiff["f_n_hz"], rel=0.01)


def test_solve_weighted_is_the_constrained_least_squares() -> None:
    from flycast_analysis.studies._ilc import solve_weighted

    rng = np.random.default_rng(3)
    p = 9
    M = rng.normal(size=(p, p))
    Q = M @ M.T + p * np.eye(p)
    C, d = rng.normal(size=(2, p)), rng.normal(size=2)
    S, r = rng.normal(size=(4, p)), rng.normal(size=4)
    a, _nu, _ = solve_weighted(Q, C, d, S, r, weight=3.0)
    W = 3.0 * np.trace(Q) / np.trace(S.T @ S)
    # independent: the full KKT system of min a'Qa + W |Sa - r|^2, Ca = d
    K = np.block([[2 * (Q + W * S.T @ S), C.T], [C, np.zeros((2, 2))]])
    ref = np.linalg.solve(K, np.concatenate([2 * W * S.T @ r, d]))
    np.testing.assert_allclose(C @ a, d, atol=1e-12)
    np.testing.assert_allclose(a, ref[:p], rtol=1e-9, atol=1e-12)


def _ilc_with(cfg, band: tuple[float, ...]):
    from flycast_analysis.studies._ilc import _Mode

    from flycast_analysis.studies import ModalIlc

    sec = {**cfg["shaping"], "design": "robust"}
    st = ShapingSettings.from_config(sec)
    mode = _Mode(2 * math.pi * 1.77, 0.011, 1.2 + 0.0j)
    ilc = ModalIlc(st, 0.589, 1.66, [mode], [np.array([-0.06, -1.9])], band=band)
    return ilc, mode


def _response(mode, u: np.ndarray, t_rel: np.ndarray) -> complex:
    g, h = shaping.kernels(mode.model(), t_rel, float(t_rel[-1]))
    w = shaping.trapezoid_weights(t_rel)
    return mode.kappa * mode.to_z(np.array([w @ (g * u), w @ (h * u)]))


def test_band_rows_cancel_the_probe_residuals_on_the_model(cfg, monkeypatch) -> None:
    """The increment cancels the nominal residual exactly; with a large band weight it
    also cancels, on the linear model of each probe's virtual rod (first mode
    (1 + e) omega), the residual measured on that probe; what is left falls
    monotonically with the weight."""
    from flycast_analysis.studies import _ilc

    cast = cast_from_config(cfg, "table1")
    base = time_scaled(cast, 1.0)
    z_probe = [complex(-0.15, -0.02), complex(0.10, 0.07)]
    left = {}
    default = _ilc.BAND_WEIGHT
    for weight in (None, default, 100.0, 1e4):
        band = () if weight is None else (-0.1, 0.1)
        if weight is not None:
            monkeypatch.setattr(_ilc, "BAND_WEIGHT", weight)
        ilc, mode = _ilc_with(cfg, band)
        ilc.band_z = list(z_probe) if band else []
        step = ilc.step(base)
        t_rel, u = step.correction.t_rel, step.correction.u_corr
        assert abs(_response(mode, u, t_rel) + mode.to_z(ilc.last[0])) < 1e-9
        virtual = [_ilc._Mode(mode.omega_n * (1 + e), mode.zeta, mode.kappa) for e in (-0.1, 0.1)]
        left[weight] = np.array(
            [abs(_response(v, u, t_rel) + z) for v, z in zip(virtual, z_probe, strict=True)]
        )
    assert np.all(left[1e4] < 0.01 * np.abs(z_probe))
    assert np.sum(left[1e4]) < np.sum(left[100.0]) < np.sum(left[default])
    # (the default weight only leans: on the model it leaves about what the
    # derivative rows leave, 0.48 against 0.47 rad here; see BAND_WEIGHT)
    assert np.sum(left[default]) < 1.1 * np.sum(left[None])


@pytest.mark.parametrize("value", [-1.0, 31.0, True, "10"])
def test_robust_band_pct_is_range_checked(cfg, value: object) -> None:
    sec = {**cfg["shaping"], "robust_band_pct": value}
    with pytest.raises(ConfigError, match=r"shaping\.robust_band_pct"):
        ShapingSettings.from_config(sec)


def test_robust_band_is_off_by_default(cfg) -> None:
    assert ShapingSettings.from_config(cfg["shaping"]).robust_band_pct == 0.0
    assert isinstance(time_scaled(cast_from_config(cfg, "table1"), 1.0), SampledTrajectory)
