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
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

from numpy.typing import NDArray

from .._validate import nan_to_none
from ..errors import DataQualityWarning, FlycastError, IdentificationError
from ._events import (
    ArmStopEvent,
    RodStraightEvent,
    detect_arm_stop,
)
from ._metrics import (
    DeflectionStats,
    PeakToPeak,
    deflection_stats,
    residual_peak_to_peak,
)
from ._plausibility import Plausibility, check_plausibility
from ._settings import AnalysisSettings
from ._signals import RodSignals, detect_rsp, identify_after
from ._sysid import METHODS, STDERR_NAMES, SecondOrderFit
from ._tracks import TrackInfo, track_columns

if TYPE_CHECKING:
    import pandas as pd


class _NoFit:
    """The model's fields of a take whose model was not identified: NaN (None in JSON)."""

    f_d_hz = f_n_hz = zeta = omega_n_rad_s = omega_d_rad_s = math.nan
    L2_m = delta0 = delta_dot0 = alpha_1_s = math.nan
    method = None
    stderr: ClassVar[dict[str, float]] = {}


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
            from ._sysid import fit_free_from_track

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


__all__ = [
    "TrialAnalysis",
    "analyze_file",
    "analyze_take",
]
