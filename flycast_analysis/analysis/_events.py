"""Events of a cast: the rod straight position (RSP) and the arm stop.

RSP (paper sections 1 and 4.1): "the instant at which the elastic rod becomes
momentarily straight during the casting motion", after the rod has released
its elastic energy. We detect it as the first zero crossing of the bend angle
(chord angle minus handle angle) after the cast's maximum |bend|.

Arm stop: the start of the residual-vibration window of Tables 2 and 3, when
the handle no longer turns (its smoothed angular speed stays below a
threshold).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import EventNotFound
from ._filters import savgol_filter_interp

#: Default arm-stop threshold [rad/s]. With two handle markers 0.328 m apart
#: (J0-J1, Table 1) and 0.1 mm marker noise per axis, the handle angle noise is
#: sqrt(2) 1e-4 / 0.328 = 4.3e-4 rad; a Savitzky-Golay derivative over 0.1 s at
#: 120 Hz (13 samples, m = 6, sum k^2 = 182) has noise sd 4.3e-4 x 120 /
#: sqrt(182) = 3.8e-3 rad/s. 0.05 rad/s is 13 sd.
ARM_STOP_THRESHOLD_RAD_S = 0.05
#: Default smoothing span of the handle angular speed [s].
ARM_STOP_SMOOTH_S = 0.1
#: Default least maximum |bend| of a cast [rad] (3 deg).
MIN_BEND_RAD = math.radians(3.0)


@dataclass(frozen=True)
class RodStraightEvent:
    """The rod straight position.

    Attributes
    ----------
    t_s : float
        Time of the zero crossing of the bend, sub-frame [s].
    index : int
        Sample nearest to ``t_s``.
    confidence : float
        In [0, 1]: exp(-sigma_t / (dt / 2)) with sigma_t = sigma_bend / |d bend/dt|
        the timing uncertainty from the bend noise (sigma_bend from the 4th
        differences of the bend) and the crossing slope; 1 = timing noise far
        below half a frame.
    max_bend_t_s : float
        Time of the maximum |bend| before the RSP [s].
    max_bend_rad : float
        The bend there (signed) [rad].
    slope_rad_s : float
        d bend / dt at the crossing (least-squares line over 6 samples) [rad/s].
    """

    t_s: float
    index: int
    confidence: float
    max_bend_t_s: float
    max_bend_rad: float
    slope_rad_s: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-able plain types."""
        return {k: (v.item() if hasattr(v, "item") else v) for k, v in asdict(self).items()}


@dataclass(frozen=True)
class ArmStopEvent:
    """The arm stop (start of the residual-vibration window).

    Attributes
    ----------
    t_s : float
        Time of the stop [s].
    index : int
        Sample at (first at or after) ``t_s``.
    method : str
        "threshold" (speed test) or "fallback" (t_RSP + shaping interval).
    threshold_rad_s : float
        Angular-speed threshold used [rad/s].
    smooth_s : float
        Smoothing span of the speed [s].
    """

    t_s: float
    index: int
    method: str
    threshold_rad_s: float
    smooth_s: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-able plain types."""
        return {k: (v.item() if hasattr(v, "item") else v) for k, v in asdict(self).items()}


def wrap_angle(a: ArrayLike) -> NDArray[np.float64]:
    """Wrap angles to (-pi, pi] [rad]."""
    x = np.asarray(a, dtype=float)
    w = np.mod(x + math.pi, 2 * math.pi) - math.pi
    return np.where(w == -math.pi, math.pi, w)


def _check_series(t: ArrayLike, *ys: ArrayLike) -> tuple[NDArray[np.float64], ...]:
    tt = np.asarray(t, dtype=float).ravel()
    out = [tt]
    for y in ys:
        yy = np.asarray(y, dtype=float).ravel()
        if yy.shape != tt.shape:
            raise EventNotFound(f"series lengths differ: t has {tt.size}, got {yy.size}")
        out.append(yy)
    if tt.size < 4:
        raise EventNotFound(f"record too short: {tt.size} samples")
    if np.isinf(tt).any():
        raise EventNotFound("t must be finite (NaN marks a missing sample)")
    return tuple(out)


#: The stroke is where the handle turns at this fraction of its peak speed or
#: more (heuristic; see :func:`detect_rod_straight`).
STROKE_SPEED_FRAC = 0.5
#: Savitzky-Golay span of the handle speed used to find the stroke [s].
_STROKE_SMOOTH_S = 0.05


def detect_rod_straight(
    t: ArrayLike,
    handle_angle: ArrayLike,
    chord_angle: ArrayLike,
    *,
    min_bend_rad: float = MIN_BEND_RAD,
) -> RodStraightEvent:
    """Find the rod straight position: the bend's first zero crossing after its loading maximum.

    Parameters
    ----------
    t : array_like, shape (N,)
        Time [s], increasing.
    handle_angle : array_like, shape (N,)
        Direction of the handle axis [rad].
    chord_angle : array_like, shape (N,)
        Direction of the handle-butt-to-tip chord [rad].
    min_bend_rad : float
        The maximum |bend| must reach this, else there was no cast [rad].

    Returns
    -------
    RodStraightEvent

    Raises
    ------
    EventNotFound
        The maximum |bend| is below ``min_bend_rad``, or the bend never crosses
        zero after it (the rod never straightens).

    Notes
    -----
    bend = wrap(chord - handle) in (-pi, pi]. The maximum is that of the
    loading bend, -sign(handle rate) * bend (the rod lagging the handle), from
    the record start to the first straightening after the handle's peak
    angular speed in the stroke (the first run of samples turning at >= half
    the record's peak speed, so a faster correction after the RSP does not
    move it); with no net rotation, of |bend| over the record. NaN samples are
    skipped. The
    crossing time is the root of a cubic through the four finite samples
    around the sign change (linear interpolation when fewer are available or
    the cubic has no root in the bracket).
    """
    tt, h, c = _check_series(t, handle_angle, chord_angle)
    bend_all = wrap_angle(c - h)
    ok = np.isfinite(tt) & np.isfinite(bend_all)
    idx = np.nonzero(ok)[0]
    if idx.size < 4:
        raise EventNotFound(f"too few finite bend samples: {idx.size}")
    ts, b = tt[idx], bend_all[idx]
    k_max = _loading_max_index(ts, b, h[idx], min_bend_rad)
    b_max = float(b[k_max])
    if abs(b_max) < min_bend_rad:
        raise EventNotFound(
            f"no cast: maximum |bend| {math.degrees(abs(b_max)):.2f} deg is below "
            f"min_bend {math.degrees(min_bend_rad):.2f} deg"
        )
    sgn = math.copysign(1.0, b_max)
    after = sgn * b[k_max:]
    cross = np.nonzero(after <= 0)[0]
    if cross.size == 0:
        raise EventNotFound(
            f"the rod never straightens: the bend stays {'positive' if sgn > 0 else 'negative'} "
            f"after its maximum {math.degrees(b_max):.1f} deg at t = {ts[k_max]:.4f} s"
        )
    k1 = k_max + int(cross[0])  # first sample at or past zero
    k0 = k1 - 1
    t_rsp = _crossing_time(ts, b, k0, k1)
    slope = _crossing_slope(ts, b, k0, k1)
    confidence = _crossing_confidence(ts, b, slope)
    index = int(np.argmin(np.abs(np.where(np.isfinite(tt), tt, np.inf) - t_rsp)))
    return RodStraightEvent(
        t_s=t_rsp,
        index=index,
        confidence=confidence,
        max_bend_t_s=float(ts[k_max]),
        max_bend_rad=b_max,
        slope_rad_s=slope,
    )


#: Results that depend on the handle's motion alone, by the exact bytes of their
#: inputs. A study measures one trajectory on many rods (on the simulator the
#: handle's motion is prescribed: the same samples for every rod), and the
#: handle's smoothed speed is most of what finding the RSP and the arm stop costs.
_HANDLE_MEMO: dict[tuple[Any, ...], Any] = {}
#: Entries kept (a study's handful of trajectories in flight).
_HANDLE_MEMO_SIZE = 16


def _handle_memo(key: tuple[Any, ...], compute: Any) -> Any:
    """``compute()``, or its value for the same ``key`` (arrays as their bytes) computed before."""
    hit = _HANDLE_MEMO.get(key)
    if hit is None:
        hit = compute()
        if len(_HANDLE_MEMO) >= _HANDLE_MEMO_SIZE:
            _HANDLE_MEMO.pop(next(iter(_HANDLE_MEMO)))  # the oldest
        _HANDLE_MEMO[key] = hit
    return hit


def _read_only(a: NDArray[np.float64]) -> NDArray[np.float64]:
    a.setflags(write=False)  # shared by every caller of the memo
    return a


def _stroke(
    ts: NDArray[np.float64], hs: NDArray[np.float64], min_bend_rad: float
) -> tuple[int, int, int, float] | None:
    """The stroke of the handle angle ``hs`` [rad] at times ``ts`` [s]: (first, end, index of
    the peak speed, direction of the rotation), or None with no net rotation."""
    speed = np.abs(angular_speed(ts, hs, smooth_s=_STROKE_SMOOTH_S))
    peak = float(np.nanmax(speed)) if np.isfinite(speed).any() else 0.0
    rotation = float(np.unwrap(hs)[-1] - np.unwrap(hs)[0])
    if not (peak > 0 and abs(rotation) > min_bend_rad):
        return None
    # the stroke: the *first* run of samples turning at >= STROKE_SPEED_FRAC of the
    # peak speed (a correction after the RSP may turn the handle faster than the
    # cast did, e.g. the twin design's 60-110 deg wrist swing, but it comes later)
    fast = np.nan_to_num(speed, nan=0.0) >= STROKE_SPEED_FRAC * peak
    first = int(np.argmax(fast))
    slow_after = np.flatnonzero(~fast[first:])
    end = first + int(slow_after[0]) if slow_after.size else ts.size
    k_pk = first + int(np.argmax(speed[first:end]))
    direction = math.copysign(1.0, float(np.gradient(np.unwrap(hs), ts)[k_pk]))
    return first, end, k_pk, direction


def _loading_max_index(
    ts: NDArray[np.float64], b: NDArray[np.float64], hs: NDArray[np.float64], min_bend_rad: float
) -> int:
    """Index of the loading bend's maximum in finite samples (time ``ts`` [s], bend ``b`` [rad]).

    ``hs`` is the handle angle at those samples [rad]; with a net handle rotation
    of at most ``min_bend_rad`` [rad] the maximum is that of |bend| over the record.
    """
    # The bend that matters is the *loading* bend: the rod lags behind the
    # handle's rotation (chord - handle has the opposite sign of the rotation)
    # and builds up while the handle turns fast. After the RSP the stopping
    # handle lets the rod counter-flex and ring, often further than it loaded
    # (a hard stop whips the tip over), in both directions; a maximum over the
    # whole record would then pick the ringing and put the "RSP" after the arm
    # has stopped. So the loading phase is anchored at the handle's peak
    # angular speed within the stroke (where the rod lags; else at the largest
    # lag inside the stroke; the stroke is the first run of samples turning at
    # >= STROKE_SPEED_FRAC of the record's peak speed; heuristic), and the
    # maximum is taken from the record start up to the first straightening
    # after that anchor.
    key = ("stroke", ts.tobytes(), hs.tobytes(), float(min_bend_rad))
    stroke_of = _handle_memo(key, lambda: _stroke(ts, hs, min_bend_rad))
    if stroke_of is None:
        # no net rotation (e.g. a clamped-rod release): fall back to max |bend|
        return int(np.argmax(np.abs(b)))
    first, end, k_pk, direction = stroke_of
    stroke = np.arange(first, end)
    lag = -direction * b
    k_ref = k_pk
    if lag[k_pk] <= 0:
        k_ref = int(stroke[np.argmax(lag[stroke])])
    straight = np.flatnonzero(lag[k_ref:] <= 0)
    k_end = k_ref + int(straight[0]) if straight.size else ts.size
    return int(np.argmax(lag[: max(k_end, 1)]))


def _crossing_time(ts: NDArray[np.float64], b: NDArray[np.float64], k0: int, k1: int) -> float:
    """Zero-crossing time [s] of the bend ``b`` [rad] between samples ``k0`` and ``k1 = k0 + 1``.

    The root of a cubic through the four samples around the sign change, nearest
    the linear interpolation; the linear interpolation when the bracket is at an
    end of the record or the cubic has no root in it.
    """
    t_lin = ts[k0] + (ts[k1] - ts[k0]) * b[k0] / (b[k0] - b[k1]) if b[k0] != b[k1] else ts[k1]
    t_rsp = float(t_lin)
    lo, hi = k0 - 1, k1 + 1
    if lo >= 0 and hi < ts.size:
        tc = ts[lo : hi + 1] - ts[k0]
        coef = _polyfit(tc, b[lo : hi + 1], 3)
        if coef is not None:
            roots = np.roots(coef)
            span = ts[k1] - ts[k0]
            real = [
                r.real
                for r in roots
                if abs(r.imag) < 1e-12 * max(span, 1e-9) and 0 <= r.real <= span
            ]
            if real:
                t_rsp = float(ts[k0] + min(real, key=lambda r: abs(ts[k0] + r - t_lin)))
    return t_rsp


def _crossing_slope(ts: NDArray[np.float64], b: NDArray[np.float64], k0: int, k1: int) -> float:
    """Slope of the bend ``b`` [rad] at its zero crossing between ``k0`` and ``k1`` [rad/s]."""
    # slope from a least-squares line over up to 6 samples around the crossing,
    # so that one noisy sample does not fake a steep (confident) crossing
    lo6, hi6 = max(k0 - 2, 0), min(k1 + 3, ts.size)
    line = _polyfit(ts[lo6:hi6] - ts[k0], b[lo6:hi6], 1)
    if line is not None:
        return float(line[0])
    # the two samples of the bracket (the fit failed on extreme values)
    return float((b[k1] - b[k0]) / (ts[k1] - ts[k0]))


def _crossing_confidence(ts: NDArray[np.float64], b: NDArray[np.float64], slope: float) -> float:
    """Confidence in (0, 1] of the crossing time: exp(-sigma_t / (dt / 2)).

    sigma_t [s] is the bend's noise SD [rad] over ``|slope|`` [rad/s]; dt [s] is
    the median sample interval of ``ts`` [s].
    """
    dt = float(np.median(np.diff(ts)))
    sigma_b = _noise_sd(b)
    sigma_t = sigma_b / abs(slope) if slope != 0 else math.inf
    return float(math.exp(-sigma_t / (0.5 * dt)))


def _polyfit(x: NDArray[np.float64], y: NDArray[np.float64], deg: int) -> NDArray | None:
    """np.polyfit, or None when it fails or gives non-finite coefficients (extreme inputs)."""
    try:
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", np.exceptions.RankWarning)
            coef = np.polyfit(x, y, deg)
    except (np.linalg.LinAlgError, ValueError):
        return None
    return coef if np.all(np.isfinite(coef)) else None


def _noise_sd(x: NDArray[np.float64]) -> float:
    """White-noise sd from the 4th differences (robust: MAD); a 1-2 Hz signal at 120 Hz
    contributes (2 pi f dt)^4 ~ 1e-4 of its amplitude, so the estimate sees the noise."""
    if x.size < 6:
        return 0.0
    d4 = np.diff(x, 4)
    mad = float(np.median(np.abs(d4 - np.median(d4))))
    return mad / 0.6745 / math.sqrt(70.0)


def angular_speed(t: ArrayLike, angle: ArrayLike, *, smooth_s: float) -> NDArray[np.float64]:
    """Smoothed angular speed: a Savitzky-Golay (quadratic) derivative over ``smooth_s`` [rad/s].

    NaN samples are bridged by linear interpolation for the filter only, and
    are NaN in the output.
    """
    tt, a = _check_series(t, angle)
    ok = np.isfinite(a)
    if ok.sum() < 2:
        return np.full(tt.size, np.nan)
    dt = float(np.median(np.diff(tt)))
    af = np.interp(tt, tt[ok], a[ok])
    win = max(3, round(smooth_s / dt) | 1)
    win = min(win, tt.size - (1 - tt.size % 2))
    if win < 3:
        return np.where(ok, np.gradient(af, tt), np.nan)
    w = savgol_filter_interp(af, win, 2, deriv=1, delta=dt)
    return np.where(ok, w, np.nan)


def detect_arm_stop(
    t: ArrayLike,
    handle_angle: ArrayLike,
    *,
    after_t_s: float,
    threshold_rad_s: float = ARM_STOP_THRESHOLD_RAD_S,
    smooth_s: float = ARM_STOP_SMOOTH_S,
    hold_s: float | None = None,
    fallback_t_s: float | None = None,
) -> ArmStopEvent:
    """Find when the arm has stopped: the handle's smoothed angular speed stays below a threshold.

    Parameters
    ----------
    t : array_like, shape (N,)
        Time [s].
    handle_angle : array_like, shape (N,)
        Handle axis direction [rad] (NaN = occluded).
    after_t_s : float
        Search from this time on (e.g. the RSP) [s].
    threshold_rad_s : float
        Speed threshold [rad/s]. The default 0.05 rad/s is 13 x the noise sd
        (3.8e-3 rad/s) that 0.1 mm marker noise on two handle markers 0.328 m
        apart gives after the 0.1 s Savitzky-Golay derivative at 120 Hz.
    smooth_s : float
        Span of the Savitzky-Golay derivative [s].
    hold_s : float, optional
        The speed must stay below the threshold for this long [s]; None = until
        the end of the record.
    fallback_t_s : float, optional
        Used (method "fallback") when the test never passes, e.g. t_RSP + T [s].

    Returns
    -------
    ArmStopEvent

    Raises
    ------
    EventNotFound
        The test never passes and no fallback is given.
    """
    if not threshold_rad_s > 0:
        raise EventNotFound(f"threshold_rad_s must be > 0, got {threshold_rad_s!r}")
    if not smooth_s > 0:
        raise EventNotFound(f"smooth_s must be > 0, got {smooth_s!r}")
    tt, h = _check_series(t, handle_angle)
    key = ("speed", tt.tobytes(), h.tobytes(), float(smooth_s))
    w = _handle_memo(key, lambda: _read_only(np.abs(angular_speed(tt, h, smooth_s=smooth_s))))
    # NaN speed (occlusion) neither passes nor breaks the test
    fast = np.where(np.isfinite(w), w >= threshold_rad_s, False)
    cand = np.nonzero(tt >= after_t_s)[0]
    t_stop: float | None = None
    if cand.size:
        if hold_s is None:
            i_fast = np.nonzero(fast)[0]
            last = int(i_fast[-1]) if i_fast.size else -1
            start = max(int(cand[0]), last + 1)
            if start < tt.size and np.isfinite(w[start:]).any():
                t_stop = float(tt[start])
        else:
            # first candidate i with no fast sample in [t_i, t_i + hold_s]
            csum = np.concatenate([[0], np.cumsum(fast)])
            for i in cand:
                j = int(np.searchsorted(tt, tt[i] + hold_s, side="right"))
                if tt[-1] < tt[i] + hold_s:
                    break
                if csum[j] - csum[i] == 0 and np.isfinite(w[i:j]).any():
                    t_stop = float(tt[i])
                    break
    if t_stop is not None:
        return ArmStopEvent(
            t_s=t_stop,
            index=int(np.searchsorted(tt, t_stop)),
            method="threshold",
            threshold_rad_s=float(threshold_rad_s),
            smooth_s=float(smooth_s),
        )
    if fallback_t_s is None:
        raise EventNotFound(
            f"the arm never stops: handle angular speed stays >= {threshold_rad_s} rad/s "
            f"after t = {after_t_s:.4f} s"
        )
    return ArmStopEvent(
        t_s=float(fallback_t_s),
        index=min(int(np.searchsorted(tt, fallback_t_s)), tt.size - 1),
        method="fallback",
        threshold_rad_s=float(threshold_rad_s),
        smooth_s=float(smooth_s),
    )
