"""One free-decay record as an offset plus damped sinusoids: the fit itself.

    delta(t) = c0 + sum_k exp(-alpha_k t) (a_k cos(omega_k t) + b_k sin(omega_k t))

seeded by the matrix pencil's poles (two within SEPARATION of each other are
one mode and its nonlinear distortion), refined by Levenberg-Marquardt, the
reported mode chosen (the slowest one large enough, with MIN_CYCLES in the
record), and its covariance with the residual's autocorrelation inflation.
:mod:`._sysid_free` builds the identification on it (signal, tail window,
window variants, the uncertainty); :mod:`._sysid_backbone` slides it along a
record.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from ..errors import IdentificationError
from ._sysid_methods import pencil_modes

_F64 = NDArray[np.float64]

#: Least RMS amplitude of a mode, relative to the largest, for it to be the
#: reported (lowest-frequency) one. Heuristic, measured: after three robust
#: shapings the first mode is 1.3 mm against the second's 38 mm (3.4 %) and is
#: still fitted to zeta 0.0097, f_d 1.780 Hz on a 0.1 mm-noise export; 3 %.
MIN_REL_AMPLITUDE = 0.03
#: Least relative frequency separation of two fitted modes (see fit_modes_once).
SEPARATION = 0.3
#: Fewest cycles of the reported mode a free-decay record must hold.
MIN_CYCLES = 1.0


def _model(p: _F64, t: _F64, n: int) -> _F64:
    out = np.full_like(t, p[0])
    for k in range(n):
        a, b, al, w = p[1 + 4 * k : 5 + 4 * k]
        out = out + np.exp(-al * t) * (a * np.cos(w * t) + b * np.sin(w * t))
    return out


def _jac(p: _F64, t: _F64, n: int) -> _F64:
    J = np.empty((t.size, p.size))
    J[:, 0] = 1.0
    for k in range(n):
        a, b, al, w = p[1 + 4 * k : 5 + 4 * k]
        e, c, s = np.exp(-al * t), np.cos(w * t), np.sin(w * t)
        J[:, 1 + 4 * k] = e * c
        J[:, 2 + 4 * k] = e * s
        J[:, 3 + 4 * k] = -t * e * (a * c + b * s)
        J[:, 4 + 4 * k] = t * e * (-a * s + b * c)
    return J


def _rms_amp(block: _F64, t: _F64) -> float:
    return math.hypot(block[0], block[1]) * math.sqrt(float(np.mean(np.exp(-2 * block[2] * t))))


def residual_inflation(r: _F64) -> float:
    """Variance inflation (1 + rho) / (1 - rho) of residuals with lag-1 autocorrelation rho [1].

    The Jacobian covariance assumes white residuals; the residual of a
    nonlinear ringing fitted by damped sinusoids is mostly model error
    (harmonics, a slowly drifting frequency), correlated from sample to sample,
    and then understates the error by sqrt of this factor (the AR(1)
    effective-sample-size correction; rho clipped to [0, 0.99]). 1 for white
    noise.
    """
    if r.size < 3:
        return 1.0
    rc = r - r.mean()
    den = float(rc @ rc)
    rho = float(rc[:-1] @ rc[1:]) / den if den > 0 else 0.0
    rho = min(max(rho, 0.0), 0.99)
    return (1.0 + rho) / (1.0 - rho)


def _add_separated(
    poles: list[tuple[float, float]], seeds: list[tuple[float, float]], max_modes: int
) -> list[tuple[float, float]]:
    """Append to ``poles`` the seeds (alpha, omega) separated from it; return the unused ones.

    Heuristic: a pencil pole within SEPARATION of the frequency of a larger one
    is not another mode of this chain (its modes are >= 3x apart) but the
    amplitude-dependent (nonlinear) distortion of that mode; fitting it as a
    second sinusoid beats against the first and biases its decay.
    """
    rest = []
    for k, (al, w) in enumerate(seeds):
        if len(poles) == max_modes:
            rest.extend(seeds[k:])
            break
        if all(abs(w - w2) > SEPARATION * w2 for _, w2 in poles):
            poles.append((al, w))
    return rest


def _collapsed_pair(p: _F64, n: int) -> tuple[int, int] | None:
    """Two fitted modes closer in frequency than SEPARATION, or None."""
    ws = [float(p[4 + 4 * k]) for k in range(n)]
    for j in range(n):
        for k in range(j + 1, n):
            if abs(ws[j] - ws[k]) <= SEPARATION * max(ws[j], ws[k]):
                return j, k
    return None


def _lm_fit(t: _F64, y: _F64, poles: list[tuple[float, float]]) -> _F64:
    """Levenberg-Marquardt fit of offset + damped sinusoids seeded at ``poles`` (alpha, omega)."""
    cols = [np.ones_like(t)]
    for al, w in poles:
        e = np.exp(-al * t)
        cols += [e * np.cos(w * t), e * np.sin(w * t)]
    coef, *_ = np.linalg.lstsq(np.column_stack(cols), y, rcond=None)
    p0 = [coef[0]]
    for k, (al, w) in enumerate(poles):
        p0 += [coef[1 + 2 * k], coef[2 + 2 * k], al, w]
    n = len(poles)
    # a wandering step may overflow exp(-alpha t): non-finite, refused below
    with np.errstate(over="ignore", invalid="ignore"):
        res = least_squares(
            lambda p: _model(p, t, n) - y,
            np.asarray(p0, dtype=float),
            jac=lambda p: _jac(p, t, n),
            method="lm",
            xtol=1e-12,
            ftol=1e-12,
            max_nfev=2000,
        )
    p = np.asarray(res.x, dtype=float)
    if not np.all(np.isfinite(p)):
        raise IdentificationError("free-decay fit diverged (non-finite parameters)")
    if res.status == 0:
        # stopped by the evaluation limit: the point it reached is not a fit
        raise IdentificationError(
            f"free-decay fit did not converge: {res.nfev} evaluations, stopped by the "
            f"evaluation limit ({n} modes on {t.size} samples)"
        )
    return p


def fit_modes_once(
    t: _F64, y: _F64, max_modes: int, pencil_order: int
) -> tuple[_F64, int, int, _F64, float]:
    """One NLS fit: (p, n_modes, index of the reported mode, its 4x4 covariance, rmse)."""
    dt = float(t[1] - t[0])
    modes = pencil_modes(t, y, dt, pencil_order)
    if not modes:
        raise IdentificationError(
            f"no oscillation in the free decay: the matrix pencil finds no complex pole pair "
            f"({t.size} samples, {t[-1] - t[0]:.3f} s)"
        )
    seeds = [(float(al), float(w)) for al, w, _ in modes]
    poles: list[tuple[float, float]] = []
    rest = _add_separated(poles, seeds, max_modes)
    p = _lm_fit(t, y, poles)
    # the same heuristic after the fit: the optimiser can pull a far seed onto
    # the first mode's frequency, where it absorbs the (non-exponential)
    # envelope of a nonlinear decay; drop the smaller of such a pair, seed the
    # next separated pencil pole instead (if any) and refit
    for _ in range(len(seeds)):
        pair = _collapsed_pair(p, len(poles))
        if pair is None:
            break
        amps_fit = [_rms_amp(p[1 + 4 * k : 5 + 4 * k], t) for k in pair]
        poles.pop(pair[int(np.argmin(amps_fit))])
        rest = _add_separated(poles, rest, max_modes)
        p = _lm_fit(t, y, poles)
    n = len(poles)
    blocks = [p[1 + 4 * k : 5 + 4 * k] for k in range(n)]
    amps = [_rms_amp(b, t) for b in blocks]
    big = max(amps)
    t_rec = float(t[-1] - t[0])
    # the reported mode: the slowest oscillation that is large enough and has
    # at least MIN_CYCLES in the record (a slower "mode" is drift)
    cands = [
        k
        for k in range(n)
        if amps[k] >= MIN_REL_AMPLITUDE * big and blocks[k][3] * t_rec >= 2 * math.pi * MIN_CYCLES
    ]
    if not cands:
        raise IdentificationError(
            f"free decay too short: no mode completes {MIN_CYCLES} cycle in {t_rec:.3f} s"
        )
    i = min(cands, key=lambda k: blocks[k][3])
    r = _model(p, t, n) - y
    dof = max(t.size - p.size, 1)
    s2 = float(r @ r) / dof * residual_inflation(r)
    J = _jac(p, t, n)
    try:
        cov = s2 * np.linalg.inv(J.T @ J)
    except np.linalg.LinAlgError:
        cov = np.full((p.size, p.size), np.nan)
    sl = slice(1 + 4 * i, 5 + 4 * i)
    return p, n, i, np.asarray(cov[sl, sl], dtype=np.float64), math.sqrt(float(np.mean(r**2)))


def mode_stderrs(al: float, w: float, cov4: _F64) -> tuple[float, float, float]:
    """Delta-method standard errors of (zeta, omega_d, omega_n) from a mode's 4x4 covariance."""
    wn = math.hypot(al, w)
    gz = np.array([0, 0, w**2 / wn**3, -al * w / wn**3])
    gn = np.array([0, 0, al / wn, w / wn])
    return (
        math.sqrt(max(float(gz @ cov4 @ gz), 0.0)),
        math.sqrt(max(float(cov4[3, 3]), 0.0)),
        math.sqrt(max(float(gn @ cov4 @ gn), 0.0)),
    )


def fit_free_modes(
    t: Any, y: Any, *, max_modes: int = 2, pencil_order: int = 10
) -> list[tuple[float, float, float, float]]:
    """Every fitted mode of a free-decay record, slowest first: (alpha [1/s], omega_d [rad/s],
    a [m], b [m]) with y ~ c0 + sum exp(-alpha t) (a cos(omega_d t) + b sin(omega_d t)), t from
    the record start [s]. The fit of :func:`fit_free_decay` without its window variants."""
    tt = np.asarray(t, dtype=float)
    yy = np.asarray(y, dtype=float)
    p, n, _, _, _ = fit_modes_once(tt - tt[0], yy, max_modes, pencil_order)
    blocks = [tuple(float(v) for v in p[1 + 4 * k : 5 + 4 * k]) for k in range(n)]
    return sorted(((b[2], b[3], b[0], b[1]) for b in blocks), key=lambda m: m[1])


def fit_decay_mode(
    t: Any, d: Any, *, max_modes: int = 2, pencil_order: int = 10
) -> tuple[float, float, float, float]:
    """The reported mode of one free-decay fit (no window variants, no tail).

    Parameters
    ----------
    t : array_like, shape (N,)
        Time [s] from the record start, uniform, strictly increasing.
    d : array_like, shape (N,)
        The fitted coordinate (e.g. :func:`free_signal`'s bend angle [rad]).
    max_modes, pencil_order : int
        As in :func:`fit_free_decay`.

    Returns
    -------
    tuple of 4 floats
        (alpha [1/s], omega_d [rad/s], amplitude at the record start [unit of
        d], Jacobian standard error of zeta [-]).
    """
    tt = np.asarray(t, dtype=float).ravel()
    dd = np.asarray(d, dtype=float).ravel()
    p, _n, i, cov4, _ = fit_modes_once(tt - tt[0], dd, max_modes, pencil_order)
    a, b, al, w = (float(v) for v in p[1 + 4 * i : 5 + 4 * i])
    return al, w, math.hypot(a, b), mode_stderrs(al, w, cov4)[0]
