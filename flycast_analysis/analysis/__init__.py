"""Take -> track -> RSP and arm stop -> second-order model -> residual metrics.

The stages, in the order a take goes through them:

* ``_tracks`` (:func:`extract_track`, or :func:`track_columns` for the same
  track as arrays without pandas; marker choice in ``_tracks_choice``,
  rigid-body axes in ``_track_geometry``, the track file in ``_track_file``): the rod in its
  casting plane, tip and handle axis [m], [rad];
* ``_plausibility`` (:func:`check_plausibility`): is the take a plausible single
  cast of the configured rod (up axis, length unit, frame rate, tip marker,
  one cast)? Refused with the fix if not;
* ``_events`` (:func:`detect_rod_straight`, :func:`detect_arm_stop`): the RSP
  and the arm stop;
* ``_sysid`` (:func:`fit_second_order`; the estimators in ``_sysid_methods``):
  the first mode's omega_n [rad/s] and zeta after the RSP, a :class:`SecondOrderFit`
  whose :meth:`~SecondOrderFit.model` is the one model type the shaping consumes
  (:class:`SecondOrderModel`, ``_model``);
* ``_metrics`` (:func:`residual_peak_to_peak`, :func:`deflection_stats`): the
  residual vibration;
* ``_signals`` (:class:`RodSignals`, :func:`detect_rsp`, :func:`identify_after`):
  the signals every measurement reads and the steps a take and a simulated cast
  share;
* ``_settings`` (:class:`AnalysisSettings`): every setting of the pipeline, from
  the ``tracks`` and ``analysis`` sections;
* ``_plausibility`` (:func:`check_plausibility`): is the take a plausible cast of
  the configured rod (the up axis, the length unit, one cast per take);
* ``_pipeline`` (:func:`analyze_take`, :func:`analyze_file`): all of the above on
  one take, with one :class:`AnalysisSettings` -> :class:`TrialAnalysis`;
* ``_sim_measure`` (:func:`sim_signals`, :func:`measure_sim`): the same steps on a
  simulated cast.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import attach

if TYPE_CHECKING:
    from ._decay_modes import fit_decay_mode, fit_free_modes
    from ._events import (
        ARM_STOP_SMOOTH_S,
        ARM_STOP_THRESHOLD_RAD_S,
        ArmStopEvent,
        RodStraightEvent,
        angular_speed,
        detect_arm_stop,
        detect_rod_straight,
        wrap_angle,
    )
    from ._filters import (
        butter_lowpass_sos,
        find_peaks_prominence,
        savgol_filter_interp,
        sosfiltfilt,
    )
    from ._metrics import (
        WINDOW_S,
        DeflectionStats,
        PeakToPeak,
        alternating_extrema,
        decay_rate,
        deflection_stats,
        point_set_diameter,
        residual_peak_to_peak,
    )
    from ._model import SecondOrderModel
    from ._pipeline import TrialAnalysis, analyze_file, analyze_take
    from ._plausibility import Plausibility, check_plausibility
    from ._settings import FIT_WINDOW_S, SHAPING_INTERVAL_S, AnalysisSettings
    from ._signals import RodSignals, detect_rsp, identify_after
    from ._sim_measure import (
        PEAK_TO_PEAK_READINGS,
        PeakToPeakReading,
        SimMeasurement,
        chain_signals,
        measure_sim,
        sim_signals,
        stop_peak_to_peak,
        tip_lag,
    )
    from ._sysid import (
        METHODS,
        STDERR_NAMES,
        Method,
        SecondOrderFit,
        fit_free_from_track,
        fit_second_order,
    )
    from ._sysid_backbone import BackbonePoint, free_decay_backbone
    from ._sysid_free import fit_free_decay, free_signal
    from ._sysid_methods import matrix_pencil
    from ._track_file import read_track_parquet, write_track_parquet
    from ._tracks import (
        MAX_GAP_S,
        TrackInfo,
        extract_track,
        fill_short_gaps,
        sanitize_name,
        track_columns,
    )


__all__ = [
    "ARM_STOP_SMOOTH_S",
    "ARM_STOP_THRESHOLD_RAD_S",
    "FIT_WINDOW_S",
    "MAX_GAP_S",
    "METHODS",
    "PEAK_TO_PEAK_READINGS",
    "SHAPING_INTERVAL_S",
    "STDERR_NAMES",
    "WINDOW_S",
    "AnalysisSettings",
    "ArmStopEvent",
    "BackbonePoint",
    "DeflectionStats",
    "Method",
    "PeakToPeak",
    "PeakToPeakReading",
    "Plausibility",
    "RodSignals",
    "RodStraightEvent",
    "SecondOrderFit",
    "SecondOrderModel",
    "SimMeasurement",
    "TrackInfo",
    "TrialAnalysis",
    "alternating_extrema",
    "analyze_file",
    "analyze_take",
    "angular_speed",
    "butter_lowpass_sos",
    "chain_signals",
    "check_plausibility",
    "decay_rate",
    "deflection_stats",
    "detect_arm_stop",
    "detect_rod_straight",
    "detect_rsp",
    "extract_track",
    "fill_short_gaps",
    "find_peaks_prominence",
    "fit_decay_mode",
    "fit_free_decay",
    "fit_free_from_track",
    "fit_free_modes",
    "fit_second_order",
    "free_decay_backbone",
    "free_signal",
    "identify_after",
    "matrix_pencil",
    "measure_sim",
    "point_set_diameter",
    "read_track_parquet",
    "residual_peak_to_peak",
    "sanitize_name",
    "savgol_filter_interp",
    "sim_signals",
    "sosfiltfilt",
    "stop_peak_to_peak",
    "tip_lag",
    "track_columns",
    "wrap_angle",
    "write_track_parquet",
]

__getattr__, __dir__ = attach(__name__, __file__)
