"""Tests of flycast_analysis.analysis: known answers on analytic damped sinusoids."""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import leastsq

from flycast_analysis.analysis import (
    STDERR_NAMES,
    SecondOrderModel,
    fit_second_order,
    matrix_pencil,
)
from flycast_analysis.analysis._sysid_methods import modes_model, nls_modes
from flycast_analysis.errors import DataQualityWarning, IdentificationError, ShapingError

FS = 120.0
NOISE_M = 1e-4  # 0.1 mm, the paper's motion-capture accuracy


def damped(
    f_d: float,
    zeta: float,
    cycles: float,
    *,
    amp: float = 0.3,
    phase: float = -1.2,
    second: float = 0.2,
    drift: float = 0.05,
    offset: float = 0.02,
    noise: float = NOISE_M,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """y = offset + drift t + A e^{-alpha t} cos(w_d t + phase) + a 2nd mode at 4 w_d + noise."""
    rng = np.random.default_rng(seed)
    wd = 2 * math.pi * f_d
    wn = wd / math.sqrt(1 - zeta**2)
    t = np.arange(round(cycles / f_d * FS)) / FS
    y = offset + drift * t + amp * np.exp(-zeta * wn * t) * np.cos(wd * t + phase)
    y += second * amp * np.exp(-0.05 * 4 * wn * t) * np.cos(4 * wd * t + 0.5)
    return t, y + noise * rng.standard_normal(t.size)


def quiet_fit(*args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataQualityWarning)
        return fit_second_order(*args, **kwargs)


CASES = [
    (f, z, c) for f in (1.0, 1.8, 2.5) for z in (0.02, 0.1, 0.2) for c in (0.75, 1.0, 1.5, 2.0)
]
IDS = [f"f{f}-z{z}-c{c}" for f, z, c in CASES]


class TestMatrixPencil:
    def test_exact_poles(self):
        dt = 1 / FS
        t = np.arange(150) * dt
        y = 2.0 * np.exp(-0.5 * t) * np.cos(9.0 * t + 0.3) + 0.4 * np.exp(-2 * t) * np.cos(40 * t)
        s, _r = matrix_pencil(y, dt, order=4)
        osc = sorted((p for p in s if p.imag > 0), key=lambda p: p.imag)
        np.testing.assert_allclose([osc[0].real, osc[0].imag], [-0.5, 9.0], rtol=1e-6)
        np.testing.assert_allclose([osc[1].real, osc[1].imag], [-2.0, 40.0], rtol=1e-6)

    def test_too_few_samples(self):
        with pytest.raises(IdentificationError, match="too few"):
            matrix_pencil(np.ones(5), 0.01, order=6)


class TestFitSecondOrder:
    @pytest.mark.parametrize(("f", "zeta", "cycles"), CASES, ids=IDS)
    def test_nls_known_answer(self, f, zeta, cycles):
        # second mode 20 % at 4 f_d, drift 5 cm/s, 0.1 mm noise
        t, y = damped(f, zeta, cycles)
        fit = quiet_fit(t, y, 2.5)
        assert fit.f_d_hz == pytest.approx(f, rel=0.01)
        assert fit.zeta == pytest.approx(zeta, abs=0.005)
        wn = 2 * math.pi * f / math.sqrt(1 - zeta**2)
        assert fit.omega_n_rad_s == pytest.approx(wn, rel=0.01)
        assert fit.L2_m == 2.5
        assert fit.method == "nls"

    @pytest.mark.parametrize(("f", "zeta", "cycles"), CASES, ids=IDS)
    def test_pencil_known_answer(self, f, zeta, cycles):
        t, y = damped(f, zeta, cycles)
        fit = quiet_fit(t, y, 2.5, method="pencil")
        assert fit.f_d_hz == pytest.approx(f, rel=0.02)
        assert fit.zeta == pytest.approx(zeta, abs=0.015)

    @pytest.mark.parametrize("zeta", [0.02, 0.05, 0.1])
    @pytest.mark.parametrize("f", [1.0, 1.8, 2.5])
    def test_paper_known_answer_single_mode(self, f, zeta):
        # the paper's reading on a clean first mode without drift, 2 cycles
        t, y = damped(f, zeta, 2.0, second=0.0, drift=0.0)
        fit = quiet_fit(t, y, 2.5, method="paper")
        assert fit.f_d_hz == pytest.approx(f, rel=0.005)
        assert fit.zeta == pytest.approx(zeta, abs=0.003)

    def test_paper_with_second_mode_is_rougher(self):
        t, y = damped(1.8, 0.05, 2.0)
        fit = quiet_fit(t, y, 2.5, method="paper")
        assert fit.f_d_hz == pytest.approx(1.8, rel=0.08)
        assert fit.zeta == pytest.approx(0.05, abs=0.07)

    def test_paper_needs_three_extrema(self):
        t, y = damped(1.8, 0.05, 1.0, second=0.0)
        with pytest.raises(IdentificationError, match="3 extrema"):
            quiet_fit(t, y, 2.5, method="paper")

    def test_initial_state_and_lag_sign(self):
        # y = L2 delta with delta(0) = 0.1 rad, delta'(0) = 0 -> a = 0.25 m
        L2, f, zeta = 2.5, 1.8, 0.05
        wd = 2 * math.pi * f
        al = zeta * wd / math.sqrt(1 - zeta**2)
        t = np.arange(180) / FS
        d0 = 0.1
        delta = d0 * np.exp(-al * t) * (np.cos(wd * t) + al / wd * np.sin(wd * t))
        fit = fit_second_order(t, L2 * delta, L2)
        assert fit.delta0 == pytest.approx(d0, rel=1e-6)
        assert fit.delta_dot0 == pytest.approx(0.0, abs=1e-6)
        assert fit.amplitude_m > 0

    def test_stderr_matches_monte_carlo(self):
        # the model is right (no second mode): Jacobian standard errors vs the
        # scatter over 200 noise seeds, within a factor 1.5
        f, zeta, cycles = 1.8, 0.05, 1.5
        ests = {k: [] for k in ("f_d_hz", "zeta", "omega_n_rad_s", "delta0", "delta_dot0")}
        ses = {k: [] for k in ests}
        for seed in range(200):
            t, y = damped(f, zeta, cycles, second=0.0, seed=seed, noise=1e-3)
            fit = fit_second_order(t, y, 2.5)
            assert fit.n_modes == 1
            for k in ests:
                ests[k].append(getattr(fit, k))
                ses[k].append(fit.stderr[k])
        for k in ests:
            sd = float(np.std(ests[k], ddof=1))
            se = float(np.mean(ses[k]))
            assert 1 / 1.5 < se / sd < 1.5, (k, se, sd)

    def test_stderr_names_and_json(self):
        t, y = damped(1.8, 0.05, 1.5)
        fit = quiet_fit(t, y, np.full(t.size, 2.5))
        assert set(fit.stderr) == set(STDERR_NAMES)
        assert all(v >= 0 for v in fit.stderr.values())
        json.dumps(fit.to_dict(), allow_nan=False)
        assert fit.cycles == pytest.approx(1.5, abs=0.02)

    def test_nan_samples_dropped(self):
        t, y = damped(1.8, 0.05, 1.5)
        y[40:44] = np.nan
        fit = quiet_fit(t, y, 2.5)
        assert fit.n_samples == t.size - 4
        assert fit.f_d_hz == pytest.approx(1.8, rel=0.01)

    def test_empty(self):
        with pytest.raises(IdentificationError, match="empty"):
            fit_second_order([], [], 2.5)

    @pytest.mark.parametrize(
        ("make", "match"),
        [
            (lambda: (np.arange(10) / FS, np.zeros(10)), "too short"),
            (lambda: (np.arange(200) / FS, np.full(200, np.nan)), "NaN-dominated"),
            (
                lambda: (np.arange(200) / FS, 0.01 + 0.02 * np.arange(200) / FS),
                "no oscillation|record too short",
            ),
            (lambda: damped(1.8, 0.05, 0.4, second=0.0), "record too short"),
        ],
        ids=["few-samples", "all-nan", "drift-only", "0.4-cycles"],
    )
    def test_exceptions(self, make, match):
        t, y = make()
        with pytest.raises(IdentificationError, match=match):
            quiet_fit(t, y, 2.5)

    def test_growing_oscillation_refused(self):
        t = np.arange(240) / FS
        y = 0.3 * np.exp(0.8 * t) * np.cos(2 * math.pi * 1.8 * t)
        with pytest.raises(IdentificationError, match="damping ratio"):
            quiet_fit(t, y, 2.5)

    def test_bad_method(self):
        t, y = damped(1.8, 0.05, 1.5)
        with pytest.raises(IdentificationError, match="method"):
            fit_second_order(t, y, 2.5, method="fft")  # type: ignore[arg-type]

    def test_bad_chord(self):
        t, y = damped(1.8, 0.05, 1.5)
        with pytest.raises(IdentificationError, match="chord"):
            quiet_fit(t, y, 0.0)

    # Regressions found by tests/analysis/test_pipeline_fuzz.py: a take with
    # 1e305 m coordinates gave OverflowError in the standard-error propagation.
    @pytest.mark.parametrize(
        ("what", "scale_y", "chord"),
        [("y", 1e300, 2.5), ("chord", 1.0, 1e302), ("y", math.inf, 2.5)],
    )
    def test_implausible_values_refused(self, what, scale_y, chord):
        t, y = damped(1.8, 0.05, 1.5)
        y = y * scale_y if math.isfinite(scale_y) else np.where(t > 0.3, np.inf, y)
        with pytest.raises(IdentificationError, match=rf"{what} has an implausible value"):
            quiet_fit(t, y, chord)

    def test_chord_shape_refused(self):
        t, y = damped(1.8, 0.05, 1.5)
        with pytest.raises(IdentificationError, match="chord_length_m must be"):
            quiet_fit(t, y, np.ones(3))

    def test_large_but_plausible_scale(self):
        # the same record in a 1e5 times larger unit is identified the same
        t, y = damped(1.8, 0.05, 1.5)
        a, b = quiet_fit(t, y, 2.5), quiet_fit(t, y * 1e5, 2.5e5)
        assert b.f_d_hz == pytest.approx(a.f_d_hz, rel=1e-6)
        assert b.zeta == pytest.approx(a.zeta, rel=1e-5)

    def test_warnings(self):
        t, y = damped(1.8, 0.05, 0.75)
        with pytest.warns(DataQualityWarning, match="short record"):
            fit = fit_second_order(t, y, 2.5)
        assert any("short record" in w for w in fit.warnings)

    def test_short_first_mode_not_replaced_by_a_higher_mode(self):
        # 0.3 cycles of the first mode + a 4x mode with 1.2 cycles: the first
        # (largest) mode is the one judged, and refused (or the fit, which
        # cannot tell 0.3 cycles from drift, does not converge)
        t, y = damped(1.8, 0.05, 0.3)
        with pytest.raises(IdentificationError, match=r"record too short|trend|did not converge"):
            quiet_fit(t, y, 2.5)


class TestFitModel:
    """The fit hands the shaping its one model type (eq. 10 with the designer's gamma_in)."""

    def test_known_answer(self):
        t, y = damped(1.8, 0.05, 2.0)
        fit = quiet_fit(t, y, 2.5)
        m = fit.model(0.7)
        assert isinstance(m, SecondOrderModel)
        assert (m.omega_n_rad_s, m.zeta, m.gamma_in) == (fit.omega_n_rad_s, fit.zeta, 0.7)
        # omega_d = omega_n sqrt(1 - zeta^2) of the 1.8 Hz mode
        assert m.omega_d_rad_s == pytest.approx(2 * math.pi * 1.8, rel=0.01)
        assert m.alpha_1_s == pytest.approx(fit.alpha_1_s, rel=1e-12)
        assert fit.state0 == (fit.delta0, fit.delta_dot0)

    def test_exceptions(self):
        t, y = damped(1.8, 0.05, 2.0)
        fit = quiet_fit(t, y, 2.5)
        with pytest.raises(ShapingError, match="gamma_in"):
            fit.model(0.0)


class TestUnconvergedFit:
    """A Levenberg-Marquardt fit that stops at its evaluation limit is refused, not used."""

    # A real record: the tip after the RSP in one cell of the gamma_in x beta
    # sweep (a poor shaping, iteration 2), 100 samples at 120 Hz, with its
    # 3-mode matrix-pencil start.
    RECORD = Path(__file__).parents[1] / "data" / "sysid" / "unconverged_nls.npz"

    def _record(self):
        d = np.load(self.RECORD)
        return d["t"], d["y"], d["p0"], int(d["n_modes"])

    def test_refused_with_the_count(self):
        t, y, p0, n_modes = self._record()
        with pytest.raises(IdentificationError, match=r"did not converge: 2000 evaluations"):
            nls_modes(t, y, p0, n_modes)

    def test_the_point_it_stopped_at_is_no_estimate(self):
        # independently of the package: scipy's own LM from the same start
        # stops at the limit (info 5) on a primary mode whose amplitude is
        # over 100 times the record's whole range, cancelled by the others
        t, y, p0, n_modes = self._record()
        x, _, _, _, info = leastsq(
            lambda p: modes_model(p, t, n_modes) - y,
            p0,
            full_output=True,
            ftol=1e-12,
            xtol=1e-12,
            gtol=1e-12,
            maxfev=2000 * (p0.size + 1),
            factor=100.0,
            diag=1.0 / np.maximum(np.abs(p0), 1e-6),
        )
        amplitudes = np.hypot(x[2::4], x[3::4])
        assert info == 5
        assert amplitudes.max() > 100 * np.ptp(y)
