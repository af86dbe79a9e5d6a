"""Is this take a plausible cast of the configured rod? Checks on the track, before any event.

A take can be read and tracked without an error and still be wrong in a way
that changes every number measured on it: the wrong up axis, the wrong length
unit, a header frame rate the data do not have, a "tip" marker on the handle,
two casts recorded in one take. :func:`check_plausibility` measures what each of
these would change, from the take itself, and refuses the take
(:class:`~flycast_analysis.errors.TrackError`, which the workflow records as a
rejected trial) with a message that names the file, the measured value, the
threshold and its config key, and the likely fix. It never corrects a take
silently.

The checks, in their order (the first that fails refuses the take):

1. **Frame rate**: ``Export Frame Rate`` (which makes the time base,
   t = Frame / rate) against the rate of the file's own ``Time`` column,
   ``MotiveMeta.time_column_rate_hz``. A Motive export writes both from one
   setting, so they differ only in a file edited after the export. Refused,
   not repaired: two of the file's fields contradict each other and the file
   cannot say which one was edited, and every time, frequency and damping of
   the take moves with the choice (100 Hz read on 120 Hz data: f_d 1.50 Hz
   for 1.80). Key ``analysis.max_rate_mismatch``.
2. **Length unit**: the rod's span (the farthest rod marker from the handle
   butt) against the configured rod, ``sum(rod.length_mm)``; a ratio within
   the tolerance of a power of ten (10, 100, 1000 or their inverses) is a
   wrong ``Length Units``. It comes before the plane check because a unit
   error scales the marker noise too (0.1 mm read as 0.1 m fails the plane
   bound), and it uses the span, not the tip, so that a tip marker on the
   handle (0.12 of this rod) is not taken for a factor 0.1. Key
   ``analysis.rod_length_tolerance``.
3. **Out of plane**: ``TrackInfo.rms_out_of_plane_m`` against
   ``analysis.max_out_of_plane_m``; on failure the take is tracked again with
   the other up axis and the message says whether that one fits.
4. **Handle and tip**: the tip marker within the handle's length
   (``rod.length_mm[0]``, times 1 + tolerance) of the butt or of the
   handle's far marker, or two handle markers farther apart than that: what
   swapped labels give (the Tip label on J1 or on J0).
5. **Rod length**: the butt-to-tip distance when the rod is straight against
   the configured rod, within ``1 +- analysis.rod_length_tolerance``.
6. **One cast**: the handle turns in one stroke. Two strokes with a pause
   between them (handle speed below ``analysis.arm_stop_threshold_rad_s``
   for longer than ``analysis.max_stroke_pause_s``) are two casts.

Measurements
------------
Simulated takes of the Table 1 rod, 0.1 mm noise, 120 Hz (``python
benchmarks/diag_plausibility.py`` prints the numbers):

* Rod length: the 95th percentile of the butt-to-tip chord over the take
  (:data:`ROD_LENGTH_PERCENTILE`). The rod is straight, so the chord is the
  rod's length, at the RSP and whenever the rod is at rest pointing up; the
  median is not (it falls with the bending and the static sag of the cast:
  0.9586 of the length on the Table 1 cast, 0.982-0.986 on the forward cast,
  0.9997 on a shaped one), and the maximum is one frame (a reflection or a
  swapped label sets it). The 95th percentile is 0.9995 to 1.0001 of
  ``sum(rod.length_mm)`` on the forward, back and Table 1 casts, nominal and
  shaped, 2 to 4.5 s.
* Out of plane: noise alone gives 1e-4 m; the wrong up axis 0.61-0.70
  cos(yaw) m (0.54-0.65 m at the synthetic export's 30 deg yaw); a casting plane
  tilted 1 deg from vertical 0.013-0.015 m. The wrong axis passes the bound
  only when the cast runs within ~4 deg of the other up axis, where the
  plane fitted is the true one with its axes swapped, and the numbers of the
  take move by < 0.3 % (peak-to-peak 2.624 m for 2.630 m at 4 deg).
* Strokes: the handle's angular speed is the arm stop's
  (:func:`~flycast_analysis.analysis.angular_speed` over
  ``analysis.arm_stop_smooth_s``). A *movement* is a run of samples at or
  above the arm-stop threshold; two movements with at most
  ``max_stroke_pause_s`` of sub-threshold samples between them are one
  (occluded samples count as neither motion nor pause). A *stroke* is a
  movement whose peak speed is at least ``STROKE_SPEED_FRAC`` (one half) of
  the take's peak, the stroke of the RSP detector (``_events``), so that both
  read one definition. A shaped cast's wrist correction re-accelerates the
  handle after the RSP, up to as fast as the cast (the paper's rebound), but
  reverses through zero speed without pausing: the longest sub-threshold run
  inside 18 shaped casts (``flycast shape --simulate``, forward, back and
  Table 1, robust and paper designs, iterations 1 and 3) was 0.025 s; a
  forward and a back cast back to back pause 0.32 s.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..errors import FlycastError, TrackError
from ._events import STROKE_SPEED_FRAC, angular_speed
from ._settings import (
    HANDLE_LENGTH_M,
    MAX_OUT_OF_PLANE_M,
    MAX_RATE_MISMATCH,
    MAX_STROKE_PAUSE_S,
    ROD_LENGTH_M,
    ROD_LENGTH_TOLERANCE,
)
from ._tracks import TrackInfo, sanitize_name, track_columns

if TYPE_CHECKING:
    from ._settings import AnalysisSettings

__all__ = [
    "HANDLE_LENGTH_M",
    "MAX_OUT_OF_PLANE_M",
    "MAX_RATE_MISMATCH",
    "MAX_STROKE_PAUSE_S",
    "ROD_LENGTH_M",
    "ROD_LENGTH_PERCENTILE",
    "ROD_LENGTH_TOLERANCE",
    "Plausibility",
    "check_plausibility",
]

#: Percentile of the butt-to-tip chord taken as the straight rod's length [%].
ROD_LENGTH_PERCENTILE = 95.0
#: The metres per unit of each Motive ``Length Units`` value (for the fix the message names).
_UNIT_NAMES = {1.0: "Meters", 0.01: "Centimeters", 0.001: "Millimeters"}


@dataclass(frozen=True)
class Plausibility:
    """What :func:`check_plausibility` measured on a take that passed.

    Attributes
    ----------
    rate_mismatch : float
        |Export Frame Rate / Time-column rate - 1| [-]; NaN when the take has
        no Time column rate (not a Motive CSV).
    rod_length_m : float
        Butt-to-tip distance of the straight rod: the 95th percentile of the
        chord over the take [m].
    rod_length_ratio : float
        ``rod_length_m`` over the configured rod length [-].
    rod_span_m : float
        The same percentile of the farthest rod marker's distance from the butt [m].
    rms_out_of_plane_m : float
        The rod markers' RMS distance from the casting plane [m].
    stroke_times_s : tuple of float
        Time of the peak handle speed of each stroke [s] (one: one cast).
    """

    rate_mismatch: float
    rod_length_m: float
    rod_length_ratio: float
    rod_span_m: float
    rms_out_of_plane_m: float
    stroke_times_s: tuple[float, ...]

    def to_dict(self) -> dict[str, Any]:
        """JSON-able plain types (NaN stays NaN; the pipeline's JSON turns it into null)."""
        d = asdict(self)
        d["stroke_times_s"] = list(self.stroke_times_s)
        return d


def check_plausibility(
    data: Any,
    meta: Any,
    track: Mapping[str, NDArray[Any]],
    info: TrackInfo,
    settings: AnalysisSettings,
) -> Plausibility:
    """Refuse a take that is not a plausible single cast of the configured rod.

    Parameters
    ----------
    data, meta
        The take and its metadata, as :func:`flycast_analysis.io.read_motive_take`
        returns them (``meta`` may lack the Motive fields: those checks are skipped).
    track, info
        Its track (:func:`flycast_analysis.analysis.track_columns`, made with ``settings``).
    settings : AnalysisSettings
        The thresholds (``max_rate_mismatch``, ``rod_length_tolerance``,
        ``max_out_of_plane_m``, ``max_stroke_pause_s``, ``arm_stop_threshold_rad_s``,
        ``arm_stop_smooth_s``), the configured rod (``rod_length_m``,
        ``handle_length_m`` [m]) and the marker choice (to track the take again
        with the other up axis).

    Returns
    -------
    Plausibility
        The measured values.

    Raises
    ------
    TrackError
        The first check that fails (module docstring), naming the file, the
        measured value, the threshold and its config key, and the likely fix.
    """
    src = info.source
    mismatch = _check_rate(meta, src, settings.max_rate_mismatch)
    t = np.asarray(track["t"], dtype=float)
    butt = np.column_stack([track["handle_x"], track["handle_y"]])
    dist = _marker_distances(track, info, butt)
    chord = _percentile(dist[info.tip_marker])
    spans = {n: _percentile(d) for n, d in dist.items()}
    far = max(spans, key=lambda n: spans[n] if math.isfinite(spans[n]) else -1.0)
    span = spans[far]
    s = settings
    _check_unit(span, far, meta, src, s)
    _check_plane(data, meta, info, s)
    _check_handle_and_tip(track, dist, far, span, info, s)
    _check_rod_length(chord, far, span, meta, info, s)
    strokes = _check_one_cast(t, np.asarray(track["handle_angle"], dtype=float), src, s)
    return Plausibility(
        rate_mismatch=mismatch,
        rod_length_m=chord,
        rod_length_ratio=chord / s.rod_length_m,
        rod_span_m=span,
        rms_out_of_plane_m=info.rms_out_of_plane_m,
        stroke_times_s=strokes,
    )


# ------------------------------------------------------------------ the checks
def _check_rate(meta: Any, src: str, tol: float) -> float:
    """|Export Frame Rate / Time-column rate - 1| [-] (NaN if unknown); refuse above ``tol``."""
    export = float(getattr(meta, "export_rate_hz", math.nan) or math.nan)
    data_rate = float(getattr(meta, "time_column_rate_hz", math.nan))
    if not (math.isfinite(export) and math.isfinite(data_rate) and data_rate > 0):
        return math.nan
    mismatch = abs(export / data_rate - 1.0)
    if mismatch <= tol:
        return mismatch
    capture = float(getattr(meta, "capture_rate_hz", math.nan))
    if math.isfinite(capture) and abs(capture / data_rate - 1.0) <= tol:
        agree = f", as its Capture Frame Rate {capture:g} Hz says"
    elif math.isfinite(capture):
        agree = f" (Capture Frame Rate {capture:g} Hz)"
    else:
        agree = ""
    raise TrackError(
        f"{src}: Export Frame Rate {export:g} Hz is not the rate of the data: the file's Time "
        f"column advances at {data_rate:.4g} Hz per frame{agree}, a mismatch of "
        f"{mismatch:.1%} > analysis.max_rate_mismatch = {tol:g}; every time, frequency and "
        f"damping of the take would be off by a factor {data_rate / export:.4g}. The file was "
        f"edited after Motive wrote it: correct Export Frame Rate in line 1 to the rate the "
        f"take was exported at (the Time column's {data_rate:.4g} Hz?), or export the take "
        "from Motive again"
    )


def _check_unit(span: float, far: str, meta: Any, src: str, s: AnalysisSettings) -> None:
    """Refuse a rod span a power of ten off the configured rod (a wrong Length Units)."""
    ratio = span / s.rod_length_m
    k = _power_of_ten(ratio, s.rod_length_tolerance)
    if k is None:
        return
    units = getattr(meta, "length_units", None)
    scale = getattr(meta, "length_scale_to_m", None)
    fix = f"the values are {10.0**k:g} times what the header's unit makes them"
    if units is not None and isinstance(scale, int | float):
        true = _UNIT_NAMES.get(round(scale / 10.0**k, 12))
        fix = f"Length Units is {units.strip()!r} but the values fit " + (
            f"{true}: correct Length Units in line 1 to {true}, or export the take from "
            "Motive again"
            if true
            else f"a unit of {scale / 10.0**k:g} m: export the take again in Meters or Millimeters"
        )
    raise TrackError(
        f"{src}: the rod measures {span:.5g} m from the handle butt to its farthest marker "
        f"{far!r}, {ratio:.4g} times the configured rod (rod.length_mm, {s.rod_length_m:g} m "
        f"in all; a factor 10^{k} within analysis.rod_length_tolerance = "
        f"{s.rod_length_tolerance:g}): a length-unit error; {fix}"
    )


def _check_plane(data: Any, meta: Any, info: TrackInfo, s: AnalysisSettings) -> None:
    """Refuse a take whose rod leaves the casting plane; say whether the other up axis fits."""
    rms, bound = info.rms_out_of_plane_m, s.max_out_of_plane_m
    if rms <= bound:
        return
    up = info.up_axis
    other = "Z" if up == "Y" else "Y"
    other_rms = _other_axis_rms(data, meta, info, s, other)
    head = (
        f"{info.source}: the rod markers are {rms:.4g} m RMS from the vertical casting plane "
        f"fitted with tracks.up_axis {up!r}, more than analysis.max_out_of_plane_m = "
        f"{bound:g} m (marker noise alone gives ~0.0001 m)"
    )
    if isinstance(other_rms, str):
        tail = f"; the other up axis could not be tried ({other_rms})"
    elif other_rms <= bound:
        tail = (
            f": tracks.up_axis is {up!r} but the take fits a {other}-up plane "
            f"({other_rms:.4f} m): set tracks.up_axis: {other}"
        )
    else:
        tail = (
            f"; a {other}-up plane fits no better ({other_rms:.4g} m): the rod does not move "
            "in one vertical plane (a casting plane tilted from vertical, a take exported "
            "with X up, or markers swapped between frames)"
        )
    raise TrackError(head + tail)


def _check_handle_and_tip(
    track: Mapping[str, NDArray[Any]],
    dist: Mapping[str, NDArray[np.float64]],
    far: str,
    span: float,
    info: TrackInfo,
    s: AnalysisSettings,
) -> None:
    """Refuse a tip marker on the handle, or handle markers farther apart than the handle.

    Both are what swapped labels give: the tip's label on J1 (the tip within
    the handle's length of the butt, and the "J1" marker at the rod tip), or
    on J0 (the tip within the handle's length of J1, and the "butt" at the
    rod tip). Two markers on the rigid handle are at most its length apart.
    """
    reach = s.handle_length_m * (1.0 + s.rod_length_tolerance)
    tip = info.tip_marker
    near: dict[str, float] = {}  # where -> the tip's distance from it [m], within the handle
    problems: list[str] = []
    if info.handle_source == "markers" and len(info.handle_markers) == 2:
        butt, end = info.handle_markers
        if end != tip and end in dist:
            sep = _percentile(dist[end])
            if sep > reach:
                problems.append(
                    f"the handle markers {butt!r} and {end!r} are {sep:.3f} m apart, farther "
                    "than the handle is long: one of them is not on the handle"
                )
            to_end = _percentile(_distance(track, info, tip, end))
            if to_end <= reach:
                near[end] = to_end
    chord = _percentile(dist[tip])
    if chord <= reach:
        near = {"the handle butt": chord, **near}
    if near:
        where, d = next(iter(near.items()))
        where = where if where == "the handle butt" else repr(where)
        problems.insert(
            0,
            f"the tip marker {tip!r} is {d:.3f} m from {where}: it is on the handle, not at "
            "the rod tip",
        )
    if not problems:
        return
    beyond = f"; marker {far!r} reaches {span:.3f} m from the butt" if far != tip else ""
    raise TrackError(
        f"{info.source}: " + "; ".join(problems) + f" (the handle: {info.handle}; its length "
        f"{s.handle_length_m:g} m = rod.length_mm[0], x (1 + analysis.rod_length_tolerance = "
        f"{s.rod_length_tolerance:g}) = {reach:.3f} m; the rod: {s.rod_length_m:g} m{beyond}). "
        "Swapped marker labels? Label the marker at the rod tip as the tip in Motive, or "
        "name the markers in tracks.tip_marker and tracks.handle_markers (or the trials "
        "sheet's tip_marker and handle_markers)"
    )


def _check_rod_length(
    chord: float, far: str, span: float, meta: Any, info: TrackInfo, s: AnalysisSettings
) -> None:
    """Refuse a straight-rod length outside 1 +- tolerance of the configured rod."""
    ratio = chord / s.rod_length_m
    tol = s.rod_length_tolerance
    if not math.isfinite(ratio) or abs(ratio - 1.0) <= tol:
        return  # NaN: the tip and the butt never seen together (the RSP detector refuses it)
    heuristic = (
        " (chosen by heuristic: no marker is named like *tip*)"
        if any(
            part.startswith(f"tip = {info.tip_marker} (heuristic")
            for part in info.choices.split("; ")
        )
        else ""
    )
    if ratio < 1.0 and far != info.tip_marker and span > chord * (1.0 + tol):
        likely = (
            f"the tip marker{heuristic} is not at the rod tip: marker {far!r} reaches "
            f"{span:.3f} m from the butt; give the tip marker (tracks.tip_marker or the trials "
            "sheet's tip_marker)"
        )
    elif ratio < 1.0:
        likely = (
            f"the tip marker{heuristic} is not at the rod tip, or rod.length_mm is not this "
            "rod's; give the tip marker (tracks.tip_marker) or set rod.length_mm"
        )
    else:
        likely = (
            "rod.length_mm is not this rod's, or the handle butt marker is not on the handle; "
            "set rod.length_mm or tracks.handle_markers"
        )
    k = _power_of_ten(ratio, tol)
    if k is not None:
        likely += f" (a factor 10^{k}: check Length Units, {getattr(meta, 'length_units', '?')})"
    raise TrackError(
        f"{info.source}: the rod measures {chord:.4g} m from the handle butt to the tip marker "
        f"{info.tip_marker!r} when straight ({ROD_LENGTH_PERCENTILE:g}th percentile of the "
        f"chord), {ratio:.3f} times the configured {s.rod_length_m:g} m (rod.length_mm), "
        f"outside 1 +- analysis.rod_length_tolerance = {tol:g}: {likely}"
    )


def _check_one_cast(
    t: NDArray[np.float64], handle_angle: NDArray[np.float64], src: str, s: AnalysisSettings
) -> tuple[float, ...]:
    """The peak-speed times of the handle's strokes [s]; refuse two or more."""
    strokes, pauses = _strokes(t, handle_angle, s)
    if len(strokes) <= 1:
        return strokes
    times = ", ".join(f"{x:.3f}" for x in strokes[:-1]) + f" and {strokes[-1]:.3f}"
    raise TrackError(
        f"{src}: {len(strokes)} casts in one take: the handle turns in {len(strokes)} strokes "
        f"(peak speed at t = {times} s) with a pause of {max(pauses):.2f} s between them, its "
        f"speed below analysis.arm_stop_threshold_rad_s = {s.arm_stop_threshold_rad_s:g} rad/s "
        f"for longer than analysis.max_stroke_pause_s = {s.max_stroke_pause_s:g} s; the RSP "
        "and the arm stop would mix the casts: export each cast as its own take (Motive's "
        "export frame range), or raise analysis.max_stroke_pause_s if this is one cast"
    )


# ------------------------------------------------------------------ helpers
def _percentile(d: NDArray[np.float64]) -> float:
    """:data:`ROD_LENGTH_PERCENTILE` of the finite values of ``d`` (NaN if none)."""
    fin = d[np.isfinite(d)]
    return float(np.percentile(fin, ROD_LENGTH_PERCENTILE)) if fin.size else math.nan


def _path(track: Mapping[str, NDArray[Any]], info: TrackInfo, name: str) -> NDArray[np.float64]:
    """A rod marker's path in the casting plane, shape (N, 2) [m] (NaN if not in the track)."""
    base = "tip" if name == info.tip_marker else f"m_{sanitize_name(name)}"
    if f"{base}_x" not in track:
        return np.full((np.asarray(track["t"]).size, 2), np.nan)
    return np.column_stack([track[f"{base}_x"], track[f"{base}_y"]])


def _distance(track: Mapping[str, NDArray[Any]], info: TrackInfo, a: str, b: str) -> NDArray:
    """Distance between two rod markers in the casting plane [m]."""
    return np.hypot(*(_path(track, info, a) - _path(track, info, b)).T)


def _marker_distances(
    track: Mapping[str, NDArray[Any]], info: TrackInfo, butt: NDArray[np.float64]
) -> dict[str, NDArray[np.float64]]:
    """Each rod marker's distance from the handle butt in the casting plane [m] (the tip first)."""
    out = {info.tip_marker: np.asarray(track["chord_length_m"], dtype=float)}
    for name in info.rod_markers:
        if name != info.tip_marker and f"m_{sanitize_name(name)}_x" in track:
            out[name] = np.hypot(*(_path(track, info, name) - butt).T)
    return out


def _power_of_ten(ratio: float, tol: float) -> int | None:
    """k != 0 with |log10(ratio) - k| <= log10(1 + tol), else None."""
    if not (math.isfinite(ratio) and ratio > 0):
        return None
    lg = math.log10(ratio)
    k = round(lg)
    return k if k != 0 and abs(lg - k) <= math.log10(1.0 + tol) else None


def _other_axis_rms(
    data: Any, meta: Any, info: TrackInfo, s: AnalysisSettings, up_axis: str
) -> float | str:
    """The RMS out of plane [m] of the same take tracked with ``up_axis``, or why it failed."""
    markers = info.handle_source == "markers"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # its notes are not the take's
        try:
            _, other = track_columns(
                data,
                meta,
                tip_marker=info.tip_marker,
                handle_markers=info.handle_markers if markers else None,
                handle_rigid_body=None if markers else info.handle_rigid_body,
                max_gap_s=s.max_gap_s,
                lowpass_hz=s.lowpass_hz,
                up_axis=up_axis,
                tip_fallback="refuse",
            )
        except FlycastError as exc:
            return str(exc)
    return other.rms_out_of_plane_m


def _strokes(
    t: NDArray[np.float64], handle_angle: NDArray[np.float64], s: AnalysisSettings
) -> tuple[tuple[float, ...], list[float]]:
    """Peak times of the strokes [s] and the pauses between consecutive strokes [s]."""
    if t.size < 4 or np.isfinite(handle_angle).sum() < 4:
        return (), []
    w = np.abs(angular_speed(t, handle_angle, smooth_s=s.arm_stop_smooth_s))
    fin = np.isfinite(w)
    thr = s.arm_stop_threshold_rad_s
    if not fin.any() or float(np.max(w[fin])) < thr:
        return (), []  # the handle never turns (a clamped-rod release)
    peak = float(np.max(w[fin]))
    moving = fin & (w >= thr)
    quiet = (fin & (w < thr)).astype(np.int64)
    quiet_sum = np.concatenate([[0], np.cumsum(quiet)])
    dt = float(np.median(np.diff(t)))
    edges = np.diff(np.concatenate([[0], moving.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    # merge movements separated by at most max_stroke_pause_s of observed stillness
    runs: list[list[int]] = []
    gaps: list[float] = []  # stillness before each run after the first [s]
    for a0, b0 in zip(starts.tolist(), ends.tolist(), strict=True):
        pause = float(quiet_sum[a0] - quiet_sum[runs[-1][1]]) * dt if runs else 0.0
        if runs and pause <= s.max_stroke_pause_s:
            runs[-1][1] = b0
        else:
            if runs:
                gaps.append(pause)
            runs.append([a0, b0])
    times: list[float] = []
    pauses: list[float] = []
    pending = 0.0  # the longest pause since the last stroke
    for i, (a, b) in enumerate(runs):
        if i:
            pending = max(pending, gaps[i - 1])
        k = a + int(np.argmax(np.where(fin[a:b], w[a:b], -1.0)))
        if w[k] >= STROKE_SPEED_FRAC * peak:
            if times:
                pauses.append(pending)
            times.append(float(t[k]))
            pending = 0.0
    return tuple(times), pauses
