"""The few scipy.signal routines the analysis needs, in numpy (start-up cost).

``import scipy.signal`` costs about 1 s of CPU time (it imports scipy.stats
and every filter design module), more than the whole analysis of a take; the
analysis path (``flycast analyze``) needs only these four, which follow
scipy's algorithms step by step so that the results agree with scipy's to
rounding (tests/test_filters.py compares them):

* :func:`savgol_filter_interp`: ``scipy.signal.savgol_filter(..., mode="interp")``;
* :func:`find_peaks_prominence`: the indices of ``scipy.signal.find_peaks(x, prominence=p)``;
* :func:`butter_lowpass_sos`: ``scipy.signal.butter(N, f, fs=fs, output="sos")``;
* :func:`sosfiltfilt`: ``scipy.signal.sosfiltfilt(sos, x, axis=0)`` (odd padding).

The recursive filter runs as a banded triangular solve (LAPACK ``dtbtrs``,
from scipy.linalg, which the identification imports anyway): the same
recursion as ``sosfilt``, without a Python loop over samples.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray


def savgol_filter_interp(
    x: ArrayLike, window_length: int, polyorder: int, deriv: int = 0, delta: float = 1.0
) -> NDArray[np.float64]:
    """Savitzky-Golay filter of a 1-D record, edges by polynomial fits (scipy's ``interp``).

    Parameters
    ----------
    x : array_like, shape (N,)
        Uniformly sampled record [any unit].
    window_length : int
        Odd window length [samples], ``polyorder < window_length <= N``.
    polyorder : int
        Degree of the local polynomial.
    deriv : int
        Derivative order (0: smoothing).
    delta : float
        Sample interval [s] (or the unit of the abscissa); the result is in
        [unit of x / unit of delta ** deriv].
    """
    xx = np.asarray(x, dtype=float)
    n = xx.size
    if window_length % 2 != 1 or not polyorder < window_length <= n:
        raise ValueError(
            f"savgol: need an odd window {window_length} with polyorder {polyorder} < window "
            f"<= {n} samples"
        )
    half = window_length // 2
    # the least-squares weights of the derivative at the window centre (savgol_coeffs, "dot")
    z = np.arange(-half, window_length - half, dtype=float)
    A = z ** np.arange(polyorder + 1).reshape(-1, 1)
    rhs = np.zeros(polyorder + 1)
    rhs[deriv] = math.factorial(deriv) / delta**deriv
    coeffs, *_ = np.linalg.lstsq(A, rhs, rcond=None)
    y = np.empty(n)
    y[half : n - half] = np.lib.stride_tricks.sliding_window_view(xx, window_length) @ coeffs
    # the first and last half-windows: a polynomial fitted to the first/last whole window
    pos = np.arange(window_length, dtype=float)
    for start, lo, hi in ((0, 0, half), (n - window_length, n - half, n)):
        p = np.polyfit(pos, xx[start : start + window_length], polyorder)
        if deriv > 0:
            p = np.polyder(p, deriv)
        y[lo:hi] = np.polyval(p, np.arange(lo - start, hi - start, dtype=float)) / delta**deriv
    return y


def find_peaks_prominence(x: ArrayLike, prominence: float) -> NDArray[np.intp]:
    """Indices of the local maxima of ``x`` whose topographic prominence is >= ``prominence``.

    As ``scipy.signal.find_peaks(x, prominence=prominence)[0]``: a flat peak
    (a plateau of equal samples) is reported at its middle sample (rounded
    down); the first and last samples are never peaks; the prominence of a
    peak is its height above the higher of the two lowest points between it
    and the nearest higher sample on each side (or the record's end).

    Parameters
    ----------
    x : array_like, shape (N,)
        Finite record [any unit].
    prominence : float
        Smallest prominence kept [unit of x].
    """
    xx = np.asarray(x, dtype=float).ravel()
    n = xx.size
    if n < 3:
        return np.zeros(0, dtype=np.intp)
    # runs of equal samples: a peak is a run higher than both neighbouring runs
    new_run = np.concatenate([[True], xx[1:] != xx[:-1]])
    starts = np.flatnonzero(new_run)
    ends = np.concatenate([starts[1:] - 1, [n - 1]])
    v = xx[starts]
    k = np.flatnonzero((v[1:-1] > v[:-2]) & (v[1:-1] > v[2:])) + 1
    peaks = (starts[k] + ends[k]) // 2
    if peaks.size == 0:
        return peaks.astype(np.intp)
    # nearest strictly higher sample on each side (a monotonic stack, O(N))
    left = _nearest_higher(xx, peaks)
    right = n - 1 - _nearest_higher(xx[::-1], (n - 1 - peaks)[::-1])[::-1]
    # lowest sample between it and the peak (both sides include the peak itself)
    ext = np.concatenate([xx, [np.inf]])
    left_min = np.minimum.reduceat(ext, np.ravel(np.column_stack([left + 1, peaks + 1])))[::2]
    right_min = np.minimum.reduceat(ext, np.ravel(np.column_stack([peaks, right])))[::2]
    prom = xx[peaks] - np.maximum(left_min, right_min)
    return peaks[prom >= prominence].astype(np.intp)


def _nearest_higher(x: NDArray[np.float64], idx: NDArray[np.intp]) -> NDArray[np.intp]:
    """For each index in ``idx`` (increasing): the last earlier index with a larger value, or -1."""
    vals = x.tolist()
    want = set(idx.tolist())
    out: dict[int, int] = {}
    stack: list[int] = []  # indices with non-increasing values
    for i, xi in enumerate(vals):
        while stack and vals[stack[-1]] <= xi:
            stack.pop()
        if i in want:
            out[i] = stack[-1] if stack else -1
        stack.append(i)
    return np.asarray([out[i] for i in idx.tolist()], dtype=np.intp)


def butter_lowpass_sos(order: int, cutoff_hz: float, fs_hz: float) -> NDArray[np.float64]:
    """Digital Butterworth low-pass as second-order sections, shape (ceil(order/2), 6).

    The analogue prototype's poles, pre-warped to ``cutoff_hz`` and mapped by
    the bilinear transform (scipy's ``butter``); each section ``b0 b1 b2 1 a1
    a2`` holds a conjugate pole pair (a real pole for an odd order) and the
    zeros at z = -1; the first section carries the gain (unity at DC), and the
    sections are ordered with the poles nearest the unit circle last.

    Parameters
    ----------
    order : int
        Filter order (>= 1).
    cutoff_hz : float
        -3 dB frequency [Hz], ``0 < cutoff_hz < fs_hz / 2``.
    fs_hz : float
        Sample rate [Hz].
    """
    if order < 1 or not 0 < cutoff_hz < fs_hz / 2:
        raise ValueError(f"butter: need order >= 1 and 0 < {cutoff_hz} < {fs_hz / 2} Hz")
    m = np.arange(-order + 1, order, 2)
    p_analog = -np.exp(1j * np.pi * m / (2 * order))
    fs2 = 4.0  # scipy's bilinear transform at fs = 2 on the normalised frequency
    warped = fs2 * math.tan(math.pi * cutoff_hz / fs_hz)
    p_analog = warped * p_analog
    p = (fs2 + p_analog) / (fs2 - p_analog)
    gain = float(np.real(warped**order / np.prod(fs2 - p_analog)))
    upper = p[p.imag > 1e-12 * np.abs(p)]
    real = p[np.abs(p.imag) <= 1e-12 * np.abs(p)].real
    sections = []
    for q in upper:
        sections.append((abs(q), [1.0, 2.0, 1.0, 1.0, -2.0 * q.real, abs(q) ** 2]))
    for r in real:
        sections.append((abs(r), [1.0, 1.0, 0.0, 1.0, -float(r), 0.0]))
    sections.sort(key=lambda s: s[0])
    sos = np.array([s[1] for s in sections], dtype=float)
    sos[0, :3] *= gain
    return sos


def _sosfilt_zi(sos: NDArray[np.float64]) -> NDArray[np.float64]:
    """Initial states (DF-II transposed) for a step response at steady state, per unit input."""
    zi = np.empty((sos.shape[0], 2))
    scale = 1.0
    for k, (b0, b1, b2, _, a1, a2) in enumerate(sos):
        # (I - A) zi = B for the companion matrix of [1, a1, a2] (lfilter_zi)
        m = np.array([[1.0 + a1, -1.0], [a2, 1.0]])
        zi[k] = scale * np.linalg.solve(m, np.array([b1 - a1 * b0, b2 - a2 * b0]))
        scale *= (b0 + b1 + b2) / (1.0 + a1 + a2)
    return zi


def _sosfilt(
    sos: NDArray[np.float64], x: NDArray[np.float64], zi: NDArray[np.float64]
) -> NDArray[np.float64]:
    """``scipy.signal.sosfilt`` along axis 0 with initial states ``zi`` (sections, 2, channels)."""
    from scipy.linalg.lapack import dtbtrs

    y = x
    n = x.shape[0]
    for k, (b0, b1, b2, _, a1, a2) in enumerate(sos):
        # y[i] + a1 y[i-1] + a2 y[i-2] = b0 x[i] + b1 x[i-1] + b2 x[i-2] (+ the initial states)
        rhs = b0 * y
        rhs[1:] += b1 * y[:-1]
        rhs[2:] += b2 * y[:-2]
        rhs[0] += zi[k, 0]
        rhs[1] += zi[k, 1]
        ab = np.empty((3, n))
        ab[0], ab[1], ab[2] = 1.0, a1, a2
        y, info = dtbtrs(ab, rhs, uplo="L")
        if info != 0:  # pragma: no cover - the diagonal is 1
            raise ValueError(f"sosfilt: LAPACK dtbtrs info {info}")
    return np.asarray(y)


def sosfiltfilt(sos: NDArray[np.float64], x: ArrayLike) -> NDArray[np.float64]:
    """Zero-phase filtering along axis 0: forward, then backward, odd extension at both ends.

    As ``scipy.signal.sosfiltfilt(sos, x, axis=0)`` with its default padding
    (``padtype="odd"``, ``padlen = 3 (2 n_sections + 1)`` less the trailing
    zero coefficients).

    Parameters
    ----------
    sos : ndarray, shape (n_sections, 6)
        Second-order sections (``a0 = 1``).
    x : array_like, shape (N,) or (N, channels)
        Record, ``N > padlen`` [any unit].
    """
    xx = np.asarray(x, dtype=float)
    one_d = xx.ndim == 1
    xx = xx[:, None] if one_d else xx
    n_zero = min(int(np.sum(sos[:, 2] == 0)), int(np.sum(sos[:, 5] == 0)))
    pad = 3 * (2 * sos.shape[0] + 1 - n_zero)
    if xx.shape[0] <= pad:
        raise ValueError(f"sosfiltfilt: {xx.shape[0]} samples, need more than {pad}")
    ext = np.concatenate(
        [2 * xx[0] - xx[pad:0:-1], xx, 2 * xx[-1] - xx[-2 : -(pad + 2) : -1]], axis=0
    )
    zi = _sosfilt_zi(sos)[:, :, None]
    y = _sosfilt(sos, ext, zi * ext[0])
    y = _sosfilt(sos, np.ascontiguousarray(y[::-1]), zi * y[-1])[::-1]
    out = np.ascontiguousarray(y[pad:-pad])
    return out[:, 0] if one_d else out
