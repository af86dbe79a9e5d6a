"""The twin update: a wrist correction designed on a calibrated twin, corrected from the takes.

Why: one post-RSP wrist correction can cancel the ringing on the lab's rod and
stay >= 85 % on rods whose first mode is off by +-10 %, but the path there is
about a dozen exact Gauss-Newton steps long, and the linear model's Jacobian is
wrong on it; no linear-model update gets there in three takes. A nonlinear
twin of the rod (:mod:`._twin_model`) can be searched offline as often as
needed; what it gets wrong is then corrected from the takes.

The steps, as the lab's loop runs them (each take is one cast on the real rod):

1. Iteration 0's takes (the commanded cast, and its two probes played 1 -/+ b
   times as fast) calibrate the twin's joint stiffnesses and damping to the
   measured tip tracks (:func:`~._twin_model.calibrate_twin`); a calibration
   whose residual is above ``loop.twin.calibration_max_rms_m`` is refused.
2. Iteration 1: the wrist correction of
   :class:`~flycast_analysis.shaping.WristPolynomial` (from the measured RSP,
   T = ``period_multiple`` damped periods of the twin's first mode) that
   minimises, on the twin, the tip's deviation from its mean over W after the
   arm stops, for the file itself (weight ``nominal_weight``) and for the two
   off-nominal members of the band (``band_reading``), within the arm's limits
   and the lab's correction bounds (:mod:`._bounds`).
3. Every later iteration starts from the best iteration measured so far (the
   engine picks it): its repeats and probes give the measured deviations d_j,
   and the next correction minimises sum_j ||twin_j(c) + d_j - twin_j(c_best)||
   (modifier adaptation: the twin says how a change moves the tip, the takes
   say where the tip is).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np
import scipy.optimize
from numpy.typing import NDArray

from ..errors import LoopError, SimulationError
from ..shaping import WristCorrector, WristPolynomial
from ..sim import ArmParams, JointTrajectory, RodParams, linear_modes, simulate_cast
from ._bounds import CorrectionBounds, correction_bounds
from ._history import Design, Iteration, LoopContext
from ._probes import PROBES, probe_scale, time_scaled
from ._twin_model import TwinCalibration, calibrate_twin, track_for_calibration

_F64 = NDArray[np.float64]

#: Sampling of the tip deviation the design minimises [s] (50 Hz: 60 samples per
#: 1.2 s window is enough for the 1.8 Hz ringing and keeps each evaluation cheap).
DEVIATION_DT_S = 0.02
#: Coefficient scale for least_squares [rad] (about 30 deg: the size of the
#: corrections found, so the trust region starts at a useful step).
COEFF_SCALE_RAD = 0.5
#: Finite-difference step of the design's Jacobian (least_squares' ``diff_step``).
DIFF_STEP = 1e-3
#: Weight of a bound's relative violation against the tip residual [m per unit
#: violation]: a 1 % overshoot of a limit costs like a 1 cm deviation on ~100
#: samples, more than any residual the design keeps (heuristic).
BOUND_WEIGHT = 10.0
#: Bernstein degree of the correction's middle part (10 coefficients in all).
DEGREE = 8


def twin_deviation(
    rod: RodParams,
    arm: ArmParams,
    traj: JointTrajectory,
    scale: float,
    window_s: float,
    dt_s: float,
) -> _F64:
    """``traj`` played ``scale`` times slower on ``rod``: the tip's deviation over W [m].

    The window starts where the played file ends; it is read at the same phases
    of the (slower) motion (sampling every DEVIATION_DT_S x scale).
    """
    tr = traj if scale == 1.0 else time_scaled(traj, scale, dt_s)
    end = float(tr.t_end_s)
    sim = simulate_cast(rod, arm, tr, dt_s=dt_s, duration_s=end + window_s * scale + 0.1)
    n = round(window_s / DEVIATION_DT_S)
    t = end + np.arange(n) * DEVIATION_DT_S * scale
    x, y = np.interp(t, sim.t, sim.tip_x), np.interp(t, sim.t, sim.tip_y)
    return np.concatenate([x - x.mean(), y - y.mean()])


def batch_deviations(
    rods: Sequence[RodParams],
    scales: Sequence[float],
    arm: ArmParams,
    trajs: Sequence[JointTrajectory],
    window_s: float,
    dt_s: float,
) -> _F64:
    """:func:`twin_deviation` of every (rod, scale) member for every trajectory, batched [m].

    Returns an array (len(trajs), len(rods), 2 n) (n samples of x and of y); a
    member whose simulation fails is NaN. Every cast runs in one
    :func:`~flycast_analysis.sim.simulate_batch` call, each to its own record
    (the scales' records differ in length), so a design's Jacobian (11 files x
    3 members) fills the lanes of both cores at once.
    """
    from ..sim import simulate_batch

    n = round(window_s / DEVIATION_DT_S)
    out = np.full((len(trajs), len(rods), 2 * n), np.nan)
    played = {
        scale: [tr if scale == 1.0 else time_scaled(tr, scale, dt_s) for tr in trajs]
        for scale in sorted(set(scales))
    }
    cases = [(k, j) for k in range(len(trajs)) for j in range(len(rods))]
    batch = simulate_batch(
        [rods[j] for _, j in cases],
        arm,
        [played[scales[j]][k] for k, j in cases],
        dt_s=dt_s,
        duration_s=[
            float(played[scales[j]][k].t_end_s) + window_s * scales[j] + 0.1 for k, j in cases
        ],
    )
    for row, (k, j) in enumerate(cases):
        if batch.failed_step[row] >= 0:
            continue
        scale = scales[j]
        t = float(played[scale][k].t_end_s) + np.arange(n) * DEVIATION_DT_S * scale
        x = np.interp(t, batch.t, batch.tip_x[row])
        y = np.interp(t, batch.t, batch.tip_y[row])
        out[k, j] = np.concatenate([x - x.mean(), y - y.mean()])
    return out


def stiffness_scale_for(rod: RodParams, error: float, handle_angle_rad: float) -> float:
    """Factor on every k_i that moves the linear first mode by ``error`` (0.1 = +10 %) [1].

    Without gravity it is (1 + error)^2 exactly; gravity adds a
    stiffness-independent term, so a few secant steps on linear_modes refine it.
    """
    f0 = linear_modes(rod, handle_angle_rad)[0].f_n_hz
    target = f0 * (1.0 + error)

    def f(s: float) -> float:
        return (
            linear_modes(replace(rod, stiffness=rod.stiffness * s), handle_angle_rad)[0].f_n_hz
            - target
        )

    s0, s1 = (1.0 + error) ** 2, (1.0 + error) ** 2 * 1.01
    f0v, f1v = f(s0), f(s1)
    for _ in range(20):
        if abs(f1v) < 1e-9 * target or f1v == f0v:
            break
        s0, s1, f0v = s1, s1 - f1v * (s1 - s0) / (f1v - f0v), f1v
        f1v = f(s1)
    return float(s1)


class TwinUpdate:
    """The update ``twin`` (module docstring)."""

    name = "twin"
    #: Every iteration's takes include both probes (iteration 0's calibrate the twin).
    probes: tuple[str, ...] = PROBES

    def __init__(self, ctx: LoopContext):
        self.ctx = ctx
        self.tw = ctx.settings.twin
        band = self.tw.band
        #: (purpose, time scale, weight) of the band's members, nominal in the middle
        self.members = (
            ("probe_fast", 1.0 - band, 1.0),
            ("repeat", 1.0, self.tw.nominal_weight),
            ("probe_slow", 1.0 + band, 1.0),
        )

    # ------------------------------------------------------------- state
    def _state(
        self, history: Sequence[Iteration]
    ) -> tuple[TwinCalibration, WristCorrector, dict[str, Any]]:
        """The twin and the correction's shape: calibrated now (iteration 1) or restored."""
        ctx = self.ctx
        cast = history[0].trajectory
        for it in reversed(history):
            rec = it.record.get("twin") if it.record else None
            if rec:
                cal = TwinCalibration.from_dict(ctx.model, rec["calibration"])
                shape = WristPolynomial(float(rec["t_s"]), float(rec["T_s"]), int(rec["degree"]))
                return cal, WristCorrector(cast, shape, ctx.dt_s), dict(rec)
        cal = self._calibrate(history[0])
        q_end = cast.evaluate(np.array([float(cast.t_end_s)]))[0][0]
        handle = float(q_end[2] if ctx.arm.angle_reading == "absolute" else q_end.sum())
        mode = linear_modes(cal.rod, handle)[0]
        f_d = mode.f_n_hz * math.sqrt(max(0.0, 1.0 - mode.zeta**2))
        t_s = history[0].rsp_time_s
        if not math.isfinite(t_s):
            raise LoopError("iteration 0 has no repeat with an RSP to start the correction at")
        shape = WristPolynomial(t_s, self.tw.period_multiple / f_d, DEGREE)
        rec = {
            "calibration": cal.to_dict(),
            "t_s": shape.t_s,
            "T_s": shape.T_s,
            "degree": shape.degree,
            "handle_angle_rad": handle,
            "twin_first_mode_hz": mode.f_n_hz,
            "model_first_mode_hz": linear_modes(ctx.model, handle)[0].f_n_hz,
        }
        return cal, WristCorrector(cast, shape, ctx.dt_s), rec

    def _calibrate(self, it0: Iteration) -> TwinCalibration:
        tracks = []
        for tk in it0.takes:
            traj = (
                it0.trajectory
                if tk.purpose == "repeat"
                else self._probe(it0.trajectory, tk.purpose)
            )
            tracks.append(track_for_calibration(traj, *tk.relative_tip()))
        if not it0.repeats:
            raise LoopError("the twin calibration needs at least one take of iteration 0's file")
        cal = calibrate_twin(
            self.ctx.model,
            self.ctx.arm,
            tracks,
            evaluations=self.tw.calibration_evaluations,
            dt_s=self.ctx.dt_s,
            prior_log_sd=self.tw.calibration_prior_log_sd,
        )
        if not cal.rms_m <= self.tw.calibration_max_rms_m:
            raise LoopError(
                f"twin calibration refused: the calibrated twin's tip misses the {cal.n_tracks} "
                f"takes of iteration 0 by {cal.rms_m:.3f} m RMS (uncalibrated "
                f"{cal.rms_start_m:.3f} m), above loop.twin.calibration_max_rms_m = "
                f"{self.tw.calibration_max_rms_m:g} m: "
                "check the rod and arm sections against the rig, and the takes' markers"
            )
        return cal

    def _probe(self, traj: JointTrajectory, purpose: str) -> JointTrajectory:
        return time_scaled(traj, probe_scale(purpose, self.tw.band), self.ctx.dt_s)

    # ------------------------------------------------------------ design
    def _design_members(
        self, twin: RodParams, handle: float
    ) -> list[tuple[RodParams, float, float]]:
        """(rod, time scale, weight) the design plays each member on (``band_reading``)."""
        out = []
        for _, c, w in self.members:
            if c == 1.0 or self.tw.band_reading == "time":
                out.append((twin, c, w))
            else:
                k = stiffness_scale_for(twin, c - 1.0, handle)
                out.append((replace(twin, stiffness=twin.stiffness * k), 1.0, w))
        return out

    def _bounds(self, corrector: WristCorrector) -> CorrectionBounds:
        s = self.ctx.settings
        return correction_bounds(
            corrector,
            self.ctx.limits,
            correction_max_rad=s.correction_max_rad,
            correction_rate_max_rad_s=s.correction_rate_max_rad_s,
            fastest_scale=min(c for _, c, _ in self.members),
        )

    def _search(
        self,
        members: list[tuple[RodParams, float, float]],
        corrector: WristCorrector,
        bounds: CorrectionBounds,
        c0: _F64,
        offsets: list[_F64],
        evaluations: int,
    ) -> tuple[_F64, dict[str, Any]]:
        """The correction minimising the twin's offset deviations in the bounds, from c0 [rad]."""
        ctx = self.ctx
        n_eval = [0]
        rods = [rod for rod, _, _ in members]
        scales = [scale for _, scale, _ in members]
        weights = np.array([w for _, _, w in members])

        #: the residual rows of the last batch, by the bytes of their dc
        last: dict[bytes, _F64] = {}

        def residuals(dcs: Sequence[_F64]) -> _F64:
            """The residual vector at each change ``dc`` from c0, one batch of casts."""
            n_eval[0] += len(dcs)
            last.clear()
            trajs = [corrector.trajectory(c0 + dc) for dc in dcs]
            devs = batch_deviations(rods, scales, ctx.arm, trajs, ctx.window_s, ctx.dt_s)
            out = []
            for dc, dev in zip(dcs, devs, strict=True):
                parts = [w * (d + off) for w, d, off in zip(weights, dev, offsets, strict=True)]
                parts.append(BOUND_WEIGHT * bounds.penalty(c0 + dc))
                r = np.concatenate(parts)
                # a twin trial that blows up is a bad step, not a crash of the search
                out.append(np.where(np.isfinite(r), r, 10.0))
                last[dc.tobytes()] = out[-1]
            return np.array(out)

        def residual(dc: _F64) -> _F64:
            return residuals([dc])[0]

        def jacobian(dc: _F64) -> _F64:
            """Forward differences as least_squares' own "2-point" takes them (step
            DIFF_STEP max(1, |x|), signed as x), all columns in one batch.

            least_squares asks for the Jacobian where it has just evaluated the
            residual: that row is reused (the batch kernel gives a cast the same
            bits in any batch), so the 10 columns' 30 casts fill two SIMD chunks,
            one per core, instead of three. It still counts as an evaluation.
            """
            h = DIFF_STEP * np.where(dc >= 0, 1.0, -1.0) * np.maximum(1.0, np.abs(dc))
            steps = [dc + h[i] * np.eye(dc.size)[i] for i in range(dc.size)]
            base = last.get(dc.tobytes())
            if base is None:
                rs = residuals([dc, *steps])
            else:
                rs = np.vstack([base, residuals(steps)])
                n_eval[0] += 1
            return np.asarray(((rs[1:] - rs[0]) / h[:, None]).T, dtype=np.float64)

        # searched as the change from c0: a finite-difference step relative to |x|
        # would vanish for a coefficient near zero
        fit = scipy.optimize.least_squares(
            residual,
            np.zeros_like(c0),
            jac=jacobian,
            max_nfev=evaluations,
            x_scale=COEFF_SCALE_RAD,
        )
        c = np.asarray(c0 + fit.x, dtype=np.float64)
        # the file must keep every bound: cut the step back from the (feasible) start
        cut = bounds.largest_step(c0, c) if bounds.worst(c)[0] > 0 else 1.0
        c_out = c0 + cut * (c - c0)
        worst, kind, at = bounds.worst(c)
        info = {
            "evaluations": n_eval[0],
            "cost_m": float(np.sqrt(np.mean(fit.fun**2))) if fit.fun.size else 0.0,
            "cut_to": cut,
            "binding_bound": kind if worst > -1e-3 else None,
            "binding_at_s": at if worst > -1e-3 else None,
        }
        return c_out, info

    def _measured_offsets(
        self,
        it: Iteration,
        corrector: WristCorrector,
        twin: RodParams,
        c: _F64,
    ) -> tuple[list[_F64], dict[str, Any]]:
        """Measured minus twin deviation of iteration ``it``'s file and its probes [m]."""
        ctx = self.ctx
        traj = corrector.trajectory(c)
        end = float(traj.t_end_s)
        offsets, used = [], {}
        for purpose, _, _ in self.members:
            if not it.of(purpose):
                raise LoopError(
                    f"iteration {it.k} has no accepted {purpose} take: the twin update needs one "
                    "(next_trials.csv lists it)"
                )
        # the twin's deviation of the file at each member's time scale, one batch
        scales = [scale for _, scale, _ in self.members]
        preds = batch_deviations(
            [twin] * len(scales), scales, ctx.arm, [traj], ctx.window_s, ctx.dt_s
        )[0]
        if not np.all(np.isfinite(preds)):
            raise SimulationError(
                f"iteration {it.k}: the twin's simulation of its file failed (non-finite state)"
            )
        for (purpose, scale, _), pred in zip(self.members, preds, strict=True):
            takes = it.of(purpose)
            meas = np.mean(
                [
                    tk.tip_deviation(end * scale, ctx.window_s, DEVIATION_DT_S, scale)
                    for tk in takes
                ],
                axis=0,
            )
            offsets.append(meas - pred)
            used[purpose] = {
                "takes": [tk.name for tk in takes],
                "measured_rms_m": float(np.sqrt(np.mean(meas**2))),
                "twin_rms_m": float(np.sqrt(np.mean(pred**2))),
            }
        return offsets, used

    def _coefficients(self, it: Iteration, n: int) -> _F64:
        c = it.record.get("coefficients_rad") if it.record else None
        if c is None:
            return np.zeros(n)
        arr = np.asarray(c, dtype=np.float64)
        if arr.shape != (n,) or not np.all(np.isfinite(arr)):
            raise LoopError(f"iteration {it.k}: its record's coefficients are not {n} numbers")
        return arr

    def design(self, history: Sequence[Iteration], base: int) -> Design:
        """The next file from the history, starting at iteration ``base`` (the best so far)."""
        cal, corrector, state = self._state(history)
        handle = float(state["handle_angle_rad"])
        members = self._design_members(cal.rod, handle)
        bounds = self._bounds(corrector)
        n = corrector.shape.n_coefficients
        c_base = self._coefficients(history[base], n)
        first = len(history) == 1
        if first:
            offsets = [np.zeros(1)] * len(members)
            used: dict[str, Any] = {}
        else:
            offsets, used = self._measured_offsets(history[base], corrector, cal.rod, c_base)
        evals = self.tw.design_evaluations if first else self.tw.update_evaluations
        c, info = self._search(members, corrector, bounds, c_base, offsets, evals)
        return self._design_out(history, corrector, c, state, {**info, "offsets": used})

    def blend(self, history: Sequence[Iteration], base: int, last: int, fraction: float) -> Design:
        """A smaller step from ``base`` toward the refused iteration ``last`` (coefficients)."""
        _, corrector, state = self._state(history)
        n = corrector.shape.n_coefficients
        cb, cl = self._coefficients(history[base], n), self._coefficients(history[last], n)
        c = cb + fraction * (cl - cb)
        return self._design_out(history, corrector, c, state, {"blend_of": [base, last]})

    def _design_out(
        self,
        history: Sequence[Iteration],
        corrector: WristCorrector,
        c: _F64,
        state: dict[str, Any],
        info: dict[str, Any],
    ) -> Design:
        k = len(history)
        traj = corrector.trajectory(c, name=f"{self.ctx.cast}_iter{k}")
        ang, rate, _ = corrector.correction(c)
        record = {
            "twin": state,
            "coefficients_rad": [float(x) for x in c],
            "peak_correction_deg": math.degrees(float(np.max(np.abs(ang)))),
            "peak_correction_rate_deg_s": math.degrees(float(np.max(np.abs(rate)))),
            "design": info,
        }
        return Design(traj, record)
