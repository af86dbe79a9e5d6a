"""A nonlinear twin of the lab's rod: the package's link chain, calibrated to measured tip tracks.

The second-order model of the paper (and of the ILC, :mod:`._ilc`) predicts
the rod's answer to a small correction. The robust corner of issue 11 needs a
large one (60-100 deg of wrist), where that prediction is 50-100 % off
(README, "Robustness to model error"). The twin predicts it with the same
nonlinear chain as the simulator, but not with the true rod: it starts from
the lab's *model* of the rod (the ``rod`` config section; in the studies,
that section with masses, inertias and stiffnesses deliberately off, see
:func:`perturbed_model`, because there the config rod *is* the truth) and
fits what trials measure best and a datasheet knows least, the joint
stiffnesses (one scale each) and the damping (one scale), to the tip tracks
of a few measured casts (:func:`calibrate_twin`). Masses, inertias and
lengths stay the model's: a structural error the fit can only absorb.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import scipy.optimize
from numpy.typing import NDArray

from .._validate import require_positive
from ..errors import ConfigError, FlycastError
from ..sim import ArmParams, JointTrajectory, RodParams, simulate_cast

_F64 = NDArray[np.float64]

#: Camera rate of the tracks the twin is fitted to [Hz] (the paper's OptiTrack).
TRACK_RATE_HZ = 120.0
#: Record after the end of each calibration cast [s]: about three periods of the
#: first mode of the Table 1 rod, so the tracks hold the free ringing too.
TRACK_AFTER_S = 2.0
#: Uniform stiffness scales tried before the joint-by-joint fit [1]: a rod 3x
#: softer to 3x stiffer than its model (the fit needs a start in the right
#: basin; a wrong one was measured to stop at a 20 % frequency error).
COARSE_SCALES = np.geomspace(1 / 3, 3.0, 25)
#: How far the joint-by-joint fit may move each log-scale from the coarse one [1]
#: (exp(0.7) = 2x): keeps the twin away from chains too soft to stand upright.
LOG_SCALE_BOUND = 0.7
#: How the design plays the band's off-nominal members (``studies.twin.band_reading``).
BAND_READINGS: tuple[str, ...] = ("time", "stiffness")
#: Residual used for a twin the simulator refuses [m] (an unstable chain).
REFUSED_RESIDUAL_M = 10.0


@dataclass(frozen=True)
class TwinSettings:
    """The ``studies.twin`` config section (see ``defaults.yaml`` for each key)."""

    model_error_pct: float = 15.0
    period_multiple: float = 2.0
    band_pct: float = 10.0
    band_reading: str = "stiffness"
    nominal_weight: float = 3.0
    design_evaluations: int = 30
    update_evaluations: int = 10
    calibration_evaluations: int = 60

    @classmethod
    def from_config(cls, section: Mapping[str, Any], key: str = "studies.twin") -> TwinSettings:
        """Validate ``section``; a bad value raises ConfigError naming ``key.<name>``."""
        out: dict[str, Any] = {}
        for f in cls.__dataclass_fields__:
            if f not in section:
                continue
            v = section[f]
            if f.endswith("evaluations"):
                if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= 1000:
                    raise ConfigError(f"{key}.{f} must be an integer in 1 ... 1000, got {v!r}")
                out[f] = v
            elif f == "model_error_pct":
                err = require_positive(v, f"{key}.{f}", allow_zero=True)
                if err >= 50:
                    raise ConfigError(f"{key}.{f} must be in [0, 50) %, got {v!r}")
                out[f] = err
            elif f == "band_reading":
                if v not in BAND_READINGS:
                    raise ConfigError(
                        f"{key}.{f} must be one of {', '.join(BAND_READINGS)}, got {v!r}"
                    )
                out[f] = v
            elif f == "band_pct":
                band = require_positive(v, f"{key}.{f}")
                if band >= 50:
                    raise ConfigError(f"{key}.{f} must be in (0, 50) %, got {v!r}")
                out[f] = band
            else:
                out[f] = require_positive(v, f"{key}.{f}")
        return cls(**out)

    def to_dict(self) -> dict[str, Any]:
        return {f: getattr(self, f) for f in self.__dataclass_fields__}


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


@dataclass(frozen=True)
class TipTrack:
    """One measured trial: the commanded trajectory and the tip's track.

    Attributes
    ----------
    trajectory : JointTrajectory
    t : ndarray
        Sample times from the trajectory's start [s].
    x, y : ndarray
        Tip position [m] (the simulator's frame: handle pivot at the origin).
    """

    trajectory: JointTrajectory
    t: _F64
    x: _F64
    y: _F64


def tip_track(
    rod: RodParams,
    arm: ArmParams,
    traj: JointTrajectory,
    *,
    after_s: float = TRACK_AFTER_S,
    rate_hz: float = TRACK_RATE_HZ,
    dt_s: float = 1e-3,
) -> TipTrack:
    """Play ``traj`` on ``rod``; its tip at ``rate_hz`` [Hz] until ``after_s`` [s] past the end."""
    end = float(traj.t_end_s) + after_s
    sim = simulate_cast(rod, arm, traj, dt_s=dt_s, duration_s=end)
    return track_of(sim, traj, rate_hz=rate_hz, until_s=end)


def track_of(sim: Any, traj: JointTrajectory, *, rate_hz: float, until_s: float) -> TipTrack:
    """The camera-rate track of a simulated trial ``sim`` up to ``until_s`` [s]."""
    t = np.arange(0.0, min(until_s, float(sim.t[-1])) + 1e-12, 1.0 / rate_hz)
    return TipTrack(traj, t, np.interp(t, sim.t, sim.tip_x), np.interp(t, sim.t, sim.tip_y))


@dataclass(frozen=True)
class TwinCalibration:
    """The calibrated twin and how well it matches the tracks.

    Attributes
    ----------
    rod : RodParams
        The twin.
    stiffness_scale : ndarray
        Factor on each of the model's joint stiffnesses [1].
    damping_scale : float
        Factor on every damper of the model [1].
    rms_m : float
        RMS of the tip-position residual over all tracks [m].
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
    evaluations: int = field(default=0)

    def to_dict(self) -> dict[str, Any]:
        return {
            "stiffness_scale": [round(float(s), 4) for s in self.stiffness_scale],
            "damping_scale": round(self.damping_scale, 4),
            "rms_m": self.rms_m,
            "rms_start_m": self.rms_start_m,
            "n_tracks": self.n_tracks,
            "evaluations": self.evaluations,
        }


def calibrate_twin(
    model: RodParams,
    arm: ArmParams,
    tracks: Sequence[TipTrack],
    *,
    evaluations: int = 60,
    dt_s: float = 1e-3,
) -> TwinCalibration:
    """Fit the model's joint stiffnesses and damping to measured tip tracks.

    First the best uniform stiffness scale of :data:`COARSE_SCALES`, then
    ``scipy.optimize.least_squares`` over log(scale) of each joint and of the
    damping (bounded by :data:`LOG_SCALE_BOUND` around the start), on the tip
    positions of every track. ``evaluations`` bounds the fit's function
    evaluations (each simulates every track once).
    """
    if not tracks:
        raise ConfigError("calibrate_twin needs at least one measured tip track")
    n_joints = model.n_links - 1
    n_eval = [0]

    def twin(p: _F64) -> RodParams:
        return replace(
            model,
            stiffness=model.stiffness * np.exp(p[:n_joints]),
            damping=model.damping * math.exp(float(p[n_joints])),
        )

    def residual(p: _F64) -> _F64:
        n_eval[0] += 1
        rod = twin(p)
        out = []
        for tr in tracks:
            try:
                sim = simulate_cast(rod, arm, tr.trajectory, dt_s=dt_s, duration_s=float(tr.t[-1]))
                x, y = np.interp(tr.t, sim.t, sim.tip_x), np.interp(tr.t, sim.t, sim.tip_y)
            except FlycastError:
                x = y = np.full(tr.t.size, REFUSED_RESIDUAL_M)
            out += [x - tr.x, y - tr.y]
        r = np.concatenate(out)
        return np.where(np.isfinite(r), r, REFUSED_RESIDUAL_M)

    def rms(p: _F64) -> float:
        return float(np.sqrt(np.mean(residual(p) ** 2)))

    zero = np.zeros(n_joints + 1)
    rms_start = rms(zero)
    coarse = min(
        (np.r_[np.full(n_joints, math.log(s)), 0.0] for s in COARSE_SCALES),
        key=rms,
    )
    # searched as the change from the coarse start: least_squares' finite-difference
    # step is relative to |x|, so a start of 2e-16 (log 1.0) would get a zero Jacobian
    fit = scipy.optimize.least_squares(
        lambda q: residual(coarse + q),
        np.zeros_like(coarse),
        diff_step=1e-4,
        max_nfev=evaluations,
        bounds=(-LOG_SCALE_BOUND, LOG_SCALE_BOUND),
    )
    p = coarse + fit.x
    return TwinCalibration(
        rod=twin(p),
        stiffness_scale=np.exp(p[:n_joints]),
        damping_scale=math.exp(float(p[n_joints])),
        rms_m=float(np.sqrt(np.mean(fit.fun**2))),
        rms_start_m=rms_start,
        n_tracks=len(tracks),
        evaluations=n_eval[0],
    )
