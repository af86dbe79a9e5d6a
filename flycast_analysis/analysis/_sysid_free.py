"""Identification from the free decay after the arm stops (``method="free"``).

Once the arm holds still the tip record is the free vibration of the rod, so
a sum of damped sinusoids about a constant static deflection,

    delta(t) = c0 + sum_k exp(-alpha_k t) (a_k cos(omega_k t) + b_k sin(omega_k t)),

describes it without the drift term and without the forced response that
biases the paper's window from the RSP (there the decelerating arm is read as
damping). Differences from :func:`flycast_analysis.analysis.fit_second_order`'s ``"nls"``:

* the fitted coordinate is the chord's bend angle, delta = arcsin(y / chord)
  (:func:`free_signal`), not the lag deflection y = chord sin(delta). A bent
  rod's chord shortens (2.66 m straight, 1.40 m at the nominal cast's 74 deg),
  so y saturates and is not even monotonic in the ringing amplitude: in a 4 s
  record of the nominal cast the y peaks *grow* from 1.43 to 1.49 m between
  1.5 and 2.1 s while the bend amplitude falls from 46 to 42 deg. A fit of y
  then reads too little damping (nominal cast, 2 s export: zeta 0.005, with a
  4.5 Hz, zeta 0.40 "second mode" of 1.4 m absorbing the early decay; even the
  section 6.1 casts at 25-30 deg read 0.0093-0.0095 against the linear 0.0112);
* the mode is read from the record's *tail* (:func:`tail_start`: its later
  half, at least TAIL_MIN_CYCLES periods), where the ringing is smallest,
  and the change from the whole record's estimate enters the error
  (``zeta_amplitude_dependence``): the rod's large first swings after the arm
  stop lose energy faster (nonlinear coupling into the second mode, whose
  decay rate zeta_2 omega_2 is 10 times the first's; the whole rod's energy
  decays at an equivalent zeta of 0.060, 0.056, 0.038, 0.023, 0.014 over
  one-period windows starting every half period from the nominal cast's arm
  stop, then 0.012-0.016). The estimate belongs to the tail's
  amplitude (``tail_amplitude_rad``); the backbone zeta(A), f_d(A) of a whole
  record is :func:`~flycast_analysis.analysis.free_decay_backbone`;
* no drift c1 t (the arm is at rest, the static deflection is constant; a
  drift term trades off against the decay over 2 cycles);
* the reported mode is the *lowest-frequency* pair with an RMS amplitude of at
  least MIN_REL_AMPLITUDE of the largest, not the largest one: after a good
  shaping the second mode (~6 Hz here) can be the larger, and the shaping
  model is the first mode's; two fitted modes closer than SEPARATION are one
  mode and its distortion (the smaller is dropped and the fit repeated);
* the uncertainty covers the window choice: the fit is repeated on records
  that start later and end a quarter period earlier, and half the spread of
  those estimates is added in quadrature to the Jacobian standard error
  (:data:`WINDOW_VARIANTS`), whose residual variance is inflated for the
  residual's autocorrelation (:func:`residual_inflation`);
* zeta is kept in [0, 1): an estimate below 0 by less than two standard
  errors (an undamped-looking short record) is clipped to 0 and flagged, a
  clearly negative one is refused.

Measured (exports of the Table 1 rod, README "Beyond the paper"): nominal
cast, 4 s record, zeta 0.0126 +- 0.0052 at 35 deg (linear first mode 0.0112,
half-swing decrements of the simulated bend in the tail 0.012-0.014); 2 s
record, 0.019 +- 0.024 at 43 deg, the measured limit: its 1.25 s of free
decay never leave the large-amplitude regime. The section 6.1 casts and the
cast at 20-50 % amplitude give 0.0100-0.0113 on either record length.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import DataQualityWarning, IdentificationError
from ._decay_modes import MIN_CYCLES, fit_modes_once, mode_stderrs

_F64 = NDArray[np.float64]

#: Start delays of the window-sensitivity refits, as fractions of the
#: identified damped period (heuristic: 0, 1/4 and 1/2 period), each also with
#: the end a quarter period earlier: six records in all.
WINDOW_VARIANTS: tuple[tuple[float, float], ...] = (
    (0.0, 0.0),
    (0.25, 0.0),
    (0.5, 0.0),
    (0.0, 0.25),
    (0.25, 0.25),
    (0.5, 0.25),
)
#: The fitted coordinate by default (:func:`free_signal`): the chord's bend
#: angle, not the lag deflection y (which saturates as the bent rod's chord
#: shortens; module docstring).
SIGNAL = "bend"
#: Where the mode is read by default (:func:`tail_start`): the record's tail.
WINDOW = "tail"
#: The tail is this fraction of the free decay (heuristic: its later half) ...
TAIL_FRACTION = 0.5
#: ... but at least this many damped periods (heuristic: 1.5, so that the
#: window variants, which drop up to 3/4 period, keep >= MIN_CYCLES).
TAIL_MIN_CYCLES = 1.5
#: Flag the decay as amplitude dependent when the tail's zeta differs from the
#: whole record's by more than this fraction (and two standard errors).
AMPLITUDE_FLAG_REL = 0.1


def free_signal(y: Any, chord_length_m: Any, signal: str = "bend") -> tuple[_F64, float]:
    """The free-decay coordinate delta [rad] of a tip record, and the mean chord L2 [m].

    Parameters
    ----------
    y : array_like, shape (N,)
        Tip lag deflection [m]: the tip's distance from the handle axis, so
        y = chord sin(bend) with bend the chord's angle from the handle.
    chord_length_m : float or array_like
        Handle-to-tip chord [m], per sample or one value.
    signal : {"bend", "lag"}
        "bend": delta = arcsin(y / chord), the chord's angle from the handle
        (exact for any amplitude); "lag": delta = y / L2, the paper's small-angle
        reading.

    Raises
    ------
    IdentificationError
        An unknown ``signal``, a chord <= 0, or |y| > chord (no angle).
    """
    yy = np.asarray(y, dtype=float).ravel()
    chord = np.broadcast_to(np.asarray(chord_length_m, dtype=float), yy.shape)
    L2 = float(np.nanmean(chord))
    if not (L2 > 0 and np.all(chord > 0)):
        raise IdentificationError(f"chord length must be > 0, got mean {L2!r} m")
    if signal == "lag":
        return yy / L2, L2
    if signal != "bend":
        raise IdentificationError(f"free-decay signal must be 'bend' or 'lag', got {signal!r}")
    ratio = yy / chord
    bad = np.flatnonzero(np.abs(ratio) > 1.0 + 1e-9)
    if bad.size:
        k = int(bad[0])
        raise IdentificationError(
            f"free decay: tip deflection {yy[k]:.4g} m exceeds the chord {chord[k]:.4g} m "
            f"at sample {k} (no bend angle)"
        )
    return np.arcsin(np.clip(ratio, -1.0, 1.0)), L2


def tail_start(t_rec_s: float, period_s: float, window: str = "tail") -> float | None:
    """Start [s] of the record tail the mode is read from, or None for the whole record.

    "tail": the later part of the record, TAIL_FRACTION of it but at least
    TAIL_MIN_CYCLES damped periods, where the ringing is smallest (heuristic:
    the large first swings after the arm stop decay faster, measured in the
    module docstring). None when ``window`` is "record" or when the tail would
    start less than half a period after the record start (nothing to compare).
    """
    if window == "record":
        return None
    if window != "tail":
        raise IdentificationError(f"free-decay window must be 'tail' or 'record', got {window!r}")
    length = max(TAIL_MIN_CYCLES * period_s, TAIL_FRACTION * t_rec_s)
    start = t_rec_s - length
    return start if start >= 0.5 * period_s else None


def _variant_estimates(
    tt: _F64, d: _F64, w: float, max_modes: int, pencil_order: int, n_min_samples: int
) -> tuple[list[float], list[float]]:
    """(zeta, omega_d) of the window variants of a record that starts at tt[0] = 0."""
    period = 2 * math.pi / w
    zs, ws = [], []
    for s0, s1 in WINDOW_VARIANTS[1:]:
        sel = (tt >= s0 * period) & (tt <= tt[-1] - s1 * period)
        if sel.sum() < n_min_samples or (tt[sel][-1] - tt[sel][0]) * w < 2 * math.pi * MIN_CYCLES:
            continue
        try:
            pv, _nv, iv, _, _ = fit_modes_once(
                tt[sel] - tt[sel][0], d[sel], max_modes, pencil_order
            )
        except IdentificationError:
            continue
        alv, wv = float(pv[3 + 4 * iv]), float(pv[4 + 4 * iv])
        if abs(wv - w) > 0.2 * w:  # heuristic: a variant that reports another mode
            continue
        zs.append(alv / math.hypot(alv, wv))
        ws.append(wv)
    return zs, ws


def _tail_mode(
    tt: _F64,
    d: _F64,
    s_tail: float,
    w_rec: float,
    max_modes: int,
    pencil_order: int,
    flags: list[str],
) -> tuple[float, float, _F64, float] | None:
    """(alpha [1/s], omega_d [rad/s], 4x4 covariance, amplitude at the centre [rad]) of the
    tail from ``s_tail`` [s]; None (and a flag) when it cannot be fitted or reports another
    mode than the whole record's ``w_rec`` [rad/s]."""
    sel = tt >= s_tail
    try:
        pt, _nt, it, cov_t, _ = fit_modes_once(
            tt[sel] - tt[sel][0], d[sel], max_modes, pencil_order
        )
    except IdentificationError as exc:
        flags.append(f"tail from {s_tail:.3f} s not fitted ({exc}): whole record used")
        return None
    a, b, al, w = (float(v) for v in pt[1 + 4 * it : 5 + 4 * it])
    if abs(w - w_rec) > 0.2 * w_rec:  # heuristic, as for the window variants
        flags.append(f"tail from {s_tail:.3f} s reports another mode: whole record used")
        return None
    half = 0.5 * float(tt[-1] - s_tail)
    return al, w, cov_t, math.hypot(a, b) * math.exp(-al * half)


def fit_free_decay(
    t: Any,
    y: Any,
    chord_length_m: Any,
    *,
    max_modes: int = 2,
    pencil_order: int = 10,
    n_min_samples: int = 20,
    signal: str = SIGNAL,
    window: str = WINDOW,
) -> dict[str, Any]:
    """Fit a free-decay record; the fields of a :class:`~flycast_analysis.analysis.SecondOrderFit`.

    Parameters
    ----------
    t : array_like, shape (N,)
        Time from the record start (the arm stop) [s], uniform, strictly increasing.
    y : array_like, shape (N,)
        Tip lag deflection [m] (finite; NaNs must be dropped by the caller).
    chord_length_m : float or array_like
        Handle-to-tip chord [m]; L2 is its mean.
    max_modes : int
        Most damped sinusoids fitted (2: the first mode and the next one; a
        third pencil pole on the nominal cast's large ringing is a nonlinear
        distortion that swings zeta from -0.012 to +0.016, measured).
    pencil_order : int
        Matrix pencil model order of the seed.
    n_min_samples : int
        Fewest samples accepted.
    signal : {"bend", "lag"}
        The fitted coordinate (:func:`free_signal`): the chord's bend angle
        (default) or the paper's y / L2.
    window : {"tail", "record"}
        Read the mode from the record's tail (:func:`tail_start`; default) or
        from the whole record (the package's earlier reading).

    Returns
    -------
    dict
        Keyword arguments of ``SecondOrderFit`` (method "free"). zeta and
        omega_d are the tail's; offset, amplitude, phase, rmse (in metres at
        the mean chord, L2 x rad), delta0 [rad] and delta_dot0 [rad/s] are the
        whole record's, at its start; callers that know the RSP replace
        delta0 and delta_dot0 with the state at the RSP. ``stderr`` adds
        ``zeta_amplitude_dependence`` (|zeta of the tail - zeta of the whole
        record|, in the zeta error), ``zeta_whole_record``, ``tail_start_s``
        [s] and ``tail_amplitude_rad`` (the first mode's amplitude at the
        centre of the window read [rad]: the amplitude the zeta belongs to).

    Raises
    ------
    IdentificationError
        Too few samples, no oscillation, less than one cycle of the reported
        mode, |y| > chord, or a zeta clearly below 0 or >= 1.
    """
    tt = np.asarray(t, dtype=float).ravel()
    yy = np.asarray(y, dtype=float).ravel()
    if tt.size < n_min_samples:
        raise IdentificationError(
            f"free decay too short: {tt.size} samples, need >= {n_min_samples}"
        )
    if not (np.all(np.isfinite(tt)) and np.all(np.isfinite(yy))):
        raise IdentificationError("free decay: t and y must be finite")
    if np.any(np.diff(tt) <= 0):
        raise IdentificationError("free decay: t must be strictly increasing")
    tt = tt - tt[0]
    d, L2 = free_signal(yy, chord_length_m, signal)
    p, n, i, cov4, rmse = fit_modes_once(tt, d, max_modes, pencil_order)
    a, b, al_rec, w_rec = (float(v) for v in p[1 + 4 * i : 5 + 4 * i])
    zeta_rec = al_rec / math.hypot(al_rec, w_rec)
    flags: list[str] = []
    s_tail = tail_start(float(tt[-1]), 2 * math.pi / w_rec, window)
    amp_mid = math.hypot(a, b) * math.exp(-al_rec * 0.5 * float(tt[-1]))
    al, w = al_rec, w_rec
    if s_tail is not None:
        tail = _tail_mode(tt, d, s_tail, w_rec, max_modes, pencil_order, flags)
        if tail is None:
            s_tail = None
        else:
            al, w, cov4, amp_mid = tail
    t0 = 0.0 if s_tail is None else s_tail
    sel = tt >= t0
    wn = math.hypot(al, w)
    zeta = al / wn
    zs, ws = _variant_estimates(tt[sel] - t0, d[sel], w, max_modes, pencil_order, n_min_samples)
    zs, ws = [zeta, *zs], [w, *ws]
    se_z_cov, se_w_cov, se_n_cov = mode_stderrs(al, w, cov4)
    spread_z = 0.5 * (max(zs) - min(zs))
    spread_w = 0.5 * (max(ws) - min(ws))
    # amplitude dependence: how far the estimate moved when the larger first
    # swings were dropped; it may move as much again below the tail's amplitude
    # (heuristic bound), so the whole change enters the error
    dep_z = abs(zeta - zeta_rec) if s_tail is not None else 0.0
    dep_w = abs(w - w_rec) if s_tail is not None else 0.0
    se_z = math.sqrt(se_z_cov**2 + spread_z**2 + dep_z**2)
    se_w = math.sqrt(se_w_cov**2 + spread_w**2 + dep_w**2)
    se_n = math.sqrt(se_n_cov**2 + spread_w**2 + dep_w**2)
    if window == "tail" and s_tail is None and not flags:
        flags.append(
            f"free decay of {tt[-1]:.3f} s too short to check the amplitude dependence "
            f"of the decay (tail >= {TAIL_MIN_CYCLES} periods): zeta read over the whole record"
        )
    if dep_z > max(2 * se_z_cov, AMPLITUDE_FLAG_REL * zeta):
        flags.append(
            f"decay depends on the amplitude: zeta {zeta_rec:.4f} over the whole record, "
            f"{zeta:.4f} over its tail from {t0:.3f} s (reported, error includes the difference)"
        )
    if zeta < 0:
        if zeta > -2 * se_z:
            flags.append(f"zeta {zeta:.3g} < 0 within 2 standard errors ({se_z:.2g}): set to 0")
            zeta, al = 0.0, 0.0
            wn = w
        else:
            raise IdentificationError(
                f"free decay grows: zeta = {zeta:.4g} (standard error {se_z:.2g}); "
                "is the arm really at rest?"
            )
    if not zeta < 1:
        raise IdentificationError(f"damping ratio out of [0, 1): zeta = {zeta:.4g}")
    cycles = (tt[-1] - t0 + (tt[1] - tt[0])) * w / (2 * math.pi)
    if len(zs) < 3:
        flags.append(f"only {len(zs)} of {len(WINDOW_VARIANTS)} window variants could be fitted")
    amp = math.hypot(a, b)
    if amp > 0 and rmse / amp > 0.1:
        flags.append(f"poor fit: rmse {rmse * L2:.3g} m is {rmse / amp:.0%} of the amplitude")
    for msg in flags:
        warnings.warn(f"sysid (free): {msg}", DataQualityWarning, stacklevel=3)
    two_pi = 2 * math.pi
    stderr = {
        "omega_d_rad_s": se_w,
        "f_d_hz": se_w / two_pi,
        "zeta": se_z,
        "omega_n_rad_s": se_n,
        "f_n_hz": se_n / two_pi,
        "L2_m": float(np.nanstd(np.asarray(chord_length_m, dtype=float))),
        "delta0": math.nan,
        "delta_dot0": math.nan,
        "zeta_window_spread": spread_z,
        "f_d_hz_window_spread": spread_w / two_pi,
        "zeta_amplitude_dependence": dep_z,
        "f_d_hz_amplitude_dependence": dep_w / two_pi,
        "zeta_whole_record": zeta_rec,
        "tail_start_s": t0,
        "tail_amplitude_rad": amp_mid,
    }
    return {
        "omega_d_rad_s": w,
        "f_d_hz": w / two_pi,
        "zeta": zeta,
        "omega_n_rad_s": wn,
        "f_n_hz": wn / two_pi,
        "L2_m": L2,
        "delta0": a,
        "delta_dot0": -al_rec * a + w_rec * b,
        "offset_m": L2 * math.sin(float(p[0])) if signal == "bend" else L2 * float(p[0]),
        "drift_m_s": 0.0,
        "amplitude_m": L2 * amp,
        "phase_rad": math.atan2(-b, a),
        "fit_rmse_m": L2 * rmse,
        "n_samples": int(tt.size),
        "cycles": cycles,
        "method": "free",
        "stderr": stderr,
        "warnings": tuple(flags),
        "n_modes": n,
    }


def state_at(
    t: _F64, y: _F64, t0: float, L2: float, half_span_s: float = 0.025
) -> tuple[float, float]:
    """(delta [rad], delta' [rad/s]) at t0 [s]: a local quadratic fit over t0 ± half_span_s [s].

    The model state at the RSP is read off the record instead of a fit's
    extrapolation: delta(t_RSP) is ~0 by the RSP's definition (the chord is
    along the handle), and the rate is the slope of the local fit (heuristic
    span: 3 samples each side at 120 Hz, a fraction of the 0.55 s period).
    """
    sel = np.isfinite(y) & (np.abs(t - t0) <= half_span_s)
    if sel.sum() < 3:
        raise IdentificationError(f"fewer than 3 samples within {half_span_s} s of t = {t0:.4g} s")
    c = np.polyfit(t[sel] - t0, y[sel], 2)
    return float(c[2]) / L2, float(c[1]) / L2
