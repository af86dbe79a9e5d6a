"""Residual-vibration metrics of a cast (Tables 2 and 3 of the paper).

Definitions (all over a window [t0, t0 + W], samples with t0 <= t <= t0 + W):

* **peak-to-peak** [m]: the largest Euclidean distance between two rod-tip
  positions (x, y) in the casting plane within the window, i.e. the diameter
  of the point set (exact: all pairs of a small set, else the antipodal pairs
  of its convex hull). The
  paper's figures mark these two points ("the two ends of the vibration after
  the RSP"). The window starts at the arm stop (the handle's smoothed angular
  speed stays below a threshold, :func:`flycast_analysis.analysis.detect_arm_stop`;
  fallback t_RSP + T) and lasts W = 1.2 s by default: the paper records 2 s
  from the start of a 0.8 s cast, 2.0 - 0.8 = 1.2 s (our reading). The same
  measure from the RSP is also reported.
* **deflection range** [m]: max - min of the tip's lag deflection from the
  handle axis (handle frame) within the window.
* **RMS** [m]: root mean square of that deflection about its window mean.
* **decay rate** [1/s]: the rate r of the exponential envelope A e^{-r t}
  fitted (least squares on log) to the half-swing amplitudes |p_{k+1} - p_k| / 2
  of successive extrema of the deflection in the window (NaN with fewer than
  two half swings); compare with the model's alpha = zeta omega_n.

NaN samples are excluded from every measure and counted in the result.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import DataQualityWarning, TrackError
from ._filters import find_peaks_prominence

#: Default window length [s]: 2 s recorded - 0.8 s cast (our reading of section 6).
WINDOW_S = 1.2
#: A window clipped by the record end is flagged (warning) only when it keeps
#: less than 1 - this fraction of W (heuristic: the largest swings come first,
#: so losing the tail barely changes the peak-to-peak); ``clipped`` is always set.
CLIP_TOLERANCE_FRAC = 0.1


@dataclass(frozen=True)
class PeakToPeak:
    """The residual-vibration peak-to-peak of the rod tip.

    Attributes
    ----------
    value_m : float
        Diameter of the tip positions in the window [m].
    t_start_s, t_end_s : float
        The window actually used (clipped to the record) [s].
    i_a, i_b : int
        Sample indices of the two end points (into the input arrays).
    point_a, point_b : tuple of float
        The two end points (x, y) [m].
    n_samples : int
        Finite samples in the window.
    n_nan : int
        NaN samples excluded from the window.
    clipped : bool
        The record ended before t_start + W.
    """

    value_m: float
    t_start_s: float
    t_end_s: float
    i_a: int
    i_b: int
    point_a: tuple[float, float]
    point_b: tuple[float, float]
    n_samples: int = 0
    n_nan: int = 0
    clipped: bool = False

    def to_dict(self) -> dict[str, Any]:
        """JSON-able plain types."""
        return {
            "value_m": self.value_m,
            "t_start_s": self.t_start_s,
            "t_end_s": self.t_end_s,
            "i_a": self.i_a,
            "i_b": self.i_b,
            "point_a": list(self.point_a),
            "point_b": list(self.point_b),
            "n_samples": self.n_samples,
            "n_nan": self.n_nan,
            "clipped": self.clipped,
        }


#: Hulls up to this many vertices are searched over all pairs (cheap, and the
#: reference the antipodal search is tested against).
_BRUTE_FORCE_HULL = 64
#: Point sets up to this size are searched over all pairs of points, without
#: a hull: a take's window (145 samples at 120 Hz, 433 at 360 Hz) costs
#: about 0.1-1 ms so (0.2 ms against the hull's 0.5 ms at 120 Hz), and the
#: hull's scipy.spatial is imported only where a large set needs it.
_BRUTE_FORCE_POINTS = 512


def _farthest_hull_pair(q: NDArray[np.float64]) -> tuple[int, int]:
    """Indices (a, b) of the farthest pair of a convex polygon's vertices (CCW order).

    Notes
    -----
    Rotating calipers (Shamos 1978), vectorised: the vertex farthest from the
    line of edge i is the one where the hull's edge direction passes
    theta_i + pi, found by a binary search in the edge angles (increasing
    counterclockwise); edge i's two ends are paired with it and, against
    round-off in the angles, with its two neighbours on each side. Every
    diameter pair is antipodal, so it is among these 10 h pairs. The squared
    distances are the same sums as the all-pairs search's, and ties go to
    the pair that search would return (the least lower index, then the
    least upper one), so the two agree exactly.
    """
    h = q.shape[0]
    if h <= _BRUTE_FORCE_HULL:
        d2 = np.sum((q[:, None, :] - q[None, :, :]) ** 2, axis=-1)
        a, b = np.unravel_index(int(np.argmax(d2)), d2.shape)
        return int(a), int(b)
    e = np.roll(q, -1, axis=0) - q  # edge i runs from vertex i to vertex i + 1
    th = np.unwrap(np.arctan2(e[:, 1], e[:, 0]))
    th2 = np.concatenate([th, th + 2 * np.pi])
    opp = np.searchsorted(th2, th + np.pi) % h
    ends = np.arange(h)
    cand = (opp[:, None] + np.arange(-2, 3)[None, :]) % h  # (h, 5)
    lo_end = np.repeat(ends, 5)
    ia = np.concatenate([lo_end, (lo_end + 1) % h])
    ib = np.concatenate([cand.ravel(), cand.ravel()])
    d2 = np.sum((q[ia] - q[ib]) ** 2, axis=-1)
    top = d2 == d2.max()
    lo, hi = np.minimum(ia[top], ib[top]), np.maximum(ia[top], ib[top])
    k = np.lexsort((hi, lo))[0]
    return int(lo[k]), int(hi[k])


def point_set_diameter(points: ArrayLike) -> tuple[float, int, int]:
    """Largest distance between two points of a 2-D set, exactly.

    Parameters
    ----------
    points : array_like, shape (N, 2)
        Finite points [m].

    Returns
    -------
    diameter : float
        [m] (0 for a single point).
    i, j : int
        Indices of the two points.

    Notes
    -----
    A set of at most :data:`_BRUTE_FORCE_POINTS` points is searched over all
    pairs. In a larger set the farthest pair lies on the convex hull
    (``scipy.spatial.ConvexHull``) and is an antipodal pair of it, so only the
    antipodal pairs of the hull vertices are compared (rotating calipers,
    O(h log h), h the hull size; all pairs for a small hull). A degenerate
    large set (all collinear) has no 2-D hull: then its two extremes along the
    principal direction are the farthest pair.
    """
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2:
        raise TrackError(f"points must have shape (N, 2), got {p.shape}")
    n = p.shape[0]
    if n == 0:
        raise TrackError("no points: the diameter of an empty set is undefined")
    if not np.all(np.isfinite(p)):
        raise TrackError("points must be finite (drop NaN samples first)")
    if n == 1:
        return 0.0, 0, 0
    if n <= _BRUTE_FORCE_POINTS:
        return _all_pairs_diameter(p)
    from scipy.spatial import ConvexHull, QhullError  # here: only large sets need the hull

    verts: NDArray[np.intp] | None = None
    try:
        verts = ConvexHull(p).vertices
    except QhullError:
        verts = None
    if verts is None:
        c = p - p.mean(axis=0)
        _, _, vt = np.linalg.svd(c, full_matrices=False)
        s = c @ vt[0]
        i, j = int(np.argmin(s)), int(np.argmax(s))
        return float(np.hypot(*(p[i] - p[j]))), min(i, j), max(i, j)
    q = p[verts]
    big = float(np.max(np.abs(q)))
    if big > 1e150:  # scale by a power of two (exact) so that the squares cannot overflow
        q = np.ldexp(q, -int(np.frexp(big)[1]))
    a, b = _farthest_hull_pair(q)
    i, j = int(verts[a]), int(verts[b])
    d = float(np.hypot(*(p[i] - p[j])))  # no overflow of the square for huge coordinates
    return d, min(i, j), max(i, j)


def _all_pairs_diameter(p: NDArray[np.float64]) -> tuple[float, int, int]:
    """:func:`point_set_diameter` by comparing every pair (finite points, at least two).

    The squared distances are the sums the hull search compares, so the
    farthest pair is the one it finds (on ties: the least lower index, then
    the least upper one: the first maximum of the symmetric matrix in row order).
    """
    q = p
    big = float(np.max(np.abs(q)))
    if big > 1e150:  # scale by a power of two (exact) so that the squares cannot overflow
        q = np.ldexp(q, -int(np.frexp(big)[1]))
    # dx*dx + dy*dy: the hull search's np.sum(diff ** 2, axis=-1) to the bit (a square is
    # x * x, a sum of two is a + b), without its (n, n, 2) temporary and short-axis reduction
    dx = q[:, 0:1] - q[:, 0]
    dy = q[:, 1:2] - q[:, 1]
    d2 = dx * dx
    d2 += dy * dy
    i, j = (int(k) for k in np.unravel_index(int(np.argmax(d2)), d2.shape))
    d = float(np.hypot(*(p[i] - p[j])))  # no overflow of the square for huge coordinates
    return d, min(i, j), max(i, j)


def _window(t: NDArray[np.float64], t_start_s: float, window_s: float) -> tuple[NDArray, bool]:
    if not window_s > 0:
        raise TrackError(f"window_s must be > 0, got {window_s!r}")
    t_end = t_start_s + window_s
    sel = (t >= t_start_s - 1e-12) & (t <= t_end + 1e-12)
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    clipped = bool(t.size and t[-1] < t_end - 0.5 * dt)
    return sel, clipped


def residual_peak_to_peak(
    tip_x: ArrayLike,
    tip_y: ArrayLike,
    t: ArrayLike,
    t_start_s: float,
    window_s: float = WINDOW_S,
) -> PeakToPeak:
    """Peak-to-peak of the rod tip: the diameter of its positions in [t_start, t_start + W].

    Parameters
    ----------
    tip_x, tip_y : array_like, shape (N,)
        Tip position in the casting plane [m] (NaN = missing).
    t : array_like, shape (N,)
        Time [s].
    t_start_s : float
        Window start (the arm stop, or the RSP) [s].
    window_s : float
        Window length W [s].

    Returns
    -------
    PeakToPeak

    Raises
    ------
    TrackError
        No finite tip sample in the window.

    Warns
    -----
    DataQualityWarning
        The record ends before 90 % of the window, or NaN samples were excluded.
    """
    tt = np.asarray(t, dtype=float).ravel()
    x = np.asarray(tip_x, dtype=float).ravel()
    y = np.asarray(tip_y, dtype=float).ravel()
    if not (tt.shape == x.shape == y.shape):
        raise TrackError(f"tip_x, tip_y and t differ in length: {x.size}, {y.size}, {tt.size}")
    sel, clipped = _window(tt, t_start_s, window_s)
    idx = np.nonzero(sel)[0]
    fin = idx[np.isfinite(x[idx]) & np.isfinite(y[idx])]
    n_nan = int(idx.size - fin.size)
    if fin.size == 0:
        raise TrackError(
            f"no finite tip sample in the window [{t_start_s:.4f}, {t_start_s + window_s:.4f}] s"
        )
    d, a, b = point_set_diameter(np.column_stack([x[fin], y[fin]]))
    ia, ib = int(fin[a]), int(fin[b])
    covered = (float(tt[-1]) - t_start_s) / window_s
    if clipped and covered < 1.0 - CLIP_TOLERANCE_FRAC:
        warnings.warn(
            f"peak-to-peak window clipped: the record ends at {tt[-1]:.4f} s, before "
            f"{t_start_s + window_s:.4f} s",
            DataQualityWarning,
            stacklevel=2,
        )
    if n_nan:
        warnings.warn(
            f"peak-to-peak: {n_nan} NaN tip samples excluded from the window",
            DataQualityWarning,
            stacklevel=2,
        )
    return PeakToPeak(
        value_m=d,
        t_start_s=float(t_start_s),
        t_end_s=float(min(t_start_s + window_s, tt[-1])),
        i_a=ia,
        i_b=ib,
        point_a=(float(x[ia]), float(y[ia])),
        point_b=(float(x[ib]), float(y[ib])),
        n_samples=int(fin.size),
        n_nan=n_nan,
        clipped=clipped,
    )


@dataclass(frozen=True)
class DeflectionStats:
    """Handle-frame deflection measures in a window.

    Attributes
    ----------
    range_m : float
        max - min of the deflection [m].
    rms_m : float
        RMS about the window mean [m].
    decay_rate_1_s : float
        Exponential envelope rate of the half-swing amplitudes [1/s] (NaN if < 2 swings).
    n_swings : int
        Half swings used for the decay rate.
    """

    range_m: float
    rms_m: float
    decay_rate_1_s: float
    n_swings: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-able plain types (NaN becomes None)."""
        r = self.decay_rate_1_s
        return {
            "range_m": self.range_m,
            "rms_m": self.rms_m,
            "decay_rate_1_s": r if math.isfinite(r) else None,
            "n_swings": self.n_swings,
        }


def deflection_stats(
    deflection_m: ArrayLike, t: ArrayLike, t_start_s: float, window_s: float = WINDOW_S
) -> DeflectionStats:
    """Range, RMS and decay envelope of the handle-frame tip deflection in a window.

    Parameters
    ----------
    deflection_m : array_like, shape (N,)
        Tip deflection from the handle axis [m] (NaN = missing).
    t : array_like, shape (N,)
        Time [s].
    t_start_s, window_s : float
        Window start and length [s].

    Returns
    -------
    DeflectionStats

    Raises
    ------
    TrackError
        No finite sample in the window.
    """
    tt = np.asarray(t, dtype=float).ravel()
    d = np.asarray(deflection_m, dtype=float).ravel()
    if tt.shape != d.shape:
        raise TrackError(f"deflection and t differ in length: {d.size} != {tt.size}")
    sel, _ = _window(tt, t_start_s, window_s)
    sel &= np.isfinite(d)
    if not sel.any():
        raise TrackError(
            f"no finite deflection sample in the window [{t_start_s:.4f}, "
            f"{t_start_s + window_s:.4f}] s"
        )
    dw, tw = d[sel], tt[sel]
    rng = float(dw.max() - dw.min())
    rms = float(np.sqrt(np.mean((dw - dw.mean()) ** 2)))
    rate, n_sw = decay_rate(tw, dw)
    return DeflectionStats(range_m=rng, rms_m=rms, decay_rate_1_s=rate, n_swings=n_sw)


def alternating_extrema(y: NDArray[np.float64], prominence_frac: float) -> NDArray[np.intp]:
    """Indices of the prominent extrema of ``y``, maxima and minima alternating.

    Heuristic (a reader of the waveform sees the big swings, not noise or the
    ripple of higher modes): an extremum counts only if its prominence is at
    least ``prominence_frac`` of the record's range; of two successive extrema
    of the same kind the more extreme one is kept.
    """
    prom = prominence_frac * float(np.ptp(y))
    i_max = find_peaks_prominence(y, prom)
    i_min = find_peaks_prominence(-y, prom)
    cand = sorted([(int(i), 1) for i in i_max] + [(int(i), -1) for i in i_min])
    kept: list[tuple[int, int]] = []
    for i, sgn in cand:
        if kept and kept[-1][1] == sgn:
            if sgn * y[i] > sgn * y[kept[-1][0]]:
                kept[-1] = (i, sgn)
            continue
        kept.append((i, sgn))
    return np.asarray([i for i, _ in kept], dtype=np.intp)


def decay_rate(t: NDArray[np.float64], y: NDArray[np.float64]) -> tuple[float, int]:
    """Exponential envelope rate from the half swings of successive extrema [1/s].

    Heuristic: extrema count only with a prominence >= 10 % of the record's
    range, and maxima/minima alternate (:func:`alternating_extrema`), so that
    measurement noise and small higher-mode ripple do not create swings.
    """
    if y.size < 5 or not np.ptp(y) > 0:
        return math.nan, 0
    ii = alternating_extrema(y, 0.1)
    if ii.size < 3:
        return math.nan, max(ii.size - 1, 0)
    half = 0.5 * np.abs(np.diff(y[ii]))
    tm = 0.5 * (t[ii[:-1]] + t[ii[1:]])
    slope = np.polyfit(tm, np.log(half), 1)[0]
    return float(-slope), int(half.size)
