"""The robust iteration with a calibrated nonlinear twin (``studies.robust_iteration: twin``).

Why: one post-RSP trajectory can cancel the ringing on the nominal rod and stay
≥ 85 % on rods whose first mode is off by ±10 % (``benchmarks/diag_robust_frontier.py``),
but the path there is about a dozen exact Gauss-Newton steps long, and the linear
model's Jacobian is wrong on it. So no linear-model iteration gets there in three
to five trials. A nonlinear twin of the rod (:mod:`._twin_model`) can be searched
offline as often as needed; what it gets wrong is then corrected from trials.

The protocol, as a lab would run it (each "trial" is one cast on the real rod):

1. Calibration: the nominal cast (iteration 0) and the same cast played 1 ∓ b
   times as fast (two more trials), tip tracked at 120 Hz; the twin's joint
   stiffnesses and damping are fitted to the three tracks
   (:func:`~._twin_model.calibrate_twin`).
2. Design (iteration 1): the wrist correction of :class:`~flycast_analysis.shaping.WristPolynomial`
   (from the RSP, T = ``period_multiple`` damped periods of the twin's first
   mode) that minimises, on the twin, the tip's deviation from its mean over W
   after the arm stops, for the trajectory itself (weight ``nominal_weight``)
   and for it time-scaled by 1 ∓ b (a rod whose modes are off by ∓ b,
   :func:`~._probes.time_scaled`).
3. Update (iterations 2 ... n): the accepted trajectory is measured, and
   time-scaled by 1 ∓ b (two probe trials); each of the three deviations d_j
   is compared with the twin's, and the next correction minimises
   ‖twin_j(c) + d_j(c_k) − twin_j(c_k)‖ over the three (modifier adaptation:
   the twin says how a change moves the tip, the trials say where the tip is).
   A trial whose measured peak-to-peak grows is retried with half the step (up
   to :data:`RETRIES` times, one trial each), then stops the iteration.

Trials per iteration: one, plus two probes per update and two for the
calibration. The cast before the RSP is unchanged (the correction starts there
with C^2 joins). Measured on the Table 1 rod: README, "Robustness to model error".
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np
import scipy.optimize
from numpy.typing import NDArray

from ..errors import FlycastError
from ..shaping import ShapingSettings, WristCorrector, WristPolynomial
from ..sim import (
    ArmParams,
    JointTrajectory,
    RodParams,
    linear_modes,
    simulate_cast,
)
from ._iteration import MONOTONE_TOL, IterationRecord, IterativeResult, growth_refusal
from ._probes import time_scaled
from ._robustness import stiffness_scale_for
from ._twin_model import (
    TRACK_RATE_HZ,
    TwinCalibration,
    TwinSettings,
    calibrate_twin,
    perturbed_model,
    tip_track,
    track_of,
)

_F64 = NDArray[np.float64]

#: Sampling of the tip deviation the design minimises [s] (a camera-like 50 Hz:
#: 60 samples per 1.2 s window is enough for the 1.8 Hz ringing and keeps each
#: least-squares evaluation cheap).
DEVIATION_DT_S = 0.02
#: Coefficient scale for least_squares [rad] (about 30 deg: the size of the
#: corrections found, so the trust region starts at a useful step).
COEFF_SCALE_RAD = 0.5
#: Finite-difference step of the design's Jacobian (least_squares' ``diff_step``:
#: relative to max(1, |x|)).
DIFF_STEP = 1e-3

#: Halvings of an update whose trial measures worse, before the iteration stops
#: (each one more trial; as the ILC's ILC_RETRIES).
RETRIES = 2

MeasureFn = Callable[[JointTrajectory, int], IterationRecord]


def tip_deviation(sim: Any, t_end_s: float, window_s: float, scale: float = 1.0) -> _F64:
    """The tip's x and y deviation from their means over ``window_s`` after ``t_end_s`` [m].

    ``scale`` stretches the sampling (a probe played ``scale`` times slower is
    read at the same phases of its own, slower, motion).
    """
    n = round(window_s / DEVIATION_DT_S)
    t = t_end_s + np.arange(n) * DEVIATION_DT_S * scale
    x, y = np.interp(t, sim.t, sim.tip_x), np.interp(t, sim.t, sim.tip_y)
    return np.concatenate([x - x.mean(), y - y.mean()])


class _Band:
    """The nominal trajectory and its two time-scaled probes, on one rod."""

    def __init__(self, arm: ArmParams, band: float, nominal_weight: float, window_s: float):
        self.arm, self.window_s = arm, window_s
        self.scales = (1.0 - band, 1.0, 1.0 + band)
        self.weights = (1.0, nominal_weight, 1.0)

    def deviation(self, rod: RodParams, traj: JointTrajectory, c: float, dt_s: float) -> _F64:
        """One trial: ``traj`` played ``c`` times slower on ``rod``, its tip deviation [m]."""
        tr = traj if c == 1.0 else time_scaled(traj, c, dt_s)
        end = float(tr.t_end_s)
        sim = simulate_cast(rod, self.arm, tr, dt_s=dt_s, duration_s=end + self.window_s * c + 0.1)
        return tip_deviation(sim, end, self.window_s, c)

    def deviations(self, rod: RodParams, traj: JointTrajectory, dt_s: float) -> list[_F64]:
        return [self.deviation(rod, traj, c, dt_s) for c in self.scales]

    def design_members(
        self, twin: RodParams, reading: str, handle_rad: float
    ) -> list[tuple[RodParams, float]]:
        """(rod, time scale) the design plays each band member on.

        ``reading`` "time": the twin itself with the probes' time scaling (what
        the trials measure); "stiffness": twins whose stiffness moves the first
        mode by c - 1, played at speed (the off-nominal rods themselves, which a
        twin, unlike the lab's rod, can be).
        """
        if reading == "time":
            return [(twin, c) for c in self.scales]
        return [
            (twin, 1.0)
            if c == 1.0
            else (
                replace(
                    twin, stiffness=twin.stiffness * stiffness_scale_for(twin, c - 1.0, handle_rad)
                ),
                1.0,
            )
            for c in self.scales
        ]


def _design(
    members: list[tuple[RodParams, float]],
    band: _Band,
    corrector: WristCorrector,
    c0: _F64,
    offsets: list[_F64],
    evaluations: int,
    dt_s: float,
) -> _F64:
    """The correction minimising the twin's (offset) deviations, from ``c0`` [rad]."""

    def residual(c: _F64) -> _F64:
        traj = corrector.trajectory(c)
        devs = [band.deviation(r, traj, scale, dt_s) for r, scale in members]
        r = np.concatenate(
            [w * (d + o) for w, d, o in zip(band.weights, devs, offsets, strict=True)]
        )
        # a twin trial that blows up is a bad step, not a crash of the search
        return np.where(np.isfinite(r), r, 10.0)

    # searched as the change from c0: least_squares' finite-difference step is
    # relative to |x|, which would make it vanish for a coefficient near zero.
    # (A batched, parallel Jacobian, simulate_casts over the ten columns, was
    # measured slower here: 32.9 s against 28 s for five iterations.)
    fit = scipy.optimize.least_squares(
        lambda dc: residual(c0 + dc),
        np.zeros_like(c0),
        diff_step=DIFF_STEP,
        max_nfev=evaluations,
        x_scale=COEFF_SCALE_RAD,
    )
    return np.asarray(c0 + fit.x, dtype=np.float64)


def shape_with_twin(
    rod: RodParams,
    arm: ArmParams,
    cast: JointTrajectory,
    *,
    n_max: int,
    twin: TwinSettings,
    settings: ShapingSettings,
    measure: MeasureFn,
    model: RodParams | None = None,
    dt_s: float = 1e-3,
    window_s: float = 1.2,
    sysid_method: str = "free",
    x0_source: str = "measured",
    fit_start: str = "rsp",
    on_failure: str = "raise",
) -> IterativeResult:
    """Shape ``cast`` n_max times with the twin protocol (module docstring) on the simulator.

    Parameters
    ----------
    rod : RodParams
        The rod the trials are played on (the truth).
    model : RodParams, optional
        The lab's model the twin starts from; default ``rod`` with
        :func:`~._twin_model.perturbed_model` (``twin.model_error_pct``).
    measure : callable
        ``measure(trajectory, n)`` plays one trial on ``rod`` and measures it
        (the study's :func:`~._iteration.measure_trajectory`); its record must
        reach W past the end of the correction.
    settings : ShapingSettings
        Stored with the result (the correction itself is not a KKT design).

    Returns
    -------
    IterativeResult
        ``details`` holds the calibration, the interval, the trials spent and
        each iteration's coefficients and peak correction.
    """
    model = model if model is not None else perturbed_model(rod, twin.model_error_pct)
    band = _Band(arm, twin.band_pct / 100.0, twin.nominal_weight, window_s)
    records: list[IterationRecord] = []
    details: dict[str, Any] = {"settings": twin.to_dict(), "trials": 1, "iterations": []}
    stopped: str | None = None
    rec = measure(cast, 0)
    try:
        cal, corrector = _calibrate(rod, arm, cast, rec, band, model, twin, dt_s, details)
    except FlycastError as exc:
        if on_failure == "raise":
            raise type(exc)(f"twin calibration: {exc}") from None
        return IterativeResult(
            (rec,), settings, sysid_method, f"twin calibration: {exc}", x0_source, fit_start
        )
    members = band.design_members(cal.rod, twin.band_reading, float(rec.sim.theta[-1, 0]))
    c = np.zeros(corrector.shape.n_coefficients)
    offsets = [np.zeros(1)] * 3
    best = rec.measurement.p2p_stop.value_m
    name = getattr(cast, "name", "cast")
    for n in range(1, int(n_max) + 1):
        try:
            evals = twin.design_evaluations if n == 1 else twin.update_evaluations
            c_new = _design(members, band, corrector, c, offsets, evals, dt_s)
            new = measure(corrector.trajectory(c_new, name=f"{name}_twin{n}"), n)
            details["trials"] += 1
            for _ in range(RETRIES if n > 1 else 0):
                if new.measurement.p2p_stop.value_m <= best * (1.0 + MONOTONE_TOL):
                    break
                # a worse trial: the twin's step overshot; try half of it (one more trial)
                c_new = c + 0.5 * (c_new - c)
                new = measure(corrector.trajectory(c_new, name=f"{name}_twin{n}"), n)
                details["trials"] += 1
            c = c_new
            ang, acc = corrector.peak_correction(c)
            details["iterations"].append(
                {
                    "n": n,
                    "coefficients_rad": [float(x) for x in c],
                    "peak_correction_deg": math.degrees(ang),
                    "peak_correction_acc_rad_s2": acc,
                }
            )
            got = new.measurement.p2p_stop.value_m
            stopped = growth_refusal(n, got, best, rec.n)
            if stopped:
                break
            records.append(rec)
            rec, best = new, min(best, got)
            if n < n_max:
                offsets = _offsets(rod, cal.rod, band, rec, dt_s)
                details["trials"] += 2
        except FlycastError as exc:
            if on_failure == "raise":
                raise type(exc)(f"iteration {n}: {exc}") from None
            stopped = f"iteration {n}: {exc}"
            break
    records.append(rec)
    return IterativeResult(
        tuple(records), settings, sysid_method, stopped, x0_source, fit_start, details
    )


def _calibrate(
    rod: RodParams,
    arm: ArmParams,
    cast: JointTrajectory,
    rec: IterationRecord,
    band: _Band,
    model: RodParams,
    twin: TwinSettings,
    dt_s: float,
    details: dict[str, Any],
) -> tuple[TwinCalibration, WristCorrector]:
    """Calibration trials, the twin, and the correction's interval (steps 1 and 2)."""
    nominal = track_of(rec.sim, cast, rate_hz=TRACK_RATE_HZ, until_s=float(cast.t_end_s) + 2.0)
    probes = [tip_track(rod, arm, time_scaled(cast, c, dt_s)) for c in band.scales if c != 1.0]
    details["trials"] += len(probes)
    cal = calibrate_twin(
        model, arm, [nominal, *probes], evaluations=twin.calibration_evaluations, dt_s=dt_s
    )
    handle = float(rec.sim.theta[-1, 0])
    mode = linear_modes(cal.rod, handle)[0]
    f_d = mode.f_n_hz * math.sqrt(max(0.0, 1.0 - mode.zeta**2))
    shape = WristPolynomial(rec.measurement.rsp.t_s, twin.period_multiple / f_d)
    details.update(
        calibration=cal.to_dict(),
        twin_first_mode_hz=mode.f_n_hz,
        model_first_mode_hz=linear_modes(model, handle)[0].f_n_hz,
        t_s=shape.t_s,
        interval_s=shape.T_s,
    )
    return cal, WristCorrector(cast, shape, dt_s)


def _offsets(
    rod: RodParams,
    twin_rod: RodParams,
    band: _Band,
    rec: IterationRecord,
    dt_s: float,
) -> list[_F64]:
    """Measured minus twin deviation of the accepted trajectory and its two probes [m]."""
    traj = rec.trajectory
    # two probe trials; the accepted trial itself is already measured (its record)
    measured = [
        tip_deviation(rec.sim, float(traj.t_end_s), band.window_s)
        if c == 1.0
        else band.deviation(rod, traj, c, dt_s)
        for c in band.scales
    ]
    predicted = band.deviations(twin_rod, traj, dt_s)
    return [m - p for m, p in zip(measured, predicted, strict=True)]
