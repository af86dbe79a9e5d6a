"""The estimators behind :func:`flycast_analysis.analysis.fit_second_order`.

The free-response model of :mod:`flycast_analysis.analysis`,

    y(t) = c0 + c1 t + sum_k exp(-alpha_k t) (a_k cos(omega_k t) + b_k sin(omega_k t)),

with its parameter vector p = (c0, c1, a_1, b_1, alpha_1, omega_1, ...), its
Jacobian and the linear least squares of the amplitudes for fixed poles; and
the three ways to estimate it: the matrix pencil (Hua & Sarkar 1990), the
nonlinear least squares seeded by it, and the paper's reading of the waveform
(extrema spacing and half-swing decrement). See the ``Methods`` section of
:mod:`flycast_analysis.analysis`.

References
----------
Y. Hua and T. K. Sarkar, "Matrix pencil method for estimating parameters of
exponentially damped/undamped sinusoids in noise", IEEE Trans. ASSP 38(5),
814-824, 1990.
"""

from __future__ import annotations

import math
import sys
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import leastsq

from ..errors import IdentificationError
from ._metrics import alternating_extrema


# ---------------------------------------------------------------- matrix pencil
def matrix_pencil(
    y: ArrayLike, dt_s: float, order: int = 6, pencil_frac: float = 1 / 3
) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
    """Poles and complex amplitudes of a sum of damped exponentials (Hua & Sarkar 1990).

    Parameters
    ----------
    y : array_like, shape (N,)
        Uniformly sampled record (finite) [any unit].
    dt_s : float
        Sample interval [s].
    order : int
        Model order M (number of exponentials; a damped sinusoid takes 2, an
        offset 1, a linear drift 2).
    pencil_frac : float
        Pencil parameter L = pencil_frac N (Hua & Sarkar: N/3 to N/2).

    Returns
    -------
    s : ndarray of complex
        Continuous-time poles s_i = ln(z_i) / dt [1/s] (Re = -alpha, Im = omega).
    r : ndarray of complex
        Complex amplitudes: y_k ~ sum_i r_i exp(s_i k dt) [unit of y].
    """
    x = np.asarray(y, dtype=float)
    n = x.size
    L = max(order, round(pencil_frac * n))
    if n - L < order or L < order:
        raise IdentificationError(f"matrix pencil: {n} samples are too few for order {order}")
    # Hankel data matrix, (N - L) x (L + 1)
    idx = np.arange(n - L)[:, None] + np.arange(L + 1)[None, :]
    Y = x[idx]
    _, sv, vh = np.linalg.svd(Y, full_matrices=False)
    m = int(min(order, np.sum(sv > sv[0] * 1e-12)))
    V = vh[:m, :].conj().T  # (L+1) x m
    V1, V2 = V[:-1, :], V[1:, :]
    z = np.linalg.eigvals(np.linalg.pinv(V1) @ V2)
    z = z[np.abs(z) > 1e-12]
    s = np.log(z.astype(complex)) / dt_s
    k = np.arange(n)
    Z = np.exp(np.outer(k * dt_s, s))
    r, *_ = np.linalg.lstsq(Z, x.astype(complex), rcond=None)
    return s, r


def pencil_modes(
    t: NDArray[np.float64], y: NDArray[np.float64], dt: float, order: int
) -> list[tuple[float, float, float]]:
    """(alpha [1/s], omega_d [rad/s], amplitude) of the oscillatory pencil pairs, largest first."""
    s, r = matrix_pencil(y - y.mean(), dt, order=order)
    t_rec = t[-1] - t[0]
    nyq = math.pi / dt
    modes = []
    for si, ri in zip(s, r, strict=True):
        w = si.imag
        # An oscillation needs >= a quarter cycle in the record to be told from drift.
        if w <= 0 or w * t_rec < math.pi / 2 or w > 0.9 * nyq:
            continue
        # RMS of the real mode 2|r| e^{-alpha t} over the record, so that a
        # fast-decaying spurious pole with a large r does not win
        al = -si.real
        decay = np.exp(-2 * al * (t - t[0]))
        amp = 2 * abs(ri) * math.sqrt(float(np.mean(decay)))
        modes.append((-si.real, w, amp))
    modes.sort(key=lambda m: -m[2])
    return modes


# ------------------------------------------------------------------- model
def _mode_terms(
    p: NDArray[np.float64], t: NDArray[np.float64], n_modes: int
) -> tuple[NDArray[np.float64], ...]:
    """exp(-alpha_k t), cos(omega_k t), sin(omega_k t) of all modes, each (n_modes, N).

    The same elementwise products as a per-mode loop (so the same values to
    the bit), evaluated for all modes at once.
    """
    # a copy: the terms are cached across calls, and a caller (MINPACK) may
    # reuse the buffer of p for the next point
    blk = p[2 : 2 + 4 * n_modes].reshape(n_modes, 4).copy()
    a, b = blk[:, 0:1], blk[:, 1:2]
    al, w = blk[:, 2:3], blk[:, 3:4]
    e = np.exp(-al * t)
    wt = w * t
    return a, b, e, np.cos(wt), np.sin(wt)


def _model_from_terms(
    p: NDArray[np.float64], t: NDArray[np.float64], terms: tuple[NDArray[np.float64], ...]
) -> NDArray[np.float64]:
    a, b, e, c, s = terms
    osc = e * (a * c + b * s)
    out = p[0] + p[1] * t
    for row in osc:  # summed mode by mode, in the order of the parameter vector
        out = out + row
    return out


def _jacobian_t_from_terms(
    p: NDArray[np.float64], t: NDArray[np.float64], terms: tuple[NDArray[np.float64], ...]
) -> NDArray[np.float64]:
    """Transposed Jacobian, (p.size, N), rows in the order of p."""
    a, b, e, c, s = terms
    n_modes = e.shape[0]
    JT = np.empty((p.size, t.size))
    JT[0] = 1.0
    JT[1] = t
    blk = JT[2 : 2 + 4 * n_modes].reshape(n_modes, 4, t.size)
    et = e * t
    blk[:, 0] = e * c
    blk[:, 1] = e * s
    blk[:, 2] = (-t * e) * (a * c + b * s)
    blk[:, 3] = et * (-a * s + b * c)
    return JT


def modes_model(
    p: NDArray[np.float64], t: NDArray[np.float64], n_modes: int
) -> NDArray[np.float64]:
    """The model y(t) [m] for the parameter vector p at the times t [s]."""
    return _model_from_terms(p, t, _mode_terms(p, t, n_modes))


def modes_jacobian(
    p: NDArray[np.float64], t: NDArray[np.float64], n_modes: int
) -> NDArray[np.float64]:
    """dy/dp of :func:`modes_model`, (N, p.size)."""
    return _jacobian_t_from_terms(p, t, _mode_terms(p, t, n_modes)).T


def linear_amplitudes(
    t: NDArray[np.float64], y: NDArray[np.float64], poles: list[tuple[float, float]]
) -> NDArray[np.float64]:
    """Parameter vector with c0, c1, a_k, b_k by linear least squares for fixed poles."""
    cols = [np.ones_like(t), t]
    for al, w in poles:
        e = np.exp(-al * t)
        cols += [e * np.cos(w * t), e * np.sin(w * t)]
    A = np.column_stack(cols)
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    p = [coef[0], coef[1]]
    for k, (al, w) in enumerate(poles):
        p += [coef[2 + 2 * k], coef[3 + 2 * k], al, w]
    return np.asarray(p, dtype=float)


# ------------------------------------------------------ nonlinear least squares
def nls_modes(
    t: NDArray[np.float64], y: NDArray[np.float64], p0: NDArray[np.float64], n_modes: int
) -> NDArray[np.float64]:
    """Levenberg-Marquardt fit of the modes model from the start p0.

    MINPACK's ``lmder`` through :func:`scipy.optimize.leastsq`, with the
    arguments ``least_squares(method="lm", x_scale=...)`` passes it (diag =
    1 / x_scale, factor 100), without that wrapper's per-call overhead. The
    exponentials and sinusoids of the last residual are reused by the
    Jacobian at the same point (lmder asks for the Jacobian at the point it
    just evaluated), and the rest of both is compiled
    (:mod:`._sysid_kernels`, bitwise the same values as
    :func:`modes_model` and :func:`modes_jacobian`).

    Raises
    ------
    IdentificationError
        The fit diverged (non-finite parameters) or did not converge within
        2000 evaluations (MINPACK's ``info`` 5): the point it stopped at is
        not an estimate.
    """
    scale = np.maximum(np.abs(p0), 1e-6)
    cache: dict[str, Any] = {"key": None, "terms": None}

    def terms(p: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
        key = p.tobytes()  # exact: the same bits, the same point
        if key != cache["key"]:
            cache["key"] = key
            cache["terms"] = _mode_terms(p, t, n_modes)
        return cache["terms"]  # type: ignore[no-any-return]

    def fun(p: NDArray[np.float64]) -> NDArray[np.float64]:
        return _model_from_terms(p, t, terms(p)) - y

    def jac(p: NDArray[np.float64]) -> NDArray[np.float64]:
        return _jacobian_t_from_terms(p, t, terms(p))

    if "numba" in sys.modules:
        # The compiled kernels where numba is loaded already (the simulator's
        # processes: studies, sweeps); elsewhere (a one-shot `flycast analyze`)
        # loading numba and the kernels would cost more than it saves. The
        # values are the same to the bit either way.
        from ._sysid_kernels import jacobian_t_kernel, residual_kernel

        t = np.ascontiguousarray(t, dtype=float)
        y = np.ascontiguousarray(y, dtype=float)

        def fun(p: NDArray[np.float64]) -> NDArray[np.float64]:
            a, b, e, c, s = terms(p)
            return residual_kernel(p, t, y, a[:, 0], b[:, 0], e, c, s)  # type: ignore[no-any-return]

        def jac(p: NDArray[np.float64]) -> NDArray[np.float64]:
            a, b, e, c, s = terms(p)
            return jacobian_t_kernel(p.size, t, a[:, 0], b[:, 0], e, c, s)  # type: ignore[no-any-return]

    if p0.size > t.size:
        raise IdentificationError(
            f"nonlinear least squares: {t.size} samples are too few for {p0.size} parameters"
        )
    p_start = np.array(p0, dtype=float)
    if not np.all(np.isfinite(fun(p_start))):
        # the check (and message) of least_squares, which this replaces
        raise ValueError("Residuals are not finite in the initial point.")
    x, _, info, message, status = leastsq(
        fun,
        p_start,
        Dfun=jac,
        full_output=True,
        col_deriv=True,
        ftol=1e-12,
        xtol=1e-12,
        gtol=1e-12,
        maxfev=2000,
        factor=100.0,
        diag=1.0 / scale,
    )
    if not np.all(np.isfinite(x)):
        raise IdentificationError("nonlinear least squares diverged (non-finite parameters)")
    if status not in _CONVERGED:
        # The point where MINPACK gave up is not a fit: in the records where
        # this happens (the sweep's poor cells) a mode has grown to metres or
        # hundreds of metres, cancelled by the drift terms and the other
        # modes, so omega_n and zeta mean nothing.
        why = "the evaluation limit" if status == 5 else message.strip()
        raise IdentificationError(
            f"nonlinear least squares did not converge: {int(info['nfev'])} evaluations, "
            f"stopped by {why} ({n_modes} modes on {t.size} samples)"
        )
    return np.asarray(x, dtype=float)


#: MINPACK's ``info`` values of a converged fit: 1 to 4 the tolerances met, 6 to
#: 8 tolerances too small for further progress (converged to rounding); 5 is
#: the evaluation limit, 0 improper input.
_CONVERGED = frozenset({1, 2, 3, 4, 6, 7, 8})


def primary_first(p: NDArray[np.float64], t: NDArray[np.float64], n_modes: int) -> NDArray:
    """Reorder the fitted modes so the one with the largest RMS over the record comes first."""
    if n_modes == 1:
        return p
    blocks = [p[2 + 4 * k : 6 + 4 * k] for k in range(n_modes)]

    def rms(b: NDArray[np.float64]) -> float:
        return math.hypot(b[0], b[1]) * math.sqrt(float(np.mean(np.exp(-2 * b[2] * (t - t[0])))))

    blocks.sort(key=lambda b: -rms(b))
    return np.concatenate([p[:2], *blocks])


# ------------------------------------------------------------ the paper's method
def paper_estimate(
    t: NDArray[np.float64], y: NDArray[np.float64]
) -> tuple[NDArray[np.float64], int, float, float]:
    """The paper's reading: period from extrema spacing, zeta from the half-swing decrement."""
    # Heuristic: a reader of the waveform sees the big swings, so only extrema
    # with a prominence >= 20 % of the record's range count.
    ext = alternating_extrema(y, 0.2)
    if ext.size < 3:
        raise IdentificationError(
            f"paper method needs >= 3 extrema (>= 1.25 cycles) in the record, found {ext.size}"
        )
    # refine each extremum by a parabola through its neighbours
    te, pe = [], []
    for i in ext:
        y0, y1, y2 = y[i - 1], y[i], y[i + 1]
        den = y0 - 2 * y1 + y2
        u = 0.5 * (y0 - y2) / den if den != 0 else 0.0
        te.append(t[i] + u * (t[1] - t[0]))
        pe.append(y1 - 0.25 * (y0 - y2) * u)
    te_a, pe_a = np.asarray(te), np.asarray(pe)
    half = np.diff(te_a)
    T_d = 2 * float(np.mean(half))
    w = 2 * math.pi / T_d
    h = np.abs(np.diff(pe_a))
    dec = 2 * np.log(h[:-1] / h[1:])  # per-cycle log decrement from each pair of half swings
    if np.any(~np.isfinite(dec)):
        raise IdentificationError("paper method: zero half-swing amplitude, no decay to read")
    delta = float(np.mean(dec))
    zeta = delta / math.sqrt(4 * math.pi**2 + delta**2)
    wn = w / math.sqrt(1 - zeta**2) if abs(zeta) < 1 else math.nan
    al = zeta * wn
    w_se = (
        2 * math.pi / T_d**2 * 2 * float(np.std(half, ddof=1)) / math.sqrt(half.size)
        if half.size > 1
        else math.nan
    )
    z_se = (
        float(np.std(dec, ddof=1)) / math.sqrt(dec.size) / (2 * math.pi)
        if dec.size > 1
        else math.nan
    )
    p = linear_amplitudes(t, y, [(al, w)])
    return p, 1, w_se, z_se
