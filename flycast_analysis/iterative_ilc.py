"""An ILC-style shaping step from the *measured* residual (issue 11 item 3).

The paper's step (:func:`flycast_analysis.iterative_step.shape_step`)
re-designs the whole correction from the model alone: once the model thinks
x(T) = 0 it adds nothing, whatever the real tip does. This step instead reads
the residual first-mode state off the free decay after the arm stop (the
"free" identification: amplitude and phase at the record start t_stop),
carries it back to t_s + T with the model's free dynamics (the arm holds
still in between), and designs an *increment* of the correction on the same
interval [t_s, t_s + T] that cancels it (the same KKT rows, the robust rows
included, with zero net wrist-rate change), applied with the gain beta.
With a model gain off by a factor kappa the error contracts by
|1 - beta kappa| per trial (the usual ILC condition 0 < beta kappa < 2).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from . import shaping
from .errors import IdentificationError, ShapingError
from .iterative_step import ShapeStep, ShapingSettings, sample_on_grid
from .sim.casts import JointTrajectory, SampledTrajectory
from .sysid import SecondOrderFit

_F64 = NDArray[np.float64]


def residual_state_at_stop(fit: SecondOrderFit) -> tuple[float, float]:
    """(delta [rad], delta' [rad/s]) of the fitted first mode at the free-decay record start."""
    if fit.method != "free":
        raise IdentificationError(
            "the ILC step needs the free-decay identification (method 'free')"
        )
    a = fit.amplitude_m * math.cos(fit.phase_rad)
    b = -fit.amplitude_m * math.sin(fit.phase_rad)
    return a / fit.L2_m, (-fit.alpha_1_s * a + fit.omega_d_rad_s * b) / fit.L2_m


def ilc_step(
    traj: JointTrajectory,
    *,
    t_s: float,
    T_s: float,
    t_stop_s: float,
    fit: SecondOrderFit,
    model: shaping.SecondOrderModel,
    settings: ShapingSettings,
    name: str = "shaped_ilc",
) -> ShapeStep:
    """Add a correction increment on [t_s, t_s + T] that cancels the measured residual.

    Parameters
    ----------
    traj : JointTrajectory
        The trajectory that was played (already shaped).
    t_s, T_s : float
        Interval start (the RSP) and length of the existing correction [s].
    t_stop_s : float
        Arm stop of the measured trial, the free-decay record start [s].
    fit : SecondOrderFit
        The "free" fit of that record (its mode and residual amplitude/phase).
    model : shaping.SecondOrderModel
        The design model (omega_n, zeta from the fit, gamma_in from the settings).
    settings : ShapingSettings

    Returns
    -------
    ShapeStep
        ``x0`` holds the residual at t_s + T [rad, rad/s] that was targeted.
    """
    e_stop = np.array(residual_state_at_stop(fit))
    A, _ = shaping.state_matrices(model)
    lag = float(t_stop_s) - (float(t_s) + float(T_s))
    # the arm holds after t_s + T: free dynamics carry the state back to t_s + T
    x_err = scipy.linalg.expm(-A * max(lag, 0.0)) @ e_stop
    dt = settings.grid_dt_s
    t_rel = shaping.design_grid(T_s, dt)
    T = float(t_rel[-1])
    # the increment sees the error as if it rang from t_s: x0 with e^{AT} x0 = x_err
    x0 = np.linalg.solve(scipy.linalg.expm(A * T), x_err)
    corr = shaping.design_correction(
        model, x0, t_rel, np.zeros_like(t_rel), settings.design, wrist_rate_at_end=0.0
    )
    k_end = math.ceil(max(t_s + T, float(traj.t_end_s)) / dt - 1e-9)
    t: _F64 = np.asarray(np.arange(k_end + 1) * dt, dtype=np.float64)
    q, qd, qdd = sample_on_grid(traj, t)
    if not np.all(np.isfinite(corr.u_corr)):
        raise ShapingError("ILC increment is not finite")
    qw, qdw, qddw = shaping.apply_correction(
        t, q[:, 2], qd[:, 2], qdd[:, 2], t_s, corr, settings.design.beta
    )
    q[:, 2], qd[:, 2], qdd[:, 2] = qw, qdw, qddw
    new = SampledTrajectory(t, q, qd, qdd, name=name)
    return ShapeStep(new, corr, float(t_s), T, (float(x_err[0]), float(x_err[1])), model)
