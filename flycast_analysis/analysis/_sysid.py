"""Identification of the second-order rod-tip model after the RSP (paper section 4.2).

The paper approximates the tip displacement y(t) in the handle frame after the
rod straight position (RSP) by ``y(t) ~ L2 delta(t)`` with

    delta'' + 2 zeta omega_n delta' + omega_n^2 delta = gamma_in theta_w''

and reads omega_d = omega_n sqrt(1 - zeta^2) and L2 "from the waveform" and
zeta "from the amplitude decay". We fit the free response

    y(t) = c0 + c1 t + exp(-alpha t) (a cos(omega_d t) + b sin(omega_d t))  (+ higher modes)

with t = 0 at the RSP, alpha = zeta omega_n.

Sign convention (the *lag* convention): y > 0 when the tip lags behind a
handle that accelerates counter-clockwise (y = ``lag_deflection_m`` =
``-deflection_m`` of :mod:`flycast_analysis.analysis`), so that the paper's
input gain gamma_in is positive. L2 > 0 is the mean handle-butt-to-tip chord
length over the record [m] (our reading of "determine L2 from the
waveform"), so delta = y / L2 is the tip's angular deflection seen from the
handle [rad].

Methods
-------
``"nls"`` (default)
    Nonlinear least squares (:func:`scipy.optimize.least_squares`) of the
    model above, seeded by the matrix pencil. Higher modes the pencil finds
    (amplitude >= ``extra_mode_min_rel`` of the first) are fitted as extra
    damped sinusoids so that they do not bias the first mode, but only the
    first (largest-amplitude) mode is reported. A fit that has not converged
    after 2000 evaluations is refused (IdentificationError), not reported
    from where it stopped. Standard errors from the
    Jacobian, cov = s^2 (J^T J)^-1 with s^2 = SSR / (N - p), propagated to
    zeta = alpha / sqrt(alpha^2 + omega_d^2) and omega_n = sqrt(alpha^2 +
    omega_d^2) by the delta method.
``"pencil"``
    The matrix pencil poles alone (Hua & Sarkar 1990), amplitudes by linear
    least squares; standard errors are the Jacobian ones evaluated at the
    pencil estimate (an approximation).
``"paper"``
    The paper's reading: the damped period from the spacing of successive
    extrema, zeta from the log decrement of successive half swings
    h_k = |p_{k+1} - p_k| (delta = 2 ln(h_k / h_{k+1}) per cycle,
    zeta = delta / sqrt(4 pi^2 + delta^2)); needs >= 3 extrema. Standard errors
    from the scatter of the half periods and decrements (NaN with fewer than
    two of each).

References
----------
Y. Hua and T. K. Sarkar, "Matrix pencil method for estimating parameters of
exponentially damped/undamped sinusoids in noise", IEEE Trans. ASSP 38(5),
814-824, 1990.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import nan_to_none
from ..errors import DataQualityWarning, IdentificationError
from ._model import SecondOrderModel
from ._sysid_methods import (
    linear_amplitudes,
    modes_jacobian,
    modes_model,
    nls_modes,
    paper_estimate,
    pencil_modes,
    primary_first,
)

__all__ = [
    "MAX_ABS_M",
    "MAX_ABS_T_S",
    "MAX_REL_RMSE",
    "MAX_REL_STDERR_ZETA",
    "METHODS",
    "MIN_CYCLES_FLAG",
    "MIN_CYCLES_REFUSE",
    "N_MIN_SAMPLES",
    "STDERR_NAMES",
    "Method",
    "SecondOrderFit",
    "fit_second_order",
]

Method = Literal["nls", "pencil", "paper", "free"]
#: "free" (:mod:`flycast_analysis.analysis._sysid_free`) reads the record as a free decay
#: (no drift, lowest mode reported, window-sensitivity errors): give it the
#: record from the arm stop.
METHODS: tuple[str, ...] = ("nls", "pencil", "paper", "free")

#: Names that carry a standard error in :attr:`SecondOrderFit.stderr`.
STDERR_NAMES: tuple[str, ...] = (
    "omega_d_rad_s",
    "f_d_hz",
    "zeta",
    "omega_n_rad_s",
    "f_n_hz",
    "L2_m",
    "delta0",
    "delta_dot0",
)

#: Below this many finite samples a record is refused.
N_MIN_SAMPLES = 20
#: Below this many cycles (record length x f_d) a record is refused; below 1 flagged.
MIN_CYCLES_REFUSE = 0.5
MIN_CYCLES_FLAG = 1.0
#: Flag when the relative standard error of zeta exceeds this.
MAX_REL_STDERR_ZETA = 0.5
#: Flag when fit_rmse / amplitude exceeds this.
MAX_REL_RMSE = 0.1
#: Largest accepted |t| [s] and |y|, |chord| [m] (heuristic: far beyond any
#: cast, and small enough that squares and products stay finite).
MAX_ABS_T_S = 1e9
MAX_ABS_M = 1e6


@dataclass(frozen=True)
class SecondOrderFit:
    """The identified first mode of the rod tip after the RSP.

    Attributes
    ----------
    omega_d_rad_s, f_d_hz : float
        Damped natural frequency [rad/s], [Hz].
    zeta : float
        Damping ratio [-], in [0, 1).
    omega_n_rad_s, f_n_hz : float
        Natural frequency [rad/s], [Hz].
    L2_m : float
        Link length of y = L2 delta: mean handle-to-tip chord [m].
    delta0 : float
        delta(0) = oscillatory part of the fitted y at t = 0, over L2 [rad].
    delta_dot0 : float
        delta'(0) likewise [rad/s].
    offset_m, drift_m_s : float
        c0 [m] and c1 [m/s] of the fitted model (static deflection and drift).
    amplitude_m : float
        sqrt(a^2 + b^2) of the first mode [m].
    phase_rad : float
        phi of A cos(omega_d t + phi) [rad].
    fit_rmse_m : float
        RMS residual of the full fitted model [m].
    n_samples : int
        Finite samples used.
    cycles : float
        Record length x f_d [-].
    method : str
        "nls", "pencil" or "paper".
    stderr : dict
        Standard error of each name in :data:`STDERR_NAMES` (same units).
    warnings : tuple of str
        Data-quality flags raised during the fit.
    n_modes : int
        Damped sinusoids in the fitted model (1 = the first mode only).
    """

    omega_d_rad_s: float
    f_d_hz: float
    zeta: float
    omega_n_rad_s: float
    f_n_hz: float
    L2_m: float
    delta0: float
    delta_dot0: float
    offset_m: float
    drift_m_s: float
    amplitude_m: float
    phase_rad: float
    fit_rmse_m: float
    n_samples: int
    cycles: float
    method: str
    stderr: dict[str, float] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    n_modes: int = 1

    @property
    def alpha_1_s(self) -> float:
        """Decay rate alpha = zeta omega_n [1/s]."""
        return self.zeta * self.omega_n_rad_s

    def model(self, gamma_in: float) -> SecondOrderModel:
        """The identified model (omega_n, zeta) with the input gain ``gamma_in`` [1].

        Raises
        ------
        ShapingError
            zeta outside [0, 1) (an overdamped fit has no damped kernels) or
            gamma_in zero or not finite.
        """
        return SecondOrderModel(self.omega_n_rad_s, self.zeta, gamma_in)

    @property
    def state0(self) -> tuple[float, float]:
        """The model state (delta0 [rad], delta_dot0 [rad/s]) at t = 0 (the RSP)."""
        return (self.delta0, self.delta_dot0)

    def to_dict(self) -> dict[str, Any]:
        """JSON-able plain types (NaN becomes None)."""
        d = asdict(self)
        d["warnings"] = list(self.warnings)
        return nan_to_none(d)


# ------------------------------------------------------------ standard errors
def _covariance(
    p: NDArray[np.float64], t: NDArray[np.float64], y: NDArray[np.float64], n_modes: int
) -> tuple[NDArray[np.float64], float]:
    r = y - modes_model(p, t, n_modes)
    dof = max(t.size - p.size, 1)
    s2 = float(r @ r) / dof
    J = modes_jacobian(p, t, n_modes)
    try:
        cov = s2 * np.linalg.inv(J.T @ J)
    except np.linalg.LinAlgError:
        cov = np.full((p.size, p.size), np.nan)
    return np.asarray(cov, dtype=np.float64), math.sqrt(float(np.mean(r**2)))


# ------------------------------------------------------------------- public
def fit_second_order(
    t: ArrayLike,
    y: ArrayLike,
    chord_length_m: ArrayLike,
    *,
    method: Method = "nls",
    pencil_order: int = 8,
    max_modes: int = 3,
    extra_mode_min_rel: float = 0.05,
    n_min_samples: int = N_MIN_SAMPLES,
    max_nan_frac: float = 0.5,
) -> SecondOrderFit:
    """Identify omega_d, zeta, omega_n, L2 and the initial state from a free-decay record.

    Parameters
    ----------
    t : array_like, shape (N,)
        Time from the RSP [s], uniformly sampled (NaN samples of y are dropped).
    y : array_like, shape (N,)
        Tip displacement in the handle frame, lag convention (see module doc) [m].
    chord_length_m : float or array_like, shape (N,)
        Handle-butt-to-tip distance [m]; L2 is its mean.
    method : {"nls", "pencil", "paper"}
        Identification method (module doc).
    pencil_order : int
        Matrix pencil model order M (>= 4: one pair plus offset and drift).
    max_modes : int
        Most damped sinusoids fitted by "nls"/"pencil" (the first is reported).
    extra_mode_min_rel : float
        Higher pencil modes with amplitude >= this fraction of the first are fitted [-].
    n_min_samples : int
        Fewest finite samples accepted.
    max_nan_frac : float
        Largest accepted fraction of NaN samples [-].

    Returns
    -------
    SecondOrderFit

    Raises
    ------
    IdentificationError
        Too few samples, NaN-dominated, no oscillation (no complex pencil pair),
        < 0.5 cycles, zeta outside [0, 1), an infinite or implausibly large
        value (|t| > 1e9 s, |y| or chord > 1e6 m), or a numerical failure.

    Warns
    -----
    DataQualityWarning
        < 1 cycle, relative standard error of zeta > 50 %, fit RMSE > 10 % of
        the amplitude, drift over the record larger than the amplitude (also
        listed in the result's ``warnings``).
    """
    if method not in METHODS:
        raise IdentificationError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    tt = np.asarray(t, dtype=float).ravel()
    yy = np.asarray(y, dtype=float).ravel()
    if tt.shape != yy.shape:
        raise IdentificationError(f"t and y differ in length: {tt.size} != {yy.size}")
    try:
        chord = np.broadcast_to(np.asarray(chord_length_m, dtype=float), tt.shape)
    except ValueError:
        raise IdentificationError(
            f"chord_length_m must be a scalar or have t's length {tt.size}, "
            f"got shape {np.shape(chord_length_m)}"
        ) from None
    for name, arr, limit in (
        ("t", tt, MAX_ABS_T_S),
        ("y", yy, MAX_ABS_M),
        ("chord", chord, MAX_ABS_M),
    ):
        with np.errstate(invalid="ignore"):
            bad = np.isinf(arr) | (np.abs(arr) > limit)
        if bad.any():
            v = float(arr[np.argmax(bad)])
            raise IdentificationError(
                f"{name} has an implausible value {v!r} (|value| must be <= {limit:g}; "
                "NaN marks a missing sample)"
            )
    try:
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            return _fit(
                tt, yy, chord, method, pencil_order, max_modes, extra_mode_min_rel,
                n_min_samples, max_nan_frac,
            )  # fmt: skip
    except (OverflowError, ZeroDivisionError, np.linalg.LinAlgError) as exc:
        # extreme but finite records (e.g. 1e5 m swings) can still break the numerics
        fin = np.abs(yy[np.isfinite(yy)])
        y_max = float(fin.max()) if fin.size else math.nan
        raise IdentificationError(
            f"numerical failure identifying the model ({type(exc).__name__}: {exc}); "
            f"record of {tt.size} samples, |y| up to {y_max:.3g} m"
        ) from None


def _fit(
    tt: NDArray[np.float64],
    yy: NDArray[np.float64],
    chord: NDArray[np.float64],
    method: Method,
    pencil_order: int,
    max_modes: int,
    extra_mode_min_rel: float,
    n_min_samples: int,
    max_nan_frac: float,
) -> SecondOrderFit:
    """fit_second_order after its argument checks."""
    tt, yy, chord_ok = _finite_record(tt, yy, chord, n_min_samples, max_nan_frac)
    L2, L2_se = _chord_length(chord_ok)
    dt = float(np.median(np.diff(tt)))
    t_rec = float(tt[-1] - tt[0]) + dt

    if method == "free":
        from ._sysid_free import fit_free_decay

        return SecondOrderFit(**fit_free_decay(tt, yy, chord_ok, n_min_samples=n_min_samples))
    if method == "paper":
        p, n_modes, cov, rmse = _paper_fit(tt, yy)
        al, w = p[4], p[5]
    else:
        p, n_modes, cov, rmse = _pencil_fit(
            tt, yy, dt, t_rec, method, pencil_order, max_modes, extra_mode_min_rel
        )
        al, w = float(p[4]), float(p[5])
        if w < 0:
            raise IdentificationError(f"fit diverged: negative omega_d {w!r} rad/s")

    wn = math.hypot(al, w)
    zeta = al / wn
    cycles = t_rec * w / (2 * math.pi)
    _check_mode(cycles, t_rec, zeta, al, w)
    a, b = float(p[2]), float(p[3])
    amp = math.hypot(a, b)
    stderr = _propagate(p, cov, L2, L2_se)
    flags = _quality_flags(p, cycles, zeta, stderr["zeta"], rmse, amp, t_rec)
    for msg in flags:
        warnings.warn(f"sysid ({method}): {msg}", DataQualityWarning, stacklevel=3)
    return SecondOrderFit(
        omega_d_rad_s=w,
        f_d_hz=w / (2 * math.pi),
        zeta=zeta,
        omega_n_rad_s=wn,
        f_n_hz=wn / (2 * math.pi),
        L2_m=L2,
        delta0=a / L2,
        delta_dot0=(-al * a + w * b) / L2,
        offset_m=float(p[0]),
        drift_m_s=float(p[1]),
        amplitude_m=amp,
        phase_rad=math.atan2(-b, a),
        fit_rmse_m=rmse,
        n_samples=int(tt.size),
        cycles=cycles,
        method=method,
        stderr=stderr,
        warnings=tuple(flags),
        n_modes=n_modes,
    )


def _finite_record(
    tt: NDArray[np.float64],
    yy: NDArray[np.float64],
    chord: NDArray[np.float64],
    n_min_samples: int,
    max_nan_frac: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The finite samples of time [s], tip signal [m] and chord [m], checked long and increasing."""
    if tt.size == 0:
        raise IdentificationError("empty record: no samples to identify the model from")
    ok = np.isfinite(tt) & np.isfinite(yy)
    nan_frac = 1.0 - ok.mean()
    if nan_frac > max_nan_frac:
        raise IdentificationError(
            f"record is NaN-dominated: {nan_frac:.0%} of {tt.size} samples missing "
            f"(limit {max_nan_frac:.0%})"
        )
    tt, yy = tt[ok], yy[ok]
    if tt.size < n_min_samples:
        raise IdentificationError(
            f"record too short: {tt.size} finite samples, need >= {n_min_samples}"
        )
    if np.any(np.diff(tt) <= 0):
        raise IdentificationError("t must be strictly increasing")
    return tt, yy, chord[ok]


def _chord_length(chord: NDArray[np.float64]) -> tuple[float, float]:
    """Mean chord length L2 [m] and its standard error [m], refusing L2 <= 0."""
    L2 = float(np.nanmean(chord))
    if not (L2 > 0):
        raise IdentificationError(f"chord length must be > 0, got mean {L2!r} m")
    L2_se = float(np.nanstd(chord) / math.sqrt(max(np.isfinite(chord).sum(), 1)))
    return L2, L2_se


def _paper_fit(
    tt: NDArray[np.float64], yy: NDArray[np.float64]
) -> tuple[NDArray[np.float64], int, NDArray[np.float64], float]:
    """The paper's estimate: parameters, mode count, covariance, rmse [m].

    The period/decrement standard errors replace the Jacobian ones for alpha
    [1/s] and omega_d [rad/s] in the covariance.
    """
    p, n_modes, w_se, z_se = paper_estimate(tt, yy)
    cov, rmse = _covariance(p, tt, yy, n_modes)
    al, w = p[4], p[5]
    wn = math.hypot(al, w)
    var_w, var_al = w_se**2, (z_se * wn) ** 2  # approximate: alpha ~ zeta wn
    cov[5, 5], cov[4, 4] = var_w, var_al
    cov[4, 5] = cov[5, 4] = 0.0
    return p, n_modes, cov, rmse


def _pencil_fit(
    tt: NDArray[np.float64],
    yy: NDArray[np.float64],
    dt: float,
    t_rec: float,
    method: Method,
    pencil_order: int,
    max_modes: int,
    extra_mode_min_rel: float,
) -> tuple[NDArray[np.float64], int, NDArray[np.float64], float]:
    """Matrix-pencil poles, linear amplitudes (and NLS refinement for "nls").

    ``dt`` [s] is the pencil's grid step, ``t_rec`` [s] the record length.
    Returns parameters, mode count, covariance and rmse [m].
    """
    if tt.size < 3 * 4:
        raise IdentificationError(f"record too short for the matrix pencil: {tt.size} samples")
    # Uniform grid for the pencil: interpolate across dropped NaNs (pencil only).
    grid = tt[0] + dt * np.arange(round((tt[-1] - tt[0]) / dt) + 1)
    yg = np.interp(grid, tt, yy)
    modes = pencil_modes(grid, yg, dt, max(4, pencil_order))
    if not modes:
        raise IdentificationError(
            f"no oscillation in the record: the matrix pencil finds no complex pole pair "
            f"({tt.size} samples, {t_rec:.3f} s)"
        )
    first = modes[0]
    extra = [m for m in modes[1:] if m[2] >= extra_mode_min_rel * first[2]]
    poles = [(first[0], first[1])] + [(m[0], m[1]) for m in extra[: max_modes - 1]]
    p = linear_amplitudes(tt, yy, poles)
    n_modes = len(poles)
    if method == "nls":
        p = nls_modes(tt, yy, p, n_modes)
        p = primary_first(p, tt, n_modes)
    cov, rmse = _covariance(p, tt, yy, n_modes)
    return p, n_modes, cov, rmse


def _check_mode(cycles: float, t_rec: float, zeta: float, al: float, w: float) -> None:
    """Refuse a mode seen for too few cycles over ``t_rec`` [s] or with zeta outside [0, 1).

    ``al`` is the decay rate alpha [1/s], ``w`` the damped frequency omega_d [rad/s].
    """
    if cycles < MIN_CYCLES_REFUSE:
        raise IdentificationError(
            f"record too short: {cycles:.2f} cycles of the {w / 2 / math.pi:.3g} Hz mode "
            f"({t_rec:.3f} s), need >= {MIN_CYCLES_REFUSE}"
        )
    if not (0.0 <= zeta < 1.0):
        raise IdentificationError(
            f"damping ratio out of [0, 1): zeta = {zeta:.4g} (alpha = {al:.4g} 1/s, "
            f"omega_d = {w:.4g} rad/s)"
        )


def _quality_flags(
    p: NDArray[np.float64],
    cycles: float,
    zeta: float,
    zeta_se: float,
    rmse: float,
    amp: float,
    t_rec: float,
) -> list[str]:
    """Data-quality notes on an accepted fit (rmse and amplitude [m], record length [s])."""
    flags: list[str] = []
    if cycles < MIN_CYCLES_FLAG:
        flags.append(f"short record: {cycles:.2f} cycles (< {MIN_CYCLES_FLAG})")
    z_rel = zeta_se / zeta if zeta > 0 else math.inf
    if not (z_rel <= MAX_REL_STDERR_ZETA):
        flags.append(f"zeta poorly determined: relative standard error {z_rel:.0%}")
    if amp > 0 and rmse / amp > MAX_REL_RMSE:
        flags.append(f"poor fit: rmse {rmse:.3g} m is {rmse / amp:.0%} of the amplitude")
    trend = abs(float(p[1])) * t_rec
    if trend > amp:
        # heuristic: a first mode slower than the record looks like drift, and
        # a faster (higher) mode is then reported in its place
        flags.append(
            f"trend dominates: the fitted drift moves {trend:.3g} m over the record, more "
            f"than the {amp:.3g} m amplitude (is the record shorter than the first mode?)"
        )
    return flags


def _propagate(
    p: NDArray[np.float64], cov: NDArray[np.float64], L2: float, L2_se: float
) -> dict[str, float]:
    """Delta-method standard errors of the derived quantities of the first mode."""
    a, b, al, w = p[2], p[3], p[4], p[5]
    wn = math.hypot(al, w)
    # gradients w.r.t. (a, b, alpha, omega_d, L2)
    grads = {
        "omega_d_rad_s": [0, 0, 0, 1, 0],
        "f_d_hz": [0, 0, 0, 1 / (2 * math.pi), 0],
        "zeta": [0, 0, w**2 / wn**3, -al * w / wn**3, 0],
        "omega_n_rad_s": [0, 0, al / wn, w / wn, 0],
        "f_n_hz": [0, 0, al / wn / (2 * math.pi), w / wn / (2 * math.pi), 0],
        "L2_m": [0, 0, 0, 0, 1],
        "delta0": [1 / L2, 0, 0, 0, -a / L2**2],
        "delta_dot0": [-al / L2, w / L2, -a / L2, b / L2, -(-al * a + w * b) / L2**2],
    }
    C = np.zeros((5, 5))
    C[:4, :4] = cov[2:6, 2:6]
    C[4, 4] = L2_se**2
    out = {}
    for name in STDERR_NAMES:
        g = np.asarray(grads[name], dtype=float)
        v = float(g @ C @ g)
        out[name] = math.sqrt(v) if v >= 0 else math.nan
    return out


def fit_free_from_track(
    track: Any, t_rsp_s: float, t_stop_s: float, stop_method: str = "speed"
) -> Any:
    """The "free" fit of a 2-D track: arm stop to record end.

    Parameters
    ----------
    track : mapping of str to array_like
        Columns ``t`` [s], ``lag_deflection_m`` [m], ``chord_length_m`` [m]
        (:func:`track_columns`' dict, or :func:`extract_track`'s DataFrame).
    t_rsp_s, t_stop_s : float
        RSP and arm stop [s].
    stop_method : str
        How the arm stop was found; "fallback" (the speed test failed) is refused.

    Returns
    -------
    SecondOrderFit
        Mode from the free decay; delta0, delta_dot0 are the state at the RSP
        read off the record (:func:`state_at`), not extrapolated by the model.
    """
    from dataclasses import replace

    from ._sysid_free import state_at  # the free decay's own module (loaded by the runs using it)

    if stop_method == "fallback":
        raise IdentificationError(
            "method 'free' needs the arm to stop inside the record (the speed test never passed)"
        )
    t = np.asarray(track["t"], dtype=float)
    y = np.asarray(track["lag_deflection_m"], dtype=float)
    chord = np.asarray(track["chord_length_m"], dtype=float)
    sel = t >= t_stop_s
    fit = fit_second_order(t[sel] - t_stop_s, y[sel], chord[sel], method="free")
    d0, dd0 = state_at(t, y, t_rsp_s, fit.L2_m)
    return replace(fit, delta0=d0, delta_dot0=dd0)
