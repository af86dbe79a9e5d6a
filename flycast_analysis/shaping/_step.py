"""One shaping step (paper sections 4.3-4.5 applied to a commanded arm trajectory).

:func:`kkt_step` takes a commanded trajectory, the rod straight position (RSP)
time t_s and the identified second-order model, designs the correction of the
wrist acceleration on [t_s, t_s + T] (:mod:`flycast_analysis.shaping`) and
returns the next trajectory, sampled at the controller rate, with the
shoulder and elbow unchanged and every sample before t_s bit-identical; with a
velocity terminal (the robot's) the wrist is at rest at its last row, where the
arm holds (see :func:`kkt_step`, Notes).
The paper's and the ILC's updates of the lab's loop
(:mod:`flycast_analysis.iteration`) make their steps with it, from takes or on
the simulator.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..analysis import SecondOrderModel
from ..errors import ConfigError, ShapingError
from ..sim import JointTrajectory, SampledTrajectory
from ._design import apply_correction, design_correction, design_grid, interval_T
from ._kkt import Correction, ShapingDesign

_F64 = NDArray[np.float64]

#: Trial-analysis fields a shaping step needs.
TRIAL_FIELDS: tuple[str, ...] = (
    "rsp_time_s",
    "omega_n_rad_s",
    "zeta",
    "L2_m",
    "delta0",
    "delta_dot0",
)


#: How the shaped interval T is chosen (:func:`flycast_analysis.shaping.interval_T`).
INTERVAL_READINGS: tuple[str, ...] = ("fixed_end", "period_multiple")


# ----------------------------------------------------------------- settings
@dataclass(frozen=True)
class ShapingSettings:
    """Every designer parameter of one shaping step.

    Attributes
    ----------
    design : ShapingDesign
        Bernstein degree m, lambdas, beta, terminal constraint, quadrature.
    gamma_in : float
        Input gain of the second-order model [1].
    interval_reading : str
        How T is chosen: "fixed_end" (T = t_end - t_s) or "period_multiple"
        (T = period_multiple x the damped period, t_end := t_s + T).
    t_end_s : float
        End of the shaped interval for "fixed_end" [s] (paper: 0.8 s).
    period_multiple : float
        Number of damped periods for "period_multiple" [1].
    grid_dt_s : float
        Step of the design grid and of the written trajectory [s] (1 kHz: 1e-3).
    """

    design: ShapingDesign
    gamma_in: float
    interval_reading: str = "period_multiple"
    t_end_s: float = 0.8
    period_multiple: float = 1.0
    grid_dt_s: float = 1e-3
    #: T in damped periods when design.design == "robust" (period_multiple reading)
    robust_period_multiple: float = 3.0
    #: +- first-mode offset of the robust ILC's time-scaled probe trials [%]; 0 = none

    def __post_init__(self) -> None:
        if not (math.isfinite(self.gamma_in) and self.gamma_in != 0):
            raise ShapingError(f"gamma_in must be finite and non-zero, got {self.gamma_in!r}")
        if not (math.isfinite(self.grid_dt_s) and 0 < self.grid_dt_s <= 0.05):
            raise ShapingError(f"grid_dt_s must be in (0, 0.05] s, got {self.grid_dt_s!r}")

    @classmethod
    def from_config(
        cls, section: Mapping[str, Any], *, terminal_key: str = "terminal", **overrides: Any
    ) -> ShapingSettings:
        """Build from the ``shaping`` config section; ``overrides`` replace keys by name.

        Raises
        ------
        ConfigError
            A key is missing or out of range; the message names ``shaping.<key>``.
        """
        sec = {**dict(section), **{k: v for k, v in overrides.items() if v is not None}}
        design = ShapingDesign.from_config(sec, terminal_key=terminal_key)
        reading = sec.get("interval_reading")
        if reading not in INTERVAL_READINGS:
            raise ConfigError(
                f"shaping.interval_reading must be one of {', '.join(INTERVAL_READINGS)}, "
                f"got {reading!r}"
            )
        # gamma_in > 0: 0 leaves the model without input (no correction exists);
        # a negative gain would flip the correction's sign (the paper sweeps
        # positive gains only, Fig. 8). T > 0 whichever reading is used.
        sec.setdefault("robust_period_multiple", 3.0)
        for key in (
            "gamma_in",
            "t_end_s",
            "period_multiple",
            "grid_dt_s",
            "robust_period_multiple",
        ):
            v = sec.get(key)
            if (
                isinstance(v, bool)
                or not isinstance(v, int | float)
                or not (math.isfinite(v) and v > 0)
            ):
                raise ConfigError(f"shaping.{key} must be a finite number > 0, got {v!r}")
        try:
            return cls(
                design=design,
                gamma_in=float(sec["gamma_in"]),
                interval_reading=str(sec["interval_reading"]),
                t_end_s=float(sec["t_end_s"]),
                period_multiple=float(sec["period_multiple"]),
                grid_dt_s=float(sec["grid_dt_s"]),
                robust_period_multiple=float(sec["robust_period_multiple"]),
            )
        except KeyError as exc:
            raise ConfigError(f"shaping.{exc.args[0]} is missing") from None
        except ShapingError as exc:
            raise ConfigError(f"shaping: {exc}") from None

    def to_dict(self) -> dict[str, Any]:
        """JSON-able plain types."""
        return {
            **self.design.to_dict(),
            "gamma_in": self.gamma_in,
            "interval_reading": self.interval_reading,
            "t_end_s": self.t_end_s,
            "period_multiple": self.period_multiple,
            "grid_dt_s": self.grid_dt_s,
            "robust_period_multiple": self.robust_period_multiple,
        }


# -------------------------------------------------------------- one step
@dataclass(frozen=True)
class KktStep:
    """The outcome of one shaping step.

    Attributes
    ----------
    trajectory : SampledTrajectory
        The next commanded trajectory on [0, max(t_s + T, end of the previous)]
        (held afterwards).
    correction : Correction
        The designed correction (for beta = 1) on [0, T] from t_s.
    t_s : float
        RSP time the correction starts at [s].
    T_s : float
        Shaped interval [s].
    x0 : tuple of 2 floats
        (delta0 [rad], delta_dot0 [rad/s]) at t_s.
    model : SecondOrderModel
    """

    trajectory: SampledTrajectory
    correction: Correction
    t_s: float
    T_s: float
    x0: tuple[float, float]
    model: SecondOrderModel

    def to_dict(self) -> dict[str, Any]:
        """JSON-able summary (the trajectory itself is written separately)."""
        return {
            "t_s": self.t_s,
            "T_s": self.T_s,
            "x0": list(self.x0),
            "model": self.model.to_dict(),
            "correction": self.correction.to_dict(),
        }


def trajectory_to_dict(traj: JointTrajectory) -> dict[str, Any]:
    """JSON-able description of a trajectory (its ``to_dict`` if it has one)."""
    to_dict = getattr(traj, "to_dict", None)
    if callable(to_dict):
        return dict(to_dict())
    return {"name": traj.name, "t_end_s": float(traj.t_end_s)}


def _finite(value: Any, name: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ShapingError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ShapingError(f"{name} must be finite, got {value!r}")
    return v


def sample_on_grid(traj: JointTrajectory, t: _F64) -> tuple[_F64, _F64, _F64]:
    """(q, qd, qdd), each (len(t), 3), of ``traj`` on the grid ``t`` [s].

    Where ``traj`` is a :class:`SampledTrajectory` whose knots coincide with
    the start of ``t``, its stored samples are copied (not re-interpolated),
    so iterating keeps every sample before the RSP bit-identical.
    """
    q, qd, qdd = traj.evaluate(t)
    if isinstance(traj, SampledTrajectory):
        n = min(traj.t.size, t.size)
        same = int(np.argmin(traj.t[:n] == t[:n])) if not np.all(traj.t[:n] == t[:n]) else n
        q[:same], qd[:same], qdd[:same] = traj.q[:same], traj.qd[:same], traj.qdd[:same]
    return q, qd, qdd


def sample_trajectory(
    traj: JointTrajectory, dt_s: float, name: str | None = None
) -> SampledTrajectory:
    """``traj`` sampled every ``dt_s`` [s] from 0 to its end (rounded up to the grid)."""
    k_end = math.ceil(float(traj.t_end_s) / dt_s - 1e-9)
    t: _F64 = np.asarray(np.arange(k_end + 1) * dt_s, dtype=np.float64)
    q, qd, qdd = sample_on_grid(traj, t)
    return SampledTrajectory(t, q, qd, qdd, name=name or f"{traj.name}_sampled")


def interval_length(settings: ShapingSettings, t_s: float, omega_d_rad_s: float) -> float:
    """The shaped interval T [s] for ``settings.interval_reading`` (:class:`ShapingSettings`)."""
    return float(
        interval_T(
            settings.interval_reading,  # type: ignore[arg-type]
            t_s=t_s,
            t_end_s=settings.t_end_s,
            omega_d_rad_s=omega_d_rad_s,
            multiple=settings.robust_period_multiple
            if settings.design.design == "robust"
            else settings.period_multiple,
        )
    )


def kkt_step(
    traj: JointTrajectory,
    *,
    t_s: float,
    omega_n_rad_s: float,
    zeta: float,
    delta0: float,
    delta_dot0: float,
    settings: ShapingSettings,
    name: str = "shaped",
) -> KktStep:
    """Shape the wrist acceleration of ``traj`` on [t_s, t_s + T] once.

    Parameters
    ----------
    traj : JointTrajectory
        The commanded trajectory the model was identified on (angles in the
        arm's reading; only the wrist, index 2, is changed).
    t_s : float
        RSP time [s], > 0.
    omega_n_rad_s, zeta : float
        Identified model [rad/s], [1].
    delta0, delta_dot0 : float
        Model state at t_s [rad], [rad/s].
    settings : ShapingSettings
    name : str
        Label of the new trajectory.

    Returns
    -------
    KktStep

    Raises
    ------
    ShapingError
        A non-finite or out-of-range input, a T too short for the model or an
        ill-conditioned KKT system.

    Notes
    -----
    The design grid is :func:`design_grid` (step ``grid_dt_s``, from
    t_s exactly); u_nom is the current wrist acceleration on it (zero where
    ``traj`` already holds). The new trajectory is sampled every
    ``grid_dt_s`` from 0 to the first sample at or after max(t_s + T, old
    end); samples before t_s are those of ``traj`` (bit-identical, see
    :func:`sample_on_grid`).

    End at rest: with ``terminal`` "velocity" or "velocity+acceleration" the
    wrist row cancels the nominal wrist rate at the *last* sample
    t_last = max(t_s + T, old end) rounded up to the grid, so the wrist
    velocity there is 0 to round-off; the last acceleration is the nominal's
    there (beta u_corr(T) = 0: every basis function vanishes at s = 1), i.e. 0
    when the nominal ends at rest (a held Gaussian cast, a previous shaped
    file), or the Gaussian's tail when t_last is the cast end. Shoulder and
    elbow are the nominal's. With ``terminal = "paper"`` (the studies'
    reading) the wrist keeps moving at beta dv after t_s + T: such a file
    does not end at rest and the trajectory writer refuses it.
    """
    t_s = _finite(t_s, "t_s")
    if t_s <= 0:
        raise ShapingError(f"t_s (the RSP time) must be > 0, got {t_s!r}")
    for nm, v in (
        ("omega_n_rad_s", omega_n_rad_s),
        ("zeta", zeta),
        ("delta0", delta0),
        ("delta_dot0", delta_dot0),
    ):
        _finite(v, nm)
    model = SecondOrderModel(float(omega_n_rad_s), float(zeta), settings.gamma_in)
    T = interval_length(settings, t_s, model.omega_d_rad_s)
    dt = settings.grid_dt_s
    t_rel = design_grid(T, dt)
    T = float(t_rel[-1])
    # the new trajectory: the controller grid up to t_s + T (or the old end, if later)
    k_end = math.ceil(max(t_s + T, float(traj.t_end_s)) / dt - 1e-9)
    t: _F64 = np.asarray(np.arange(k_end + 1) * dt, dtype=np.float64)
    q, qd, qdd = sample_on_grid(traj, t)
    _, _, qdd_g = traj.evaluate(t_s + t_rel)
    x0 = (float(delta0), float(delta_dot0))
    x0_domega = None
    if settings.design.design == "robust" and settings.design.robust_x0 != "fixed":
        from ._robust import x0_sensitivity

        t_pre = np.linspace(0.0, t_s, max(round(t_s / dt), 2) + 1)
        x0_domega = x0_sensitivity(model, t_pre, traj.evaluate(t_pre)[2][:, 2], np.asarray(x0))
        if settings.design.robust_x0 == "model_delta":
            x0_domega[1] = 0.0
    # The wrist row must stop the wrist at the LAST row t[-1] >= t_s + T (the arm
    # holds after it), not at t_s + T: from t_s + T on the wrist follows the
    # nominal acceleration plus the constant offset beta dv, so its rate at t[-1]
    # is qd_nom(t[-1]) + beta dv. When the nominal still moves after t_s + T (a
    # shaped nominal whose previous interval was longer), targeting
    # qd_nom(t_s + T) left the file ending at -qd_nom(t_s + T) (a file must end at rest).
    corr = design_correction(
        model,
        np.asarray(x0),
        t_rel,
        qdd_g[:, 2],
        settings.design,
        wrist_rate_at_end=float(qd[-1, 2]),
        x0_domega=x0_domega,
    )
    qw, qdw, qddw = apply_correction(
        t, q[:, 2], qd[:, 2], qdd[:, 2], t_s, corr, settings.design.beta
    )
    q[:, 2], qd[:, 2], qdd[:, 2] = qw, qdw, qddw
    new = SampledTrajectory(t, q, qd, qdd, name=name)
    return KktStep(new, corr, t_s, T, x0, model)


# ------------------------------------------------------ from measured trials
