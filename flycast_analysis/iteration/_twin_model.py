"""A nonlinear twin of the lab's rod: the package's link chain, calibrated to measured takes.

The second-order model of the paper (and of the ILC, :mod:`._ilc`) predicts
the rod's answer to a small correction. Cancelling the ringing robustly
needs a large one (60-100 deg of wrist), where that prediction is 50-100 %
off. The twin predicts it with the same nonlinear chain as the simulator,
started from the lab's *model* of the rod (the ``rod`` config section), and
fits what takes measure best and a datasheet knows least, the joint
stiffnesses (one scale each) and the damping (one scale), to the measured
tip tracks of a few takes (:func:`calibrate_twin`). Masses, inertias and
lengths stay the model's: a structural error the fit can only absorb.

The tracks are the tip *relative to the handle butt* (the wrist marker), in
the cast frame: that is what the lab measures without knowing where its arm
stands, and what the twin computes without the arm's geometry being exact.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import scipy.optimize
from numpy.typing import NDArray

from ..errors import LoopError
from ..sim import ArmParams, JointTrajectory, RodParams, simulate_cast

_F64 = NDArray[np.float64]

#: Record after the end of each calibration take's file that the fit reads [s]:
#: about three periods of the Table 1 rod's first mode, so the free ringing is in.
TRACK_AFTER_S = 2.0
#: Uniform stiffness scales tried before the joint-by-joint fit [1]: a rod 3x
#: softer to 3x stiffer than its model (the fit needs a start in the right
#: basin; a wrong one was measured to stop at a 20 % frequency error).
COARSE_SCALES = np.geomspace(1 / 3, 3.0, 25)
#: How far the joint-by-joint fit may move each log-scale from the coarse one [1]
#: (exp(0.7) = 2x): keeps the twin away from chains too soft to stand upright.
LOG_SCALE_BOUND = 0.7
#: Residual used for a twin the simulator refuses [m] (an unstable chain).
REFUSED_RESIDUAL_M = 10.0
#: RMS growth of the relative-tip residual that moving one joint's log-scale by
#: its prior sd costs in the fit [m] (the residual floor of takes that vary by
#: +-1 % from one to the next: 0.02-0.03 m measured). Heuristic.
PRIOR_SCALE_M = 0.02
#: Sampling of the tracks the fit compares [Hz] (the paper's camera rate).
FIT_RATE_HZ = 120.0


@dataclass(frozen=True)
class TipTrack:
    """One measured take for the calibration: the file it played and its tip relative to the butt.

    Attributes
    ----------
    trajectory : JointTrajectory
        The robot file the take played (a probe's time-scaled file for a probe).
    t : ndarray
        Sample times on the trajectory's clock [s].
    dx, dy : ndarray
        Tip minus handle butt in the cast frame [m].
    """

    trajectory: JointTrajectory
    t: _F64
    dx: _F64
    dy: _F64


def track_for_calibration(
    trajectory: JointTrajectory, t: _F64, dx: _F64, dy: _F64, *, after_s: float = TRACK_AFTER_S
) -> TipTrack:
    """The part of a take the fit reads: from the file's start to ``after_s`` past its end,
    resampled at :data:`FIT_RATE_HZ` (linear: the take's own rate is at least that)."""
    end = min(float(trajectory.t_end_s) + after_s, float(t[-1]))
    ts = np.arange(max(0.0, float(t[0])), end + 1e-12, 1.0 / FIT_RATE_HZ)
    return TipTrack(trajectory, ts, np.interp(ts, t, dx), np.interp(ts, t, dy))


@dataclass(frozen=True)
class TwinCalibration:
    """The calibrated twin and how well it matches the takes.

    Attributes
    ----------
    rod : RodParams
        The twin.
    stiffness_scale : ndarray
        Factor on each of the model's joint stiffnesses [1].
    damping_scale : float
        Factor on every damper of the model [1].
    rms_m : float
        RMS of the relative-tip residual over all tracks [m].
    rms_start_m : float
        The same for the uncalibrated model [m].
    n_tracks : int
    evaluations : int
        Twin simulations of every track spent by the fit.
    """

    rod: RodParams
    stiffness_scale: _F64
    damping_scale: float
    rms_m: float
    rms_start_m: float
    n_tracks: int
    evaluations: int = 0

    def to_dict(self) -> dict[str, Any]:
        """JSON-able; the scales at full precision (the next iteration restores the twin)."""
        return {
            "stiffness_scale": [float(s) for s in self.stiffness_scale],
            "damping_scale": float(self.damping_scale),
            "rms_m": self.rms_m,
            "rms_start_m": self.rms_start_m,
            "n_tracks": self.n_tracks,
            "evaluations": self.evaluations,
        }

    @classmethod
    def from_dict(cls, model: RodParams, d: Mapping[str, Any]) -> TwinCalibration:
        """The calibration :meth:`to_dict` wrote, applied to ``model`` again."""
        try:
            k = np.asarray(d["stiffness_scale"], dtype=np.float64)
            c = float(d["damping_scale"])
            if k.shape != (model.n_links - 1,) or not np.all(np.isfinite(k)) or not c > 0:
                raise ValueError
            return cls(
                rod=_scaled(model, k, c),
                stiffness_scale=k,
                damping_scale=c,
                rms_m=float(d["rms_m"]),
                rms_start_m=float(d["rms_start_m"]),
                n_tracks=int(d["n_tracks"]),
                evaluations=int(d.get("evaluations", 0)),
            )
        except (KeyError, TypeError, ValueError):
            raise LoopError(f"not a twin calibration record: {dict(d)!r}") from None


def _scaled(model: RodParams, k_scale: _F64, c_scale: float) -> RodParams:
    return replace(model, stiffness=model.stiffness * k_scale, damping=model.damping * c_scale)


def simulated_relative_tip(
    rod: RodParams, arm: ArmParams, traj: JointTrajectory, t: _F64, dt_s: float = 1e-3
) -> tuple[_F64, _F64]:
    """The twin's tip minus butt at ``t`` [m], playing ``traj`` on ``rod``."""
    sim = simulate_cast(rod, arm, traj, dt_s=dt_s, duration_s=float(t[-1]) + dt_s)
    dx = sim.joint_x[:, -1] - sim.joint_x[:, 0]
    dy = sim.joint_y[:, -1] - sim.joint_y[:, 0]
    return np.interp(t, sim.t, dx), np.interp(t, sim.t, dy)


def calibrate_twin(
    model: RodParams,
    arm: ArmParams,
    tracks: Sequence[TipTrack],
    *,
    evaluations: int,
    dt_s: float = 1e-3,
    prior_log_sd: float | None = None,
    prior_scale_m: float = PRIOR_SCALE_M,
) -> TwinCalibration:
    """Fit the model's joint stiffnesses and damping to measured tip tracks.

    First the best uniform stiffness scale of :data:`COARSE_SCALES`, then
    ``scipy.optimize.least_squares`` over log(scale) of each joint and of the
    damping (bounded by :data:`LOG_SCALE_BOUND` around the start), on the
    tip-minus-butt positions of every track. Tracks of the same file (repeats)
    share one twin simulation per evaluation. ``evaluations`` bounds the fit's
    function evaluations.

    ``prior_log_sd`` (None: off) adds a Gaussian prior on each joint's
    log-scale around the uniform start: without it the joints the tip barely
    sees (the rod's tip joints shape only its small higher modes) follow the
    take-to-take variation, and the twin, though it fits the takes as well,
    predicts the tip's answer to a correction worse. Measured (forward cast,
    rods off by 10-25 %, +-1 % take-to-take variation, 0.1 mm marker noise,
    iterations 1-3): without the prior 95.3-97.5 %, the tip-link rod's fit at
    [0.82, 1.06, 1.76, 0.65] of a rod whose stiffness is the model's; with a
    prior sd of 0.15, 98.7-99.2 % and [0.98, 1.01, 1.02, 1.01].

    Raises
    ------
    LoopError
        No tracks.
    """
    if not tracks:
        raise LoopError("the twin calibration needs at least one measured take")
    n_joints = model.n_links - 1
    n_eval = [0]
    # repeats of one file: one simulation, compared with each take
    groups: dict[int, list[TipTrack]] = {}
    for tr in tracks:
        groups.setdefault(id(tr.trajectory), []).append(tr)

    def twin(p: _F64) -> RodParams:
        return _scaled(model, np.exp(p[:n_joints]), math.exp(float(p[n_joints])))

    trajs = [g[0].trajectory for g in groups.values()]
    # every file simulated to the end of the longest track (one batch, one length)
    duration = max(float(tr.t[-1]) for tr in tracks) + dt_s

    def residuals(ps: Sequence[_F64]) -> _F64:
        """The residual vector at each parameter vector, every (p, file) cast in one batch."""
        from ..sim import simulate_batch

        n_eval[0] += len(ps)
        rods = [twin(p) for p in ps]
        batch = simulate_batch(
            [r for r in rods for _ in trajs], arm, [tr for _ in rods for tr in trajs],
            dt_s=dt_s, duration_s=duration,
        )  # fmt: skip
        out = []
        for i in range(len(ps)):
            parts = []
            for j, group in enumerate(groups.values()):
                row = i * len(trajs) + j
                if batch.failed_step[row] >= 0:
                    for tr in group:
                        parts += [np.full(tr.t.size, REFUSED_RESIDUAL_M)] * 2
                    continue
                dx = batch.tip_x[row] - batch.wrist_x[row]
                dy = batch.tip_y[row] - batch.wrist_y[row]
                for tr in group:
                    parts += [
                        np.interp(tr.t, batch.t, dx) - tr.dx,
                        np.interp(tr.t, batch.t, dy) - tr.dy,
                    ]
            r = np.concatenate(parts)
            out.append(np.where(np.isfinite(r), r, REFUSED_RESIDUAL_M))
        return np.array(out)

    def residual(p: _F64) -> _F64:
        return residuals([p])[0]

    zero = np.zeros(n_joints + 1)
    rms_start = float(np.sqrt(np.mean(residual(zero) ** 2)))
    starts = [np.r_[np.full(n_joints, math.log(s)), 0.0] for s in COARSE_SCALES]
    coarse_rms = np.sqrt(np.mean(residuals(starts) ** 2, axis=1))
    coarse = starts[int(np.argmin(coarse_rms))]
    # searched as the change from the coarse start: least_squares' finite-difference
    # step is relative to |x|, so a start of 2e-16 (log 1.0) would get a zero Jacobian
    n_res = residual(coarse).size

    # a prior on each joint's log-scale around the uniform start: moving one by
    # prior_log_sd costs as much as the whole residual growing by prior_scale_m RMS
    w_prior = 0.0 if prior_log_sd is None else math.sqrt(n_res) * prior_scale_m / prior_log_sd

    def regularised_many(qs: Sequence[_F64]) -> _F64:
        rs = residuals([coarse + q for q in qs])
        if prior_log_sd is None:
            return rs
        return np.hstack([rs, w_prior * np.array([q[:n_joints] for q in qs])])

    def regularised(q: _F64) -> _F64:
        return regularised_many([q])[0]

    def jacobian(q: _F64) -> _F64:
        """Forward differences (step 1e-4 max(1, |q|), signed as q; least_squares' "2-point"
        within its bounds), every column in one batch."""
        h = 1e-4 * np.where(q >= 0, 1.0, -1.0) * np.maximum(1.0, np.abs(q))
        # stay inside the bounds: step the other way at a bound
        h = np.where(q + h > LOG_SCALE_BOUND, -np.abs(h), h)
        h = np.where(q + h < -LOG_SCALE_BOUND, np.abs(h), h)
        rs = regularised_many([q, *(q + h[i] * np.eye(q.size)[i] for i in range(q.size))])
        return np.asarray(((rs[1:] - rs[0]) / h[:, None]).T, dtype=np.float64)

    fit = scipy.optimize.least_squares(
        regularised,
        np.zeros_like(coarse),
        jac=jacobian,
        max_nfev=evaluations,
        bounds=(-LOG_SCALE_BOUND, LOG_SCALE_BOUND),
    )
    p = coarse + fit.x
    return TwinCalibration(
        rod=twin(p),
        stiffness_scale=np.exp(p[:n_joints]),
        damping_scale=math.exp(float(p[n_joints])),
        rms_m=float(np.sqrt(np.mean(fit.fun[:n_res] ** 2))),
        rms_start_m=rms_start,
        n_tracks=len(tracks),
        evaluations=n_eval[0],
    )


def perturbed_model(rod: RodParams, error_pct: float) -> RodParams:
    """``rod`` as a lab's imperfect model of it, for studies on the simulator.

    Link i's mass is off by +/- ``error_pct`` % alternately (+ on the handle),
    its inertia by the opposite sign and joint i's stiffness by the same sign
    as link i: an error in the mode *shapes*, not only in one frequency.
    """
    e = float(error_pct) / 100.0
    sign = np.array([(-1.0) ** i for i in range(rod.n_links)])
    return replace(
        rod,
        mass=rod.mass * (1.0 + e * sign),
        inertia=rod.inertia * (1.0 - e * sign),
        stiffness=rod.stiffness * (1.0 + e * sign[:-1]),
    )
