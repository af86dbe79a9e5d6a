"""The backbone of a free decay: damping ratio and frequency against amplitude.

A nonlinear free decay has no single zeta: its decay rate and frequency
depend on the amplitude, and the curves zeta(A), f_d(A) (the *backbone* and
*damping curve* of Feldman's FREEVIB, Mech. Syst. Signal Process. 8(2), 1994)
describe it. FREEVIB reads them from the Hilbert transform's instantaneous
amplitude and frequency; with the 2-6 cycles of a cast record at 120 Hz and a
second mode beside the first, the Hilbert transform's end effects and the
band-pass that isolates the mode take most of the record. This module reads
the same curves parametrically instead: the free-decay model of
:mod:`flycast_analysis.analysis._sysid_free` (offset + up to two damped
sinusoids) is fitted on short windows (``window_cycles`` damped periods) slid
along the record, and each window gives one point (A, zeta, f_d) with A the
first mode's amplitude at the window centre [rad] (the chord's bend angle by
default). A window's zeta is the mean decay over the amplitudes it spans, so
the curve is smoothed over about one window.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from ..errors import IdentificationError
from ._decay_modes import fit_decay_mode
from ._sysid_free import SIGNAL, free_signal

#: Window length in damped periods (heuristic: 1.5, enough for the second
#: mode to be fitted beside the first, short enough to resolve the curve).
WINDOW_CYCLES = 1.5
#: Window step in damped periods.
STEP_CYCLES = 0.25


@dataclass(frozen=True)
class BackbonePoint:
    """One window of :func:`free_decay_backbone`.

    Attributes
    ----------
    t_mid_s : float
        Window centre from the record start [s].
    amplitude_rad : float
        First-mode amplitude at the window centre [rad].
    zeta : float
        Damping ratio over the window [-].
    f_d_hz : float
        Damped frequency over the window [Hz].
    zeta_se : float
        Jacobian standard error of zeta (residual-correlation corrected) [-].
    """

    t_mid_s: float
    amplitude_rad: float
    zeta: float
    f_d_hz: float
    zeta_se: float

    def to_dict(self) -> dict[str, float]:
        """Plain floats, for JSON."""
        return asdict(self)


def free_decay_backbone(
    t: Any,
    y: Any,
    chord_length_m: Any,
    *,
    signal: str = SIGNAL,
    window_cycles: float = WINDOW_CYCLES,
    step_cycles: float = STEP_CYCLES,
    max_modes: int = 2,
    pencil_order: int = 10,
) -> list[BackbonePoint]:
    """Damping ratio and frequency against amplitude along a free decay.

    Parameters
    ----------
    t : array_like, shape (N,)
        Time [s], uniform, strictly increasing (the record starts at the arm stop).
    y : array_like, shape (N,)
        Tip lag deflection [m].
    chord_length_m : float or array_like
        Handle-to-tip chord [m].
    signal : {"bend", "lag"}
        Fitted coordinate (:func:`~flycast_analysis.analysis.fit_free_decay`).
    window_cycles, step_cycles : float
        Window length and step in damped periods of the whole record's first mode (> 0).
    max_modes, pencil_order : int
        As in :func:`~flycast_analysis.analysis.fit_free_decay`.

    Returns
    -------
    list of BackbonePoint
        In time order (so, for a decaying record, in falling amplitude).
        Windows that cannot be fitted or that report another mode (frequency
        off by more than 20 % from the whole record's) are left out.

    Raises
    ------
    IdentificationError
        Bad window settings, or the whole record has no mode.
    """
    if not (math.isfinite(window_cycles) and window_cycles > 0):
        raise IdentificationError(f"window_cycles must be > 0, got {window_cycles!r}")
    if not (math.isfinite(step_cycles) and step_cycles > 0):
        raise IdentificationError(f"step_cycles must be > 0, got {step_cycles!r}")
    tt = np.asarray(t, dtype=float).ravel()
    tt = tt - tt[0]
    d, _ = free_signal(y, chord_length_m, signal)
    w0 = fit_decay_mode(tt, d, max_modes=max_modes, pencil_order=pencil_order)[1]
    period = 2 * math.pi / w0
    length, step = window_cycles * period, step_cycles * period
    out: list[BackbonePoint] = []
    start = 0.0
    while start + length <= tt[-1] + 1e-9:
        sel = (tt >= start - 1e-9) & (tt <= start + length + 1e-9)
        try:
            al, w, amp0, se_z = fit_decay_mode(
                tt[sel] - tt[sel][0], d[sel], max_modes=max_modes, pencil_order=pencil_order
            )
        except IdentificationError:
            start += step
            continue
        if abs(w - w0) <= 0.2 * w0:  # heuristic: else the window reports another mode
            half = 0.5 * float(tt[sel][-1] - tt[sel][0])
            out.append(
                BackbonePoint(
                    float(tt[sel][0] + half),
                    amp0 * math.exp(-al * half),
                    al / math.hypot(al, w),
                    w / (2 * math.pi),
                    se_z,
                )
            )
        start += step
    return out
