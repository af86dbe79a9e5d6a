"""The rod in the casting plane: from a Motive take to a 2-D track.

:func:`extract_track` picks the tip marker and the handle axis (given, or an
automatic choice it explains), fits the casting plane (vertical: it contains
the up axis), expresses the rod in the plane's 2-D frame, fills short gaps and
flags long ones, and optionally low-pass filters (zero phase).

The 2-D frame (the package's *cast frame*)
------------------------------------------
* y = world height (the up axis coordinate, absolute) [m].
* x = position along the horizontal cast direction e_x [m] (absolute: the
  projection of the world position on e_x). e_x is the first principal axis
  of the horizontal projection of every rod-marker sample (PCA).
* Sign of e_x: +x points from the shoulder toward the wrist (handle butt)
  when a marker named like ``*shoulder*`` exists (this reproduces the
  simulator's cast frame, whose shoulder is the origin with the arm
  reaching toward +x); otherwise +x is chosen so that the handle turns
  counter-clockwise over the cast (heuristic; it mirrors a back cast).
* The plane normal n = e_x x up; (e_x, up, n) is right-handed. ``yaw_deg``
  is the angle of e_x from world +X, positive turning toward -Z (a
  right-handed rotation about +Y) for Y-up takes, toward +Y (about +Z) for
  Z-up takes.
"""

from __future__ import annotations

import math
import re
import warnings
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..errors import DataQualityWarning, TrackError
from ..io import marker_positions
from ._events import wrap_angle
from ._filters import butter_lowpass_sos, sosfiltfilt
from ._track_geometry import (
    MAX_COORD_M,
    check_values,
    handle_angles,
    rigid_body_axis,
)
from ._tracks_choice import choose_markers, labeled_markers, short_name

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "MAX_GAP_S",
    "RATE_RANGE_HZ",
    "TIP_FALLBACKS",
    "UP_AXES",
    "TrackInfo",
    "extract_track",
    "fill_short_gaps",
    "sanitize_name",
    "track_columns",
]

#: Default longest gap filled by interpolation [s] (6 frames at 120 Hz).
MAX_GAP_S = 0.05
UP_AXES = {"Y": 1, "Z": 2}
#: What to do without a given tip and without a marker named like *tip* (choose_markers).
TIP_FALLBACKS = ("refuse", "farthest")
#: Accepted sample rates [Hz] (heuristic: far outside any motion capture).
RATE_RANGE_HZ = (1e-3, 1e6)


@dataclass(frozen=True)
class TrackInfo:
    """How a track was made.

    Attributes
    ----------
    source : str
        The take's file (or "<data>").
    tip_marker : str
        Marker used as the rod tip.
    handle_source : str
        "markers" or "rigid body".
    handle_markers : tuple of str
        (butt, far end) of the handle axis, when from markers.
    handle_rigid_body : str
        Rigid body giving the handle axis (its local +X), when used.
    rod_markers : tuple of str
        Markers used for the plane fit (and written as m_<name>_x/y).
    plane_normal : tuple of float
        Unit normal of the casting plane, world coordinates [-].
    cast_direction : tuple of float
        Unit vector e_x, world coordinates [-].
    yaw_deg : float
        Direction of e_x (see module doc) [deg].
    rms_out_of_plane_m : float
        RMS distance of the rod-marker samples from the plane [m].
    n_filled : int
        Tip and handle samples filled by interpolation.
    n_long_gaps : int
        Runs of missing tip or handle samples longer than ``max_gap_s`` (left NaN).
    max_gap_s : float
        Longest gap filled [s].
    lowpass_hz : float or None
        Cut-off of the zero-phase Butterworth filter [Hz], None = off.
    rate_hz : float
        Sample rate [Hz].
    up_axis : str
        World up axis ("Y" or "Z").
    choices : str
        What was chosen and why (automatic choices are labelled heuristics).
    """

    source: str
    tip_marker: str
    handle_source: str
    handle_markers: tuple[str, ...]
    handle_rigid_body: str
    rod_markers: tuple[str, ...]
    plane_normal: tuple[float, float, float]
    cast_direction: tuple[float, float, float]
    yaw_deg: float
    rms_out_of_plane_m: float
    n_filled: int
    n_long_gaps: int
    max_gap_s: float
    lowpass_hz: float | None
    rate_hz: float
    up_axis: str
    choices: str

    @property
    def handle(self) -> str:
        """Short description of the handle axis source."""
        if self.handle_source == "rigid body":
            return f"rigid body {self.handle_rigid_body}"
        return "markers " + ",".join(self.handle_markers)

    def to_dict(self) -> dict[str, Any]:
        """JSON-able plain types."""
        d = asdict(self)
        for k in ("handle_markers", "rod_markers", "plane_normal", "cast_direction"):
            d[k] = list(d[k])
        return d


def sanitize_name(name: str) -> str:
    """A marker name as a column-name fragment: lower case, [a-z0-9_] only."""
    return re.sub(r"[^0-9a-z]+", "_", name.lower()).strip("_") or "marker"


def fill_short_gaps(
    t: NDArray[np.float64], x: NDArray[np.float64], max_gap_s: float
) -> tuple[NDArray[np.float64], NDArray[np.bool_], int]:
    """Fill interior NaN runs of at most ``max_gap_s`` by a cubic spline.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Time [s].
    x : ndarray, shape (N,) or (N, k)
        Samples (a row is missing when any of its values is NaN).
    max_gap_s : float
        Longest run filled: n_missing x dt <= max_gap_s [s].

    Returns
    -------
    filled : ndarray
        Copy of ``x`` with the short gaps filled.
    mask : ndarray of bool, shape (N,)
        Rows filled.
    n_long : int
        Missing runs left (longer than ``max_gap_s``, or touching the record
        ends, where filling would be extrapolation).
    """
    xx = np.array(x, dtype=float, copy=True)
    if np.isinf(xx).any():
        raise TrackError("fill_short_gaps: x has infinite values (NaN marks a missing sample)")
    two_d = xx.ndim == 2
    rows = xx if two_d else xx[:, None]
    miss = ~np.all(np.isfinite(rows), axis=1)
    mask = np.zeros(t.size, dtype=bool)
    if not miss.any():
        return xx, mask, 0
    if miss.all():
        return xx, mask, 1
    dt = float(np.median(np.diff(t)))
    edges = np.diff(np.concatenate([[0], miss.astype(np.int8), [0]]))
    starts, ends = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]
    ok = ~miss
    from scipy.interpolate import CubicSpline  # here: only a take with gaps pays its import

    spline = CubicSpline(t[ok], rows[ok], axis=0) if ok.sum() >= 4 else None
    n_long = 0
    for s, e in zip(starts, ends, strict=True):
        interior = s > 0 and e < t.size
        if interior and spline is not None and (e - s) * dt <= max_gap_s + 1e-9 * dt:
            rows[s:e] = spline(t[s:e])
            mask[s:e] = True
        else:
            n_long += 1
    return (rows if two_d else rows[:, 0]), mask, n_long


def _lowpass(t: NDArray[np.float64], x: NDArray[np.float64], cutoff_hz: float) -> NDArray:
    """Zero-phase 4th-order Butterworth, applied to each finite run separately."""
    fs = 1.0 / float(np.median(np.diff(t)))
    if not 0 < cutoff_hz < fs / 2:
        raise TrackError(f"lowpass_hz must be in (0, {fs / 2:g}) Hz, got {cutoff_hz!r}")
    sos = butter_lowpass_sos(4, cutoff_hz, fs)
    out = x.copy()
    fin = np.all(np.isfinite(x), axis=1)
    edges = np.diff(np.concatenate([[0], fin.astype(np.int8), [0]]))
    for s, e in zip(np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0], strict=True):
        if e - s > 3 * (2 * sos.shape[0] + 1):  # sosfiltfilt's default padlen
            out[s:e] = sosfiltfilt(sos, x[s:e])
    return out


def _unwrap(a: NDArray[np.float64]) -> NDArray[np.float64]:
    out = np.full_like(a, np.nan)
    ok = np.isfinite(a)
    out[ok] = np.unwrap(a[ok])
    return out


def extract_track(
    data: Any,
    meta: Any = None,
    *,
    tip_marker: str | None = None,
    handle_markers: Sequence[str] | None = None,
    handle_rigid_body: str | None = None,
    max_gap_s: float = MAX_GAP_S,
    lowpass_hz: float | None = None,
    up_axis: str = "Y",
    tip_fallback: str = "farthest",
) -> tuple[pd.DataFrame, TrackInfo]:
    """Express the rod of a Motive take in its casting plane.

    Parameters
    ----------
    data : pandas.DataFrame or MotiveTake
        Take from :func:`flycast_analysis.io.read_motive_csv` (or
        :func:`flycast_analysis.io.read_motive_take`): index t [s],
        columns (type, name, field, axis), positions [m], NaN = occluded.
    meta : MotiveMeta, optional
        Its metadata (used for the file name, rotation type and rate).
    tip_marker : str, optional
        Name of the tip marker; default: automatic (see ``TrackInfo.choices``).
    handle_markers : sequence of two str, optional
        (butt, far end) markers of the rigid handle link (J0, J1).
    handle_rigid_body : str, optional
        Rigid body whose position is the butt and local +X the handle axis.
    max_gap_s : float
        Longest gap filled by cubic interpolation [s]; longer gaps stay NaN.
    lowpass_hz : float, optional
        Zero-phase 4th-order Butterworth cut-off on marker positions [Hz]; None = off.
    up_axis : {"Y", "Z"}
        World up axis (Motive default Y).
    tip_fallback : {"farthest", "refuse"}
        No tip given and no marker named like ``*tip*``: take the marker
        farthest from the others (heuristic; a DataQualityWarning says so), or
        refuse the take (TrackError naming the markers found).

    Returns
    -------
    track : pandas.DataFrame
        Columns: ``t`` [s]; ``tip_x, tip_y`` [m]; ``handle_x, handle_y`` (the
        butt) [m]; ``handle_angle`` (handle axis direction, unwrapped) [rad];
        ``chord_angle`` (butt to tip, unwrapped) [rad]; ``bend_angle`` (chord -
        handle, wrapped to (-pi, pi]) [rad]; ``chord_length_m`` [m];
        ``deflection_m`` (tip distance from the handle axis line, positive on
        its counter-clockwise side) [m]; ``lag_deflection_m`` = -deflection_m
        [m]; ``tip_out_of_plane_m`` [m]; flags ``tip_filled``, ``tip_gap``,
        ``handle_gap`` (bool); ``m_<name>_x, m_<name>_y`` of every other rod
        marker [m].
    info : TrackInfo

    Raises
    ------
    TrackError
        No markers, a named marker or rigid body missing (the message lists
        the available ones), no handle axis, or no usable sample.
    """
    import pandas as pd

    cols, info = track_columns(
        data,
        meta,
        tip_marker=tip_marker,
        handle_markers=handle_markers,
        handle_rigid_body=handle_rigid_body,
        max_gap_s=max_gap_s,
        lowpass_hz=lowpass_hz,
        up_axis=up_axis,
        tip_fallback=tip_fallback,
    )
    return pd.DataFrame(cols), info


def track_columns(
    data: Any,
    meta: Any = None,
    *,
    tip_marker: str | None = None,
    handle_markers: Sequence[str] | None = None,
    handle_rigid_body: str | None = None,
    max_gap_s: float = MAX_GAP_S,
    lowpass_hz: float | None = None,
    up_axis: str = "Y",
    tip_fallback: str = "farthest",
) -> tuple[dict[str, NDArray[Any]], TrackInfo]:
    """:func:`extract_track`'s track as its columns (name -> array, in the track's order).

    The same arguments, values, warnings and errors; no pandas (the analysis
    of one take reads the columns as arrays).
    """
    src = str(getattr(meta, "path", "") or "<data>")
    if up_axis not in UP_AXES:
        raise TrackError(f"up_axis must be 'Y' or 'Z', got {up_axis!r}")
    if not max_gap_s >= 0:
        raise TrackError(f"max_gap_s must be >= 0, got {max_gap_s!r}")
    t, rate = _sample_times(data, meta, src)
    if tip_fallback not in TIP_FALLBACKS:
        raise TrackError(
            f"tip_fallback must be one of {', '.join(TIP_FALLBACKS)}, got {tip_fallback!r}"
        )
    tip, rod, hm, rb, notes = choose_markers(
        data, src, tip_marker, handle_markers, handle_rigid_body, tip_fallback
    )
    if any(n.startswith(f"tip = {tip} (heuristic") for n in notes):
        warnings.warn(
            f"tip marker {tip} chosen by heuristic (no marker is named like *tip*: the one "
            "farthest from the others); if the take lost its tip marker this is another rod "
            "marker and the amplitudes are wrong: give tracks.tip_marker",
            DataQualityWarning,
            stacklevel=2,
        )
    up = UP_AXES[up_axis]
    paths = _marker_paths(data, meta, t, rod, rb, max_gap_s, lowpass_hz, src)
    pos = paths.pos
    e_x, allp = _casting_plane(pos, rod, up, src)
    butt3 = paths.rb_pos if rb and paths.rb_pos is not None else pos[hm[0]]
    e_x, note = _orient_cast_direction(data, t, e_x, up, butt3, rb, paths.rb_ax, pos, hm, src)
    notes.append(note)
    e_up = np.zeros(3)
    e_up[up] = 1.0
    normal = np.cross(e_x, e_up)
    if up_axis == "Y":
        yaw = math.degrees(math.atan2(-e_x[2], e_x[0]))
    else:
        yaw = math.degrees(math.atan2(e_x[1], e_x[0]))
    d0 = float(np.mean(allp @ normal))
    rms_oop = float(np.sqrt(np.mean((allp @ normal - d0) ** 2)))

    def to2d(p: NDArray) -> tuple[NDArray, NDArray]:
        return p @ e_x, p[:, up]

    cols = _plane_columns(t, to2d, pos, tip, rod, butt3, rb, paths.rb_ax, hm)
    cols["tip_out_of_plane_m"] = pos[tip] @ normal - d0
    cols["tip_filled"] = paths.filled_mask[tip].copy()
    # the column order of the track file
    order = ["t", "tip_x", "tip_y", "handle_x", "handle_y", "handle_angle", "chord_angle",
             "bend_angle", "chord_length_m", "deflection_m", "lag_deflection_m",
             "tip_out_of_plane_m", "tip_filled", "tip_gap", "handle_gap"]  # fmt: skip
    track = {k: cols[k] for k in order + [k for k in cols if k not in order]}
    tip_gap, handle_gap = cols["tip_gap"], cols["handle_gap"]
    used = [tip, *hm] + (["__rb"] if rb else [])
    n_filled = int(sum(int(paths.filled_mask[n].sum()) for n in used))
    n_long_gaps = int(sum(paths.n_long[n] for n in used))
    if tip_gap.all():
        raise TrackError(f"{src}: the tip marker {tip!r} is never tracked")
    if n_long_gaps:
        warnings.warn(
            f"{src}: {n_long_gaps} gap(s) longer than {max_gap_s} s in the tip/handle "
            f"markers left as NaN ({int(tip_gap.sum())} tip frames, "
            f"{int(handle_gap.sum())} handle frames)",
            DataQualityWarning,
            stacklevel=2,
        )
    info = TrackInfo(
        source=src,
        tip_marker=tip,
        handle_source="rigid body" if rb else "markers",
        handle_markers=tuple(hm),
        handle_rigid_body=rb,
        rod_markers=tuple(rod),
        plane_normal=(float(normal[0]), float(normal[1]), float(normal[2])),
        cast_direction=(float(e_x[0]), float(e_x[1]), float(e_x[2])),
        yaw_deg=float(yaw),
        rms_out_of_plane_m=rms_oop,
        n_filled=n_filled,
        n_long_gaps=n_long_gaps,
        max_gap_s=float(max_gap_s),
        lowpass_hz=None if lowpass_hz is None else float(lowpass_hz),
        rate_hz=rate,
        up_axis=up_axis,
        choices="; ".join(notes),
    )
    return track, info


# ------------------------------------------------- the steps of extract_track
def _sample_times(data: Any, meta: Any, src: str) -> tuple[NDArray[np.float64], float]:
    """The take's times t [s] (checked) and its frame rate [Hz] (the export's, else 1/median dt)."""
    t = np.asarray(data.index, dtype=float)
    if t.size < 2 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise TrackError(
            f"{src}: the take needs >= 2 frames with finite, increasing time, got {t.size}"
        )
    rate = float(getattr(meta, "export_rate_hz", 0.0) or 1.0 / np.median(np.diff(t)))
    rate_t = 1.0 / float(np.median(np.diff(t)))
    for r in (rate, rate_t):
        if not RATE_RANGE_HZ[0] <= r <= RATE_RANGE_HZ[1]:
            raise TrackError(
                f"{src}: sample rate {r!r} Hz is outside the plausible range "
                f"{RATE_RANGE_HZ[0]:g} to {RATE_RANGE_HZ[1]:g} Hz"
            )
    return t, rate


@dataclass
class _Paths:
    """Marker paths after gap filling and the optional low-pass (world frame [m])."""

    pos: dict[str, NDArray[np.float64]]
    filled_mask: dict[str, NDArray[np.bool_]]
    n_long: dict[str, int]
    rb_pos: NDArray[np.float64] | None = None
    rb_ax: NDArray[np.float64] | None = None


def _marker_paths(
    data: Any,
    meta: Any,
    t: NDArray[np.float64],
    rod: Sequence[str],
    rb: str,
    max_gap_s: float,
    lowpass_hz: float | None,
    src: str,
) -> _Paths:
    """Every rod marker's path (and the rigid body's butt and axis), short gaps filled."""
    raw = {n: marker_positions(data, n) for n in rod}
    for n, p in raw.items():
        check_values(p, t, f"marker {n!r} position [m]", MAX_COORD_M, src)
    paths = _Paths({}, {}, {})
    for n, p in raw.items():
        paths.pos[n], paths.filled_mask[n], paths.n_long[n] = fill_short_gaps(t, p, max_gap_s)
    if lowpass_hz is not None:
        for n in paths.pos:
            paths.pos[n] = _lowpass(t, paths.pos[n], float(lowpass_hz))
    if rb:
        rb_pos, rb_ax = rigid_body_axis(
            data, rb, str(getattr(meta, "rotation_type", "Quaternion")), t, src
        )
        both = np.column_stack([rb_pos, rb_ax])
        both, paths.filled_mask["__rb"], paths.n_long["__rb"] = fill_short_gaps(t, both, max_gap_s)
        rb_pos, rb_ax = both[:, :3], both[:, 3:]
        if lowpass_hz is not None:
            rb_pos = _lowpass(t, rb_pos, float(lowpass_hz))
            rb_ax = _lowpass(t, rb_ax, float(lowpass_hz))
        paths.rb_pos, paths.rb_ax = rb_pos, rb_ax
    return paths


def _casting_plane(
    pos: dict[str, NDArray[np.float64]], rod: Sequence[str], up: int, src: str
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The in-plane horizontal axis e_x (sign not yet chosen) and the finite rod samples [m].

    The casting plane is vertical, through the horizontal principal axis of
    the rod markers' positions.
    """
    horiz = [i for i in range(3) if i != up]
    allp = np.concatenate([pos[n] for n in rod], axis=0)
    allp = allp[np.all(np.isfinite(allp), axis=1)]
    if allp.shape[0] < 3:
        raise TrackError(
            f"{src}: too few tracked rod-marker samples ({allp.shape[0]}) to fit a plane"
        )
    hxy = allp[:, horiz]
    c = hxy - hxy.mean(axis=0)
    _, _, vt = np.linalg.svd(c, full_matrices=False)
    e_x = np.zeros(3)
    e_x[horiz] = vt[0]
    return e_x, allp


def _orient_cast_direction(
    data: Any,
    t: NDArray[np.float64],
    e_x: NDArray[np.float64],
    up: int,
    butt3: NDArray[np.float64],
    rb: str,
    rb_ax: NDArray[np.float64] | None,
    pos: dict[str, NDArray[np.float64]],
    hm: tuple[str, ...],
    src: str,
) -> tuple[NDArray[np.float64], str]:
    """The sign of e_x (module doc) and the note saying how it was chosen."""

    def to2d(p: NDArray) -> tuple[NDArray, NDArray]:
        return p @ e_x, p[:, up]

    shoulder = [n for n in labeled_markers(data) if "shoulder" in short_name(n)]
    proj = np.empty(0)
    if shoulder:
        sh = marker_positions(data, shoulder[0])
        check_values(sh, t, f"marker {shoulder[0]!r} position [m]", MAX_COORD_M, src)
        proj = (butt3 - sh) @ e_x
        proj = proj[np.isfinite(proj)]  # a shoulder never seen with the butt cannot tell
    if proj.size:
        return (-e_x if proj.mean() < 0 else e_x), f"+x = from {shoulder[0]} toward the handle butt"
    ang = handle_angles(to2d, rb, rb_ax if rb else None, pos, hm)
    fin = np.nonzero(np.isfinite(ang))[0]
    if fin.size:
        rel = ang[fin] - ang[fin[0]]
        if rel[int(np.argmax(np.abs(rel)))] < 0:
            e_x = -e_x
    return e_x, (
        "+x = the side that makes the handle turn counter-clockwise "
        + (
            f"(heuristic: {shoulder[0]} never tracked with the handle butt)"
            if shoulder
            else "(heuristic: no shoulder marker)"
        )
    )


def _plane_columns(
    t: NDArray[np.float64],
    to2d: Any,
    pos: dict[str, NDArray[np.float64]],
    tip: str,
    rod: Sequence[str],
    butt3: NDArray[np.float64],
    rb: str,
    rb_ax: NDArray[np.float64] | None,
    hm: tuple[str, ...],
) -> dict[str, Any]:
    """The 2-D track columns: tip, butt, handle and chord angles, bend, deflection, gaps."""
    tip_x, tip_y = to2d(pos[tip])
    bx, by = to2d(butt3)
    h_ang = handle_angles(to2d, rb, rb_ax if rb else None, pos, hm)
    handle_angle = _unwrap(h_ang)
    dx, dy = tip_x - bx, tip_y - by
    chord = _unwrap(np.arctan2(dy, dx))
    # put the chord on the handle's branch, so chord - handle is the bend
    k = np.nanmedian(np.round((chord - handle_angle) / (2 * math.pi)))
    if np.isfinite(k):
        chord = chord - 2 * math.pi * k
    bend = wrap_angle(chord - handle_angle)
    ux, uy = np.cos(handle_angle), np.sin(handle_angle)
    deflection = ux * dy - uy * dx
    cols: dict[str, Any] = {
        "t": t,
        "tip_x": tip_x,
        "tip_y": tip_y,
        "handle_x": bx,
        "handle_y": by,
        "handle_angle": handle_angle,
        "chord_angle": chord,
        "bend_angle": bend,
        "chord_length_m": np.hypot(dx, dy),
        "deflection_m": deflection,
        "lag_deflection_m": -deflection,
        "tip_gap": ~(np.isfinite(tip_x) & np.isfinite(tip_y)),
        "handle_gap": ~np.isfinite(handle_angle) | ~np.isfinite(bx),
    }
    for n in rod:
        if n == tip:
            continue
        mx, my = to2d(pos[n])
        base = f"m_{sanitize_name(n)}"
        cols[f"{base}_x"], cols[f"{base}_y"] = mx, my
    return cols
