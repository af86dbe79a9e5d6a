"""The measurement of a simulated cast (for the iterative studies), by the take's steps.

:func:`sim_signals` reads the :class:`RodSignals` of a simulation exactly
(the handle angle theta_1, the J0 -> Jn chord, the tip's lag deflection in the
handle frame); :func:`measure_sim` then takes the same steps as a Motive take
(:mod:`._signals`): the RSP, the second-order model on a record after it
(subsampled to the camera rate by default), the arm stop, and the residual
peak-to-peak of the tip path in two readings (:data:`PEAK_TO_PEAK_READINGS`).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray

from ..errors import ConfigError, DataQualityWarning, IdentificationError
from ._events import RodStraightEvent, detect_arm_stop
from ._metrics import WINDOW_S, PeakToPeak, residual_peak_to_peak
from ._signals import RodSignals, detect_rsp, identify_after
from ._sysid import SecondOrderFit

if TYPE_CHECKING:  # a type only: measuring a simulation needs no simulator
    from ..sim import SimResult

_F64 = NDArray[np.float64]
PeakToPeakReading = Literal["rsp", "arm_stop"]
#: "rsp": the tip path from the RSP to the end of the record (the paper: "the
#: peak-to-peak value after the RSP"); "arm_stop": the analysis pipeline's
#: window, W seconds from the arm stop.
PEAK_TO_PEAK_READINGS: tuple[str, ...] = ("rsp", "arm_stop")


# ------------------------------------------------------ measuring a sim
def tip_lag(sim: SimResult) -> tuple[_F64, _F64, _F64]:
    """Tip lag deflection, chord angle and chord length of a simulated cast.

    Returns
    -------
    lag_m : ndarray
        Lag deflection of the tip in the handle frame [m]: minus the
        counter-clockwise-positive displacement of the tip J_n perpendicular
        to the handle axis, measured from J0 (the sysid convention: > 0 when
        the tip trails a handle accelerating counter-clockwise).
    chord_angle : ndarray
        Direction of J0 -> J_n from +x [rad].
    chord_length_m : ndarray
        |J0 -> J_n| [m].
    """
    h = sim.theta[:, 0]
    dx = sim.joint_x[:, -1] - sim.joint_x[:, 0]
    dy = sim.joint_y[:, -1] - sim.joint_y[:, 0]
    perp = -np.sin(h) * dx + np.cos(h) * dy
    return -perp, np.arctan2(dy, dx), np.hypot(dx, dy)


def sim_signals(sim: SimResult) -> RodSignals:
    """The :class:`RodSignals` of a simulated cast, at the integration step.

    The handle angle is theta_1, the chord J0 -> Jn and the lag deflection that
    of :func:`tip_lag`; the tip is Jn.
    """
    return chain_signals(
        sim.t, sim.theta[:, 0], sim.joint_x[:, 0], sim.joint_y[:, 0], sim.tip_x, sim.tip_y
    )


def chain_signals(
    t: _F64, handle_angle: _F64, butt_x: _F64, butt_y: _F64, tip_x: _F64, tip_y: _F64
) -> RodSignals:
    """The :class:`RodSignals` of a simulated rod from its handle angle [rad], butt J0 and
    tip Jn [m] at the times ``t`` [s] (what :func:`sim_signals` reads off a
    SimResult; a batch's light tip and wrist tracks give the same)."""
    dx = tip_x - butt_x
    dy = tip_y - butt_y
    perp = -np.sin(handle_angle) * dx + np.cos(handle_angle) * dy
    return RodSignals(t, handle_angle, np.arctan2(dy, dx), -perp, np.hypot(dx, dy), tip_x, tip_y)


def stop_peak_to_peak(
    signals: RodSignals, traj_end_s: float, *, window_s: float = WINDOW_S
) -> tuple[PeakToPeak, RodStraightEvent, float]:
    """The peak-to-peak over ``window_s`` from the arm stop, as :func:`measure_sim` reads it.

    Only the steps that reading needs (the RSP, the arm stop after it, the
    window), so a study of many casts pays no identification and no RSP
    reading. Returns the peak-to-peak, the RSP and the arm stop time [s].

    Raises
    ------
    EventNotFound
        The rod never straightens.
    TrackError
        No finite tip sample in the window.
    """
    rsp = detect_rsp(signals)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataQualityWarning)  # measure_sim lists them; none here
        stop = detect_arm_stop(
            signals.t, signals.handle_angle, after_t_s=rsp.t_s, fallback_t_s=float(traj_end_s)
        )
        p2p = residual_peak_to_peak(signals.tip_x, signals.tip_y, signals.t, stop.t_s, window_s)
    return p2p, rsp, float(stop.t_s)


@dataclass(frozen=True)
class SimMeasurement:
    """What the analysis pipeline measures on one simulated cast.

    Attributes
    ----------
    rsp : RodStraightEvent
        The rod straight position.
    fit : SecondOrderFit or None
        The model fitted to the lag deflection from the RSP to the record end
        (None if it could not be identified; see ``fit_error``).
    fit_error : str or None
        Why the identification failed.
    arm_stop_t_s : float
        Arm stop [s] (:func:`detect_arm_stop`, fallback: the trajectory end).
    p2p_rsp : PeakToPeak
        Peak-to-peak of the tip path from the RSP to the record end [m].
    p2p_stop : PeakToPeak
        Peak-to-peak over ``window_s`` from the arm stop [m].
    x0_measured : tuple of 2 floats
        The simulated lag deflection and its rate at the RSP over the mean
        chord L2 [rad, rad/s] (the model state read off the record instead of
        the fit, whose free-response model is biased by the forced motion
        right after the RSP).
    warnings : tuple of str
        Data-quality messages raised while measuring (sysid, metrics).
    """

    rsp: RodStraightEvent
    fit: SecondOrderFit | None
    fit_error: str | None
    arm_stop_t_s: float
    p2p_rsp: PeakToPeak
    p2p_stop: PeakToPeak
    x0_measured: tuple[float, float] = (math.nan, math.nan)
    warnings: tuple[str, ...] = ()

    def x0(self, source: str = "fit") -> tuple[float, float]:
        """(delta0 [rad], delta_dot0 [rad/s]) at the RSP: from the fit, or "measured"."""
        if source == "measured":
            return self.x0_measured
        if source != "fit":
            raise ConfigError(f"x0 source must be 'fit' or 'measured', got {source!r}")
        if self.fit is None:
            raise IdentificationError(str(self.fit_error))
        return (self.fit.delta0, self.fit.delta_dot0)

    def peak_to_peak_m(self, reading: str) -> float:
        """The peak-to-peak [m] in ``reading`` ("rsp" or "arm_stop")."""
        if reading not in PEAK_TO_PEAK_READINGS:
            raise ConfigError(
                f"peak-to-peak reading must be one of {PEAK_TO_PEAK_READINGS}, got {reading!r}"
            )
        return self.p2p_rsp.value_m if reading == "rsp" else self.p2p_stop.value_m

    def to_dict(self) -> dict[str, Any]:
        """JSON-able plain types."""
        return {
            "rsp": self.rsp.to_dict(),
            "fit": self.fit.to_dict() if self.fit is not None else None,
            "fit_error": self.fit_error,
            "arm_stop_time_s": self.arm_stop_t_s,
            "peak_to_peak_rsp": self.p2p_rsp.to_dict(),
            "peak_to_peak_arm_stop": self.p2p_stop.to_dict(),
            "x0_measured": list(self.x0_measured),
            "warnings": list(self.warnings),
        }


def measure_sim(
    sim: SimResult,
    traj_end_s: float,
    *,
    sysid_method: str | None = "nls",
    window_s: float = WINDOW_S,
    sysid_rate_hz: float | None = None,
    fit_start: str = "rsp",
    fit_window_s: float | None = None,
) -> SimMeasurement:
    """Detect the RSP, identify the model and measure the peak-to-peak on one sim.

    Parameters
    ----------
    sim : SimResult
    traj_end_s : float
        End of the commanded trajectory [s] (fallback for the arm stop).
    sysid_method : {"nls", "pencil", "paper", "free"} or None
        Identification method; None identifies nothing (``fit`` None): what a
        study needs that reads only the events and the peak-to-peak, and the
        identification is most of a measurement's cost.
    window_s : float
        Peak-to-peak window from the arm stop [s].
    sysid_rate_hz : float, optional
        Rate the lag deflection is subsampled to for the identification
        [Hz] (every k-th sample, k = round(sim rate / rate)); None = the
        simulator's rate. 120 Hz is the camera rate of the paper and keeps the
        matrix pencil cheap (its SVD grows with the square of the samples).
    fit_start : {"rsp", "arm_stop"}
        Where the identified record starts: at the RSP (the paper; the first
        part is then forced by the decelerating or shaped wrist, which the
        free-response model does not contain), or at the arm stop (a free
        decay; the fit's delta0, delta_dot0 then refer to the arm stop, so
        use ``x0_measured``).
    fit_window_s : float, optional
        Length of the identified record [s]; None = to the end of the record.
        Section 4.2 approximates the tip "during the time interval
        [t_s, t_s + T]", which this reads as a window of about T.

    Raises
    ------
    EventNotFound
        The rod never straightens.

    Notes
    -----
    Identification failures do not raise: ``fit`` is None and ``fit_error``
    says why (a shaped cast may leave too little vibration to identify).
    DataQualityWarnings from sysid and metrics are caught and listed.
    """
    sig = sim_signals(sim)
    t = sig.t
    rsp = detect_rsp(sig)
    msgs: list[str] = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", DataQualityWarning)
        stop = detect_arm_stop(
            t, sig.handle_angle, after_t_s=rsp.t_s, fallback_t_s=float(traj_end_s)
        )
        if fit_start not in ("rsp", "arm_stop"):
            raise ConfigError(f"fit_start must be 'rsp' or 'arm_stop', got {fit_start!r}")
        t0 = rsp.t_s if fit_start == "rsp" else stop.t_s
        k = int(np.searchsorted(t, t0))
        k_end = t.size if fit_window_s is None else int(np.searchsorted(t, t0 + fit_window_s))
        if sysid_method == "free":
            # the free decay: arm stop to record end (sysid_free); x0 at the RSP below
            t0, k, k_end = stop.t_s, int(np.searchsorted(t, stop.t_s)), t.size
        step = 1
        if sysid_rate_hz is not None:
            step = max(1, round(1.0 / (float(t[1] - t[0]) * sysid_rate_hz)))
        fit: SecondOrderFit | None = None
        err: str | None = None
        # the record is samples k ... k_end - 1 (its last time, or empty)
        t_last = float(t[k_end - 1]) if k_end > k else t0 - 1.0
        if sysid_method is None:
            err = "not identified (no identification method asked for)"
        else:
            try:
                fit = identify_after(sig, t0, t_last, sysid_method, step)  # type: ignore[arg-type]
            except IdentificationError as exc:
                err = str(exc)
        p_rsp = residual_peak_to_peak(sig.tip_x, sig.tip_y, t, rsp.t_s, float(t[-1] - rsp.t_s))
        p_stop = residual_peak_to_peak(sig.tip_x, sig.tip_y, t, stop.t_s, window_s)
    for w in caught:
        if issubclass(w.category, DataQualityWarning):
            msgs.append(str(w.message))
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    lag = sig.lag_deflection_m
    L2 = float(np.mean(sig.chord_length_m[int(np.searchsorted(t, rsp.t_s)) :]))
    rate = np.gradient(lag, t)
    x0m = (float(np.interp(rsp.t_s, t, lag)) / L2, float(np.interp(rsp.t_s, t, rate)) / L2)
    if fit is not None and sysid_method == "free":
        from dataclasses import replace

        fit = replace(fit, delta0=x0m[0], delta_dot0=x0m[1])
    return SimMeasurement(rsp, fit, err, float(stop.t_s), p_rsp, p_stop, x0m, tuple(msgs))
