"""The rod signals every measurement reads, and the steps both measurement paths share.

A Motive take (through its track, :func:`flycast_analysis.analysis.extract_track`)
and a simulated cast (:func:`flycast_analysis.analysis.measure_sim`) are measured
the same way: from one :class:`RodSignals` the RSP is found
(:func:`detect_rsp`), the second-order model is identified on a record after it
(:func:`identify_after`), the arm stop is found and the residual peak-to-peak is
measured (:func:`flycast_analysis.analysis.residual_peak_to_peak`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ._events import MIN_BEND_RAD, RodStraightEvent, detect_rod_straight
from ._sysid import Method, SecondOrderFit, fit_second_order

if TYPE_CHECKING:
    import pandas as pd

_F64 = NDArray[np.float64]

#: Tolerance on the record end of :func:`identify_after` [s]: a sample within it
#: of ``t_end_s`` is still in the record (float round-off of t_RSP + window).
RECORD_END_TOL_S = 1e-9


@dataclass(frozen=True)
class RodSignals:
    """The rod in its casting plane on one time base, as the measurements read it.

    Attributes
    ----------
    t : ndarray
        Time [s], strictly increasing.
    handle_angle : ndarray
        Handle axis direction from +x [rad].
    chord_angle : ndarray
        Direction of the handle butt -> tip chord from +x [rad].
    lag_deflection_m : ndarray
        Lag deflection of the tip from the handle axis [m] (> 0 when the tip
        trails a handle turning counter-clockwise).
    chord_length_m : ndarray
        Butt-to-tip distance [m].
    tip_x, tip_y : ndarray
        Tip position in the cast frame [m].
    """

    t: _F64
    handle_angle: _F64
    chord_angle: _F64
    lag_deflection_m: _F64
    chord_length_m: _F64
    tip_x: _F64
    tip_y: _F64

    @classmethod
    def from_track(cls, track: pd.DataFrame | Mapping[str, Any]) -> RodSignals:
        """The signals of a track (:func:`flycast_analysis.analysis.extract_track` columns,
        as a DataFrame or as :func:`flycast_analysis.analysis.track_columns` arrays)."""
        return cls(
            t=np.asarray(track["t"]),
            handle_angle=np.asarray(track["handle_angle"]),
            chord_angle=np.asarray(track["chord_angle"]),
            lag_deflection_m=np.asarray(track["lag_deflection_m"]),
            chord_length_m=np.asarray(track["chord_length_m"]),
            tip_x=np.asarray(track["tip_x"]),
            tip_y=np.asarray(track["tip_y"]),
        )


def detect_rsp(signals: RodSignals, min_bend_rad: float = MIN_BEND_RAD) -> RodStraightEvent:
    """The rod straight position: :func:`flycast_analysis.analysis.detect_rod_straight`
    on the handle and chord angles.

    Raises
    ------
    EventNotFound
        The rod never straightens after a bend of at least ``min_bend_rad`` [rad].
    """
    return detect_rod_straight(
        signals.t, signals.handle_angle, signals.chord_angle, min_bend_rad=min_bend_rad
    )


def identify_after(
    signals: RodSignals, t0_s: float, t_end_s: float, method: Method, step: int = 1
) -> SecondOrderFit:
    """The second-order model of the lag deflection on the record [t0_s, t_end_s].

    Parameters
    ----------
    signals : RodSignals
    t0_s : float
        Record start [s]; the fitted time is shifted so that t0_s is 0.
    t_end_s : float
        Last time in the record [s] (a sample up to :data:`RECORD_END_TOL_S`
        later still counts).
    method : {"nls", "pencil", "paper"}
        Identification method (:func:`flycast_analysis.analysis.fit_second_order`).
    step : int
        Use every ``step``-th sample of the record, from its first (>= 1).

    Raises
    ------
    IdentificationError
        From :func:`flycast_analysis.analysis.fit_second_order` (too few samples or
        cycles, no oscillation, ...).
    """
    t = signals.t
    sel = (t >= t0_s) & (t <= t_end_s + RECORD_END_TOL_S)
    return fit_second_order(
        t[sel][::step] - t0_s,
        signals.lag_deflection_m[sel][::step],
        signals.chord_length_m[sel][::step],
        method=method,
    )


__all__ = ["RECORD_END_TOL_S", "RodSignals", "detect_rsp", "identify_after"]
