"""The rod signals every measurement reads, and the steps both measurement paths share.

A Motive take (through its track, :func:`flycast_analysis.analysis.extract_track`)
and a simulated cast (:func:`flycast_analysis.analysis.measure_sim`) are measured
the same way: from one :class:`RodSignals` the RSP is found
(:func:`detect_rsp`), the second-order model is identified on a record after it
(:func:`identify_after`), the arm stop is found and the residual peak-to-peak is
measured (:func:`flycast_analysis.analysis.residual_peak_to_peak`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from ._events import MIN_BEND_RAD, RodStraightEvent, detect_rod_straight
from ._sysid import Method, SecondOrderFit, fit_second_order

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
    def from_track(cls, track: pd.DataFrame) -> RodSignals:
        """The signals of a track (:func:`flycast_analysis.analysis.extract_track` columns)."""
        return cls(
            t=track["t"].to_numpy(),
            handle_angle=track["handle_angle"].to_numpy(),
            chord_angle=track["chord_angle"].to_numpy(),
            lag_deflection_m=track["lag_deflection_m"].to_numpy(),
            chord_length_m=track["chord_length_m"].to_numpy(),
            tip_x=track["tip_x"].to_numpy(),
            tip_y=track["tip_y"].to_numpy(),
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
