"""The free-decay identification (bend angle, record tail, backbone).

Known answers: closed-form damped sinusoids; the first-order averaged solution
of an oscillator with amplitude-dependent damping zeta(A) = z0 + z2 A^2 (its
backbone is known); and the simulated nominal cast, against the linear first
mode of the rod (sim.linear_modes) and the half-swing decrements and zero
crossings of the simulated bend angle (an independent, peak-based reading).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from flycast_analysis.analysis import (
    fit_free_decay,
    free_decay_backbone,
    free_signal,
)
from flycast_analysis.analysis._decay_modes import residual_inflation
from flycast_analysis.errors import DataQualityWarning, IdentificationError

W = 2 * math.pi * 1.8  # [rad/s]
L2 = 2.5  # [m]


def _nonlinear_envelope(t: np.ndarray, a0: float, z0: float, z2: float, w: float) -> np.ndarray:
    """Amplitude of dA/dt = -w (z0 + z2 A^2) A (the averaged oscillator), closed form [rad]."""
    u0, e = a0 * a0, np.exp(-2 * w * z0 * t)
    return np.sqrt(z0 * u0 * e / (z0 + z2 * u0 * (1 - e)))


def _quiet(fn, *args, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataQualityWarning)
        return fn(*args, **kw)


# ----------------------------------------------------------------- the signal
def test_bend_signal_is_the_chord_angle_at_any_amplitude() -> None:
    d = np.linspace(-1.3, 1.3, 50)  # up to 74 deg
    chord = 2.6 - 1.0 * np.abs(d)  # a chord that shortens as the rod bends [m]
    got, L = free_signal(chord * np.sin(d), chord)
    np.testing.assert_allclose(got, d, atol=1e-12)
    assert L == pytest.approx(float(np.mean(chord)))
    lag, _ = free_signal(chord * np.sin(d), chord, "lag")
    np.testing.assert_allclose(lag, chord * np.sin(d) / L)


def test_bend_signal_refuses_a_deflection_longer_than_the_chord() -> None:
    with pytest.raises(IdentificationError, match=r"exceeds the chord .* at sample 2"):
        free_signal(np.array([0.1, 0.2, 3.0]), 2.5)
    with pytest.raises(IdentificationError, match="'bend' or 'lag'"):
        free_signal(np.zeros(3), 2.5, "chord")


def test_residual_inflation_is_one_for_white_noise_and_ar1_factor_otherwise() -> None:
    rng = np.random.default_rng(3)
    assert residual_inflation(rng.normal(size=20000)) == pytest.approx(1.0, abs=0.05)
    e = rng.normal(size=20000)
    r = np.empty_like(e)
    r[0] = e[0]
    for k in range(1, e.size):
        r[k] = 0.9 * r[k - 1] + e[k]
    assert residual_inflation(r) == pytest.approx(1.9 / 0.1, rel=0.1)


# ------------------------------------------------------ linear known answers
@pytest.mark.parametrize("duration", [1.25, 3.25])
def test_linear_decay_tail_and_record_agree_with_the_truth(duration: float) -> None:
    rng = np.random.default_rng(0)
    z = 0.0115
    t = np.arange(0, duration, 1 / 120)
    d = 0.05 + 0.7 * np.exp(-z * W * t) * np.cos(W * math.sqrt(1 - z * z) * t + 0.4)
    d += 0.06 * np.exp(-0.033 * 40 * t) * np.sin(39.0 * t)  # a second mode
    y = L2 * np.sin(d) + rng.normal(0, 1e-4, t.size)
    tail = _quiet(fit_free_decay, t, y, L2)
    whole = _quiet(fit_free_decay, t, y, L2, window="record")
    for fit in (tail, whole):
        assert fit["f_d_hz"] == pytest.approx(1.8 * math.sqrt(1 - z * z), rel=2e-3)
        assert abs(fit["zeta"] - z) <= fit["stderr"]["zeta"] + 2e-4
        assert fit["stderr"]["zeta"] < 2.5e-3
    assert tail["stderr"]["tail_start_s"] > 0.4  # the tail is the record's later part
    assert whole["stderr"]["tail_start_s"] == 0.0
    # the amplitude the estimate belongs to: the envelope at the tail centre
    t_mid = 0.5 * (tail["stderr"]["tail_start_s"] + t[-1])
    assert tail["stderr"]["tail_amplitude_rad"] == pytest.approx(
        0.7 * math.exp(-z * W * t_mid), rel=0.03
    )


def test_lag_signal_of_large_ringing_reads_too_little_damping() -> None:
    """The diagnosis: y = chord sin(bend) with a chord that shortens as the rod bends
    saturates at large swings, so its envelope decays more slowly than the ringing's."""
    z = 0.0115
    t = np.arange(0, 1.25, 1 / 120)
    d = 0.9 * np.exp(-z * W * t) * np.cos(W * t)
    chord = 2.65 - 1.1 * d**2  # [m]; 2.65 m straight, ~1.8 m at 50 deg (the nominal cast)
    y = chord * np.sin(d)
    bend = _quiet(fit_free_decay, t, y, chord)
    lag = _quiet(fit_free_decay, t, y, chord, signal="lag", window="record")
    assert bend["zeta"] == pytest.approx(z, abs=5e-4)
    assert lag["zeta"] < 0.7 * z


# --------------------------------------------- amplitude-dependent decay
def test_backbone_recovers_a_known_amplitude_dependent_damping() -> None:
    z0, z2 = 0.011, 0.03
    t = np.arange(0, 3.25, 1 / 120)
    A = _nonlinear_envelope(t, 1.0, z0, z2, W)
    y = L2 * np.sin(0.05 + A * np.cos(W * t + 0.3))
    y += np.random.default_rng(1).normal(0, 1e-4, t.size)
    pts = _quiet(free_decay_backbone, t, y, L2)
    assert len(pts) >= 8
    amps = [p.amplitude_rad for p in pts]
    assert amps == sorted(amps, reverse=True)  # a decay: amplitude falls along the record
    for p in pts:
        assert p.zeta == pytest.approx(z0 + z2 * p.amplitude_rad**2, rel=0.03)
        assert p.f_d_hz == pytest.approx(1.8, rel=3e-3)


def test_tail_reads_the_damping_at_its_own_amplitude_and_flags_the_dependence() -> None:
    z0, z2 = 0.011, 0.03
    t = np.arange(0, 3.25, 1 / 120)
    A = _nonlinear_envelope(t, 1.0, z0, z2, W)
    y = L2 * np.sin(0.05 + A * np.cos(W * t + 0.3))
    with pytest.warns(DataQualityWarning, match="decay depends on the amplitude"):
        fit = fit_free_decay(t, y, L2)
    se = fit["stderr"]
    z_tail = z0 + z2 * se["tail_amplitude_rad"] ** 2  # the backbone at the stated amplitude
    assert abs(fit["zeta"] - z_tail) <= 0.1 * z_tail
    assert abs(fit["zeta"] - z_tail) <= se["zeta"]
    assert se["zeta_whole_record"] > fit["zeta"]  # the large first swings decay faster
    assert se["zeta_amplitude_dependence"] == pytest.approx(
        se["zeta_whole_record"] - fit["zeta"], abs=1e-12
    )


def test_short_record_is_read_whole_and_says_so() -> None:
    t = np.arange(0, 0.8, 1 / 120)  # 1.4 periods: no tail of 1.5 periods half a period in
    y = L2 * np.sin(0.5 * np.exp(-0.12 * t) * np.cos(W * t))
    with pytest.warns(DataQualityWarning, match="too short to check the amplitude dependence"):
        fit = fit_free_decay(t, y, L2)
    assert fit["stderr"]["tail_start_s"] == 0.0


def test_free_decay_options_are_checked() -> None:
    t = np.arange(0, 2.0, 1 / 120)
    y = np.sin(W * t) * np.exp(-0.1 * t)
    with pytest.raises(IdentificationError, match="'tail' or 'record'"):
        fit_free_decay(t, y, L2, window="end")
    with pytest.raises(IdentificationError, match="window_cycles"):
        free_decay_backbone(t, y, L2, window_cycles=0.0)


# ------------------------------------------------------------- the rod itself
def _half_swing_zetas(t: np.ndarray, d: np.ndarray, f1: float) -> tuple[np.ndarray, np.ndarray]:
    """Times and zetas of the half-swing log decrements of the first mode (peak-based)."""
    from scipy.signal import butter, filtfilt

    b, a = butter(2, 2 * 1.8 * f1 * float(t[1] - t[0]))  # low-pass above the first mode
    x = filtfilt(b, a, d - d.mean())
    k = np.flatnonzero(np.diff(np.sign(np.diff(x))) != 0) + 1
    h = np.abs(np.diff(x[k]))
    tm = 0.5 * (t[k][1:] + t[k][:-1])
    return 0.5 * (tm[:-2] + tm[2:]), np.log(h[:-2] / h[2:]) / (2 * math.pi)


@pytest.fixture(scope="module")
def nominal_exports(tmp_path_factory):
    """The Table 1 cast simulated for 4 s, exported, analysed (free): the 2 s and 4 s records."""
    from flycast_analysis.analysis import AnalysisSettings, analyze_file, tip_lag
    from flycast_analysis.config import load_config
    from flycast_analysis.io import export_motive_csv
    from flycast_analysis.sim import ArmParams, RodParams, cast_from_config, simulate_cast

    cfg = load_config(None)
    cfg["analysis"]["method"] = "free"
    rod, arm = RodParams.from_config(cfg["rod"]), ArmParams.from_config(cfg["arm"])
    out = {}
    for dur in (2.0, 4.0):
        sim = simulate_cast(rod, arm, cast_from_config(cfg, "table1"), dt_s=1e-3, duration_s=dur)
        path = tmp_path_factory.mktemp("nominal") / f"nominal_{dur:g}s.csv"
        export_motive_csv(sim.to_frame(), path)  # the CLI's defaults: 120 Hz, 0.1 mm, seed 0
        settings = AnalysisSettings.from_config(cfg)
        res = _quiet(analyze_file, path, settings=settings)
        lag, _, chord = tip_lag(sim)
        out[dur] = (res, sim.t, np.arcsin(lag / chord))
    return rod, out


def test_nominal_cast_4s_record_reads_the_rods_damping(nominal_exports) -> None:
    from flycast_analysis.sim import linear_modes

    rod, out = nominal_exports
    res, t, bend = out[4.0]
    fit = res.fit
    lin = linear_modes(rod, math.pi / 2)[0]  # the handle holds at 90 deg after the cast
    # the target (0.0115 +- 0.004), and an error bar that covers the linear first mode
    assert abs(fit.zeta - 0.0115) <= 0.004
    assert abs(fit.zeta - lin.zeta) <= fit.stderr["zeta"]
    # against the peak-based decrements of the simulated bend angle in the tail
    t0 = res.arm_stop.t_s + fit.stderr["tail_start_s"]
    tm, zd = _half_swing_zetas(t, bend, lin.f_n_hz)
    in_tail = (tm >= t0) & (tm <= t[-1])
    assert in_tail.sum() >= 3
    assert abs(fit.zeta - float(np.mean(zd[in_tail]))) <= fit.stderr["zeta"]
    # f_d within 1 % of the free ringing: zero crossings of the simulated bend in the tail
    sel = t >= t0
    x = bend[sel] - bend[sel].mean()
    zc = t[sel][np.flatnonzero(np.diff(np.sign(x)) != 0)]
    f_ring = (zc.size - 1) / (2 * (zc[-1] - zc[0]))
    assert fit.f_d_hz == pytest.approx(f_ring, rel=0.01)


def test_nominal_cast_2s_record_error_bar_covers_the_linear_value(nominal_exports) -> None:
    """The measured limit: 1.25 s of free decay at 40-60 deg of bend, where the ringing
    decays faster than the linear mode; the estimate is the tail's and says so."""
    from flycast_analysis.sim import linear_modes

    rod, out = nominal_exports
    res, _, _ = out[2.0]
    fit = res.fit
    lin = linear_modes(rod, math.pi / 2)[0]
    assert abs(fit.zeta - lin.zeta) <= fit.stderr["zeta"]
    assert fit.stderr["zeta_whole_record"] > fit.zeta  # large swings decay faster
    assert any("decay depends on the amplitude" in w for w in fit.warnings)
    assert 1.77 * 0.99 <= fit.f_d_hz <= 1.80 * 1.01


def test_a_fit_stopped_by_its_evaluation_limit_is_refused(monkeypatch):
    # the real least_squares, with the limit cut to 3 evaluations: it stops
    # short of the minimum (status 0), and that point must not be reported
    from flycast_analysis.analysis import _decay_modes

    real = _decay_modes.least_squares
    monkeypatch.setattr(
        _decay_modes, "least_squares", lambda *a, **kw: real(*a, **{**kw, "max_nfev": 3})
    )
    t = np.arange(240) / 120.0
    y = 0.3 * np.exp(-0.05 * W * t) * np.cos(W * t) + 0.01 * np.cos(3.1 * W * t)
    with pytest.raises(IdentificationError, match=r"did not converge: 3 evaluations"):
        _decay_modes._lm_fit(t, y, [(0.5, W * 1.05), (1.0, 3.0 * W)])
