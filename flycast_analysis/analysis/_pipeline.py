"""The per-trial pipeline: take -> track -> RSP -> second-order model -> metrics.

:func:`analyze_take` runs :mod:`._tracks`, :mod:`._plausibility` (a take that is
not a plausible single cast of the configured rod is refused here),
:mod:`._events`, :mod:`._sysid` and :mod:`._metrics` on one Motive take and
returns a :class:`TrialAnalysis`;
:func:`analyze_file` reads the CSV first. Every setting of the pipeline is one
frozen :class:`AnalysisSettings`, built once from the ``tracks`` and
``analysis`` config sections and the rod's ``rod.length_mm``
(:meth:`AnalysisSettings.from_config`, used by the CLI and the config check).

Windows (t in the take's time [s]):

* identification record: [t_RSP, t_RSP + fit_window_s], clipped to the record;
  y = lag deflection of the tip from the handle axis, t shifted so t_RSP = 0.
* residual-vibration window: [t_stop, t_stop + window_s], t_stop = the arm
  stop (fallback t_RSP + shaping_interval_s); and [t_RSP, t_RSP + window_s].
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from numpy.typing import NDArray

from .._validate import nan_to_none, require_choice, require_positive
from ..errors import ConfigError, DataQualityWarning, FlycastError, IdentificationError
from ._events import (
    ARM_STOP_SMOOTH_S,
    ARM_STOP_THRESHOLD_RAD_S,
    ArmStopEvent,
    RodStraightEvent,
    detect_arm_stop,
)
from ._metrics import (
    WINDOW_S,
    DeflectionStats,
    PeakToPeak,
    deflection_stats,
    residual_peak_to_peak,
)
from ._plausibility import (
    HANDLE_LENGTH_M,
    MAX_OUT_OF_PLANE_M,
    MAX_RATE_MISMATCH,
    MAX_STROKE_PAUSE_S,
    ROD_LENGTH_M,
    ROD_LENGTH_TOLERANCE,
    Plausibility,
    check_plausibility,
)
from ._signals import RodSignals, detect_rsp, identify_after
from ._sysid import METHODS, STDERR_NAMES, Method, SecondOrderFit
from ._tracks import MAX_GAP_S, TIP_FALLBACKS, TrackInfo, track_columns

if TYPE_CHECKING:
    import pandas as pd

#: Default identification record after the RSP [s]: ~1.8 cycles of the
#: 1.8 Hz first mode of the Table 1 rod (our choice; 1.5-2 cycles suit NLS).
FIT_WINDOW_S = 1.0
#: Default shaping interval T for the arm-stop fallback t_RSP + T [s]: about
#: one damped period of the ~1.8 Hz first mode (our choice; the paper gives none).
SHAPING_INTERVAL_S = 0.5
#: Default least maximum bend of a cast [deg].
MIN_BEND_DEG = 3.0


@dataclass(frozen=True)
class AnalysisSettings:
    """Every setting of the per-trial pipeline (config sections ``tracks`` and ``analysis``).

    Attributes
    ----------
    tip_marker, handle_markers, handle_rigid_body : str, sequence of 2 str, str or None
        Marker choice of :func:`flycast_analysis.analysis.extract_track` (None: its
        heuristics); ``handle_markers`` and ``handle_rigid_body`` are exclusive.
    max_gap_s : float
        Longest occlusion filled by a spline [s].
    lowpass_hz : float or None
        Zero-phase low-pass of the marker paths [Hz]; None = off.
    up_axis : {"Y", "Z"}
        The capture volume's up axis.
    tip_fallback : {"refuse", "farthest"}
        With no marker named like *tip* and none given: refuse the take, or
        take the marker farthest from the others with a warning.
    method : {"nls", "pencil", "paper"}
        Identification method (:func:`flycast_analysis.analysis.fit_second_order`).
    fit_window_s : float
        Identification record length after the RSP [s] (clipped to the record).
    window_s : float
        Residual-vibration window W [s].
    shaping_interval_s : float
        T of the arm-stop fallback t_RSP + T [s].
    min_bend_deg : float
        Least maximum bend of a cast [deg].
    arm_stop_threshold_rad_s, arm_stop_smooth_s, arm_stop_hold_s : float
        Passed to :func:`flycast_analysis.analysis.detect_arm_stop` [rad/s], [s],
        [s] (hold None: its default).
    max_rate_mismatch : float
        Largest |Export Frame Rate / Time-column rate - 1| [-].
    rod_length_tolerance : float
        Relative tolerance of the measured rod length, in (0, 1) [-].
    max_out_of_plane_m : float
        Largest RMS distance of the rod markers from the casting plane [m].
    max_stroke_pause_s : float
        Longest pause of the handle inside one cast [s].
    rod_length_m, handle_length_m : float
        The configured rod, ``sum(rod.length_mm)`` and ``rod.length_mm[0]``
        [m] (defaults: the Table 1 rod of the default config).

    The last six are the thresholds of
    :func:`flycast_analysis.analysis.check_plausibility` (``_plausibility``).
    """

    tip_marker: str | None = None
    handle_markers: Sequence[str] | None = None
    handle_rigid_body: str | None = None
    max_gap_s: float = MAX_GAP_S
    lowpass_hz: float | None = None
    up_axis: str = "Y"
    tip_fallback: str = "refuse"
    method: Method = "free"
    fit_window_s: float = FIT_WINDOW_S
    window_s: float = WINDOW_S
    shaping_interval_s: float = SHAPING_INTERVAL_S
    min_bend_deg: float = MIN_BEND_DEG
    arm_stop_threshold_rad_s: float = ARM_STOP_THRESHOLD_RAD_S
    arm_stop_smooth_s: float = ARM_STOP_SMOOTH_S
    arm_stop_hold_s: float | None = None
    max_rate_mismatch: float = MAX_RATE_MISMATCH
    rod_length_tolerance: float = ROD_LENGTH_TOLERANCE
    max_out_of_plane_m: float = MAX_OUT_OF_PLANE_M
    max_stroke_pause_s: float = MAX_STROKE_PAUSE_S
    rod_length_m: float = ROD_LENGTH_M
    handle_length_m: float = HANDLE_LENGTH_M

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> AnalysisSettings:
        """The settings from the ``tracks`` and ``analysis`` sections (and ``rod.length_mm``).

        Raises
        ------
        ConfigError
            A value of the wrong type or out of range (names the dotted key).
        """
        return cls(**_settings_from_config(cfg))


class _NoFit:
    """The model's fields of a take whose model was not identified: NaN (None in JSON)."""

    f_d_hz = f_n_hz = zeta = omega_n_rad_s = omega_d_rad_s = math.nan
    L2_m = delta0 = delta_dot0 = alpha_1_s = math.nan
    method = None
    stderr: dict[str, float] = {}


_NO_FIT = _NoFit()


@dataclass(frozen=True)
class TrialAnalysis:
    """Everything measured on one trial.

    Attributes
    ----------
    trial : str
        Trial name.
    source_file : str
        The take's file.
    rsp : RodStraightEvent
        Rod straight position.
    rsp_frame : int
        Motive frame number of the sample nearest the RSP.
    fit : SecondOrderFit or None
        Identified first mode (t = 0 at the RSP); None when the take's record
        cannot identify it (a shaped cast leaves too little ringing): the take
        still measures its peak-to-peak, and ``fit_error`` says why.
    fit_window_s : float
        Identification record actually used (clipped to the record) [s].
    arm_stop : ArmStopEvent
        Start of the residual-vibration window.
    peak_to_peak : PeakToPeak
        Tip diameter in [t_stop, t_stop + W].
    peak_to_peak_from_rsp : PeakToPeak
        Tip diameter in [t_RSP, t_RSP + W].
    deflection : DeflectionStats
        Lag-deflection range, RMS and decay rate in [t_stop, t_stop + W].
    window_s : float
        W [s].
    track_info : TrackInfo
        How the track was made.
    n_frames : int
        Frames in the take.
    rate_hz : float
        Frame rate [Hz].
    warnings : tuple of str
        Data-quality notes (reader, track, sysid, metrics).
    plausibility : Plausibility or None
        What the plausibility checks measured (the take passed them).
    track : dict of str to ndarray
        The 2-D track: the columns of :func:`flycast_analysis.analysis.extract_track`'s
        DataFrame, in its order (``pandas.DataFrame(track)`` is that DataFrame; not
        serialised by :meth:`to_dict`).
    """

    trial: str
    source_file: str
    rsp: RodStraightEvent
    rsp_frame: int
    fit: SecondOrderFit | None
    fit_window_s: float
    arm_stop: ArmStopEvent
    peak_to_peak: PeakToPeak
    peak_to_peak_from_rsp: PeakToPeak
    deflection: DeflectionStats
    window_s: float
    track_info: TrackInfo
    n_frames: int
    rate_hz: float
    warnings: tuple[str, ...] = ()
    plausibility: Plausibility | None = None
    track: dict[str, NDArray[Any]] | None = field(default=None, repr=False, compare=False)
    fit_error: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-able summary with stable keys (NaN becomes None; the model's keys are
        None when it was not identified, ``identification_error`` says why)."""
        f = self.fit if self.fit is not None else _NO_FIT
        d: dict[str, Any] = {
            "trial": self.trial,
            "source_file": self.source_file,
            "rsp_time_s": self.rsp.t_s,
            "rsp_frame": self.rsp_frame,
            "rsp_confidence": self.rsp.confidence,
            "f_d_hz": f.f_d_hz,
            "f_n_hz": f.f_n_hz,
            "zeta": f.zeta,
            "omega_n_rad_s": f.omega_n_rad_s,
            "omega_d_rad_s": f.omega_d_rad_s,
            "L2_m": f.L2_m,
            "delta0": f.delta0,
            "delta_dot0": f.delta_dot0,
            "stderr": {k: f.stderr.get(k, math.nan) for k in STDERR_NAMES},
            "arm_stop_time_s": self.arm_stop.t_s,
            "arm_stop_method": self.arm_stop.method,
            "peak_to_peak_m": self.peak_to_peak.value_m,
            "peak_to_peak_from_rsp_m": self.peak_to_peak_from_rsp.value_m,
            "deflection_range_m": self.deflection.range_m,
            "rms_m": self.deflection.rms_m,
            "decay_rate_1_s": self.deflection.decay_rate_1_s,
            "decay_rate_model_1_s": f.alpha_1_s,
            "window_s": self.window_s,
            "identification_method": f.method,
            "identification_error": self.fit_error,
            "fit_window_s": self.fit_window_s,
            "n_frames": self.n_frames,
            "rate_hz": self.rate_hz,
            "tip_marker": self.track_info.tip_marker,
            "handle": self.track_info.handle,
            "warnings": list(self.warnings),
            "details": {
                "rsp": self.rsp.to_dict(),
                "fit": self.fit.to_dict() if self.fit is not None else None,
                "arm_stop": self.arm_stop.to_dict(),
                "peak_to_peak": self.peak_to_peak.to_dict(),
                "peak_to_peak_from_rsp": self.peak_to_peak_from_rsp.to_dict(),
                "deflection": self.deflection.to_dict(),
                "track": self.track_info.to_dict(),
                "plausibility": (
                    self.plausibility.to_dict() if self.plausibility is not None else None
                ),
            },
        }
        return nan_to_none(d)

    def to_json(self) -> str:
        """Deterministic JSON text (sorted keys, no NaN)."""
        return json.dumps(self.to_dict(), sort_keys=True, indent=2, allow_nan=False) + "\n"


def analyze_take(
    data: pd.DataFrame | Any,
    meta: Any = None,
    *,
    trial: str,
    settings: AnalysisSettings | None = None,
) -> TrialAnalysis:
    """Analyse one take: RSP, second-order model, residual-vibration metrics.

    Parameters
    ----------
    data, meta
        As returned by :func:`flycast_analysis.io.read_motive_csv` (or
        :func:`flycast_analysis.io.read_motive_take`: the same analysis, no pandas).
    trial : str
        Trial name (recorded in the result).
    settings : AnalysisSettings, optional
        Every setting of the pipeline; default ``AnalysisSettings()``.

    Returns
    -------
    TrialAnalysis

    Raises
    ------
    TrackError, EventNotFound, IdentificationError
        The messages are prefixed with the take's file. A take that is not a
        plausible single cast of the configured rod (wrong up axis, length
        unit or frame rate, a tip marker on the handle, two casts) is a
        TrackError of :func:`flycast_analysis.analysis.check_plausibility`.

    Warns
    -----
    DataQualityWarning
        Every data-quality note (also in ``TrialAnalysis.warnings``).
    """
    src = str(getattr(meta, "path", "") or "<data>")
    s = settings if settings is not None else AnalysisSettings()
    if s.method not in METHODS:
        raise IdentificationError(
            f"{src}: method must be one of {', '.join(METHODS)}, got {s.method!r}"
        )
    for name, val in (("fit_window_s", s.fit_window_s), ("window_s", s.window_s)):
        if not (isinstance(val, int | float) and val > 0):
            raise IdentificationError(f"{src}: {name} must be > 0, got {val!r}")
    notes: list[str] = [f"reader: {w}" for w in getattr(meta, "warnings", ()) or ()]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", DataQualityWarning)
        try:
            res = _run(data, meta, src, trial, s)
        except FlycastError as exc:
            # name the file in every message (sysid/events work on arrays)
            if exc.args and not str(exc.args[0]).startswith(src):
                exc.args = (f"{src}: {exc.args[0]}", *exc.args[1:])
            raise
    others = [w for w in caught if not issubclass(w.category, DataQualityWarning)]
    notes += [str(w.message) for w in caught if issubclass(w.category, DataQualityWarning)]
    for w in others:
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    for n in notes:
        warnings.warn(n, DataQualityWarning, stacklevel=2)
    return replace(res, warnings=tuple(notes))


def _run(data: Any, meta: Any, src: str, trial: str, s: AnalysisSettings) -> TrialAnalysis:
    track, info = track_columns(
        data,
        meta,
        tip_marker=s.tip_marker,
        handle_markers=s.handle_markers,
        handle_rigid_body=s.handle_rigid_body,
        max_gap_s=s.max_gap_s,
        lowpass_hz=s.lowpass_hz,
        up_axis=s.up_axis,
        tip_fallback=s.tip_fallback,
    )
    # before any event: a wrong axis, unit or rate, or two casts, would make every event wrong
    plausibility = check_plausibility(data, meta, track, info, s)
    fit_window_s, window_s = s.fit_window_s, s.window_s
    thr = s.arm_stop_threshold_rad_s
    sig = RodSignals.from_track(track)
    t = sig.t
    rsp = detect_rsp(sig, math.radians(s.min_bend_deg))
    t_fit_end = min(rsp.t_s + fit_window_s, float(t[-1]))
    if s.method != "free" and t_fit_end < rsp.t_s + fit_window_s - 0.5 / info.rate_hz:
        warnings.warn(
            f"identification record clipped to {t_fit_end - rsp.t_s:.3f} s by the record end "
            f"(fit_window_s = {fit_window_s} s)",
            DataQualityWarning,
            stacklevel=2,
        )
    stop = detect_arm_stop(
        t,
        sig.handle_angle,
        after_t_s=rsp.t_s,
        threshold_rad_s=thr,
        smooth_s=s.arm_stop_smooth_s,
        hold_s=s.arm_stop_hold_s,
        fallback_t_s=rsp.t_s + s.shaping_interval_s,
    )
    fit: SecondOrderFit | None = None
    fit_error: str | None = None
    try:
        if s.method == "free":
            # the free decay from the arm stop to the record end; fit_window_s is that length
            from ._sysid_free import fit_free_from_track  # loaded only by the runs that use it

            fit = fit_free_from_track(track, rsp.t_s, stop.t_s, stop.method)
            t_fit_end = rsp.t_s + (float(t[-1]) - stop.t_s)
        else:
            fit = identify_after(sig, rsp.t_s, t_fit_end, s.method)
    except IdentificationError as exc:
        # a take whose ringing is too small to identify (a well-shaped cast) still
        # measures its residual: keep it, say why it has no model
        fit_error = str(exc)
        warnings.warn(
            f"the model was not identified ({fit_error}); the take keeps its peak-to-peak",
            DataQualityWarning,
            stacklevel=2,
        )
    if stop.method == "fallback":
        warnings.warn(
            f"the arm never stops by the speed test ({thr} rad/s); window starts at "
            f"t_RSP + T = {stop.t_s:.4f} s",
            DataQualityWarning,
            stacklevel=2,
        )
    ptp = residual_peak_to_peak(sig.tip_x, sig.tip_y, t, stop.t_s, window_s)
    ptp_rsp = residual_peak_to_peak(sig.tip_x, sig.tip_y, t, rsp.t_s, window_s)
    defl = deflection_stats(sig.lag_deflection_m, t, stop.t_s, window_s)
    frames = getattr(meta, "frames", None)
    rsp_frame = (
        int(frames[rsp.index]) if frames is not None and len(frames) == t.size else rsp.index
    )
    return TrialAnalysis(
        trial=trial,
        source_file=src,
        rsp=rsp,
        rsp_frame=rsp_frame,
        fit=fit,
        fit_window_s=float(t_fit_end - rsp.t_s),
        arm_stop=stop,
        peak_to_peak=ptp,
        peak_to_peak_from_rsp=ptp_rsp,
        deflection=defl,
        window_s=float(window_s),
        track_info=info,
        n_frames=int(t.size),
        rate_hz=float(info.rate_hz),
        plausibility=plausibility,
        track=track,
        fit_error=fit_error,
    )


def analyze_file(
    path: str | Path, *, trial: str | None = None, settings: AnalysisSettings | None = None
) -> TrialAnalysis:
    """Read a take (Motive CSV or C3D) and analyse it (:func:`analyze_take`).

    The reader is chosen by the suffix (:func:`flycast_analysis.io.read_take`)
    and reads arrays, without pandas. ``trial`` defaults to the file stem.

    The up axis: a C3D file that states one (``POINT:Y_SCREEN``) is analysed
    with it, over ``settings.up_axis`` (a reader warning says so when they
    differ); ``TrackInfo.up_axis`` is the one used and, for a C3D take,
    ``TrackInfo.choices`` says where it came from.
    """
    from ..io import read_take

    s = settings if settings is not None else AnalysisSettings()
    data, meta = read_take(path, up_axis=s.up_axis)
    file_up = (
        getattr(meta, "up_axis", None) if getattr(meta, "up_axis_source", "") == "file" else None
    )
    if file_up is not None and file_up != s.up_axis:
        s = replace(s, up_axis=file_up)
    res = analyze_take(data, meta, trial=trial or Path(path).stem, settings=s)
    source = getattr(meta, "up_axis_source", None)
    if source is None:  # a Motive CSV: it states no up axis
        return res
    where = (
        f"the file's POINT:Y_SCREEN {meta.screen_axes[1]}"  # type: ignore[union-attr]
        if file_up is not None
        else "tracks.up_axis; the file states none"
    )
    info = replace(
        res.track_info, choices=f"{res.track_info.choices}; up axis = {s.up_axis} ({where})"
    )
    return replace(res, track_info=info)


_TRACK_KEYS = (
    "tip_marker",
    "handle_markers",
    "handle_rigid_body",
    "max_gap_s",
    "lowpass_hz",
    "up_axis",
    "tip_fallback",
)
_ANALYSIS_KEYS = (
    "method",
    "fit_window_s",
    "window_s",
    "shaping_interval_s",
    "min_bend_deg",
    "arm_stop_threshold_rad_s",
    "arm_stop_smooth_s",
    "arm_stop_hold_s",
    "max_rate_mismatch",
    "rod_length_tolerance",
    "max_out_of_plane_m",
    "max_stroke_pause_s",
)


def _settings_from_config(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """The fields of :class:`AnalysisSettings` from the ``tracks`` and ``analysis`` sections."""
    tr = dict(cfg.get("tracks") or {})
    an = dict(cfg.get("analysis") or {})
    out: dict[str, Any] = {}
    for key in ("tip_marker", "handle_rigid_body"):
        v = tr.get(key)
        if v is not None and not isinstance(v, str):
            raise ConfigError(f"tracks.{key} must be a marker name or null, got {v!r}")
        out[key] = v
    hm = tr.get("handle_markers")
    if hm is not None:
        if isinstance(hm, str):
            hm = [s.strip() for s in hm.split(",")]
        if not (isinstance(hm, list) and len(hm) == 2 and all(isinstance(s, str) for s in hm)):
            raise ConfigError(f"tracks.handle_markers must be two marker names or null, got {hm!r}")
    out["handle_markers"] = hm
    if hm is not None and out["handle_rigid_body"] is not None:
        raise ConfigError("tracks.handle_markers and tracks.handle_rigid_body are exclusive")
    out["max_gap_s"] = require_positive(
        tr.get("max_gap_s", MAX_GAP_S), "tracks.max_gap_s", allow_zero=True
    )
    lp = tr.get("lowpass_hz")
    out["lowpass_hz"] = None if lp is None else require_positive(lp, "tracks.lowpass_hz")
    out["up_axis"] = require_choice(tr.get("up_axis", "Y"), "tracks.up_axis", ("Y", "Z"))
    out["tip_fallback"] = require_choice(
        tr.get("tip_fallback", "refuse"), "tracks.tip_fallback", TIP_FALLBACKS
    )
    out["method"] = require_choice(an.get("method", "nls"), "analysis.method", METHODS)
    for key, default in (
        ("fit_window_s", FIT_WINDOW_S),
        ("window_s", WINDOW_S),
        ("shaping_interval_s", SHAPING_INTERVAL_S),
        ("min_bend_deg", MIN_BEND_DEG),
        ("arm_stop_threshold_rad_s", ARM_STOP_THRESHOLD_RAD_S),
        ("arm_stop_smooth_s", ARM_STOP_SMOOTH_S),
    ):
        out[key] = require_positive(an.get(key, default), f"analysis.{key}")
    hold = an.get("arm_stop_hold_s")
    out["arm_stop_hold_s"] = (
        None if hold is None else require_positive(hold, "analysis.arm_stop_hold_s")
    )
    for key, default in (
        ("max_out_of_plane_m", MAX_OUT_OF_PLANE_M),
        ("max_stroke_pause_s", MAX_STROKE_PAUSE_S),
    ):
        out[key] = require_positive(an.get(key, default), f"analysis.{key}")
    for key, default in (
        ("max_rate_mismatch", MAX_RATE_MISMATCH),
        ("rod_length_tolerance", ROD_LENGTH_TOLERANCE),
    ):
        v = require_positive(an.get(key, default), f"analysis.{key}")
        if not v < 1:  # a relative tolerance of 1 or more lets a zero or absent length pass
            raise ConfigError(f"analysis.{key} must be in (0, 1), got {an.get(key)!r}")
        out[key] = v
    out["rod_length_m"], out["handle_length_m"] = _rod_lengths(cfg.get("rod") or {})
    unknown = sorted(set(tr) - set(_TRACK_KEYS)) + sorted(set(an) - set(_ANALYSIS_KEYS))
    if unknown:
        raise ConfigError(f"unknown tracks/analysis config key {unknown[0]!r}")
    return out


def _rod_lengths(rod: Mapping[str, Any]) -> tuple[float, float]:
    """(sum of ``rod.length_mm``, its first link) [m]; the Table 1 rod when absent."""
    lengths = rod.get("length_mm")
    if lengths is None:
        return ROD_LENGTH_M, HANDLE_LENGTH_M
    if not (isinstance(lengths, list | tuple) and lengths):
        raise ConfigError(f"rod.length_mm must be a list of link lengths [mm], got {lengths!r}")
    mm = [require_positive(v, f"rod.length_mm[{i}]") for i, v in enumerate(lengths)]
    return math.fsum(mm) / 1000.0, mm[0] / 1000.0


__all__ = [
    "FIT_WINDOW_S",
    "SHAPING_INTERVAL_S",
    "AnalysisSettings",
    "TrialAnalysis",
    "analyze_file",
    "analyze_take",
]
