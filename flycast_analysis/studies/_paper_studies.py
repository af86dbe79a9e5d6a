"""The simulation studies of the paper's section 5 (Table 2, Figs. 6, 7, 9, 10).

Each study runs :func:`flycast_analysis.studies.shape_iteratively` on the
simulator and returns a frozen result whose ``to_dict`` is the JSON the
``flycast study`` subcommands write (the figures are drawn by
:mod:`flycast_analysis.report`). The γ_in × β sweep (Fig. 8)
lives in :mod:`flycast_analysis.studies`.

Settings every study shares are a :class:`StudySettings` (built from the
``studies`` and ``shaping`` config sections by :func:`study_settings`, in
:mod:`._study_settings`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.signal import find_peaks, lsim

from ..analysis import tip_lag
from ..errors import ConfigError
from ..sim import (
    GaussianCast,
    to_link_angles,
)
from ._iteration import IterationRecord, IterativeResult
from ._study_settings import StudySettings, StudyVariant

_F64 = NDArray[np.float64]

#: Table 2 of the paper: peak-to-peak [m] of the residual vibration after
#: n_max = 0 ... 5 shapings of the Table 1 cast.
PAPER_TABLE2_M: tuple[float, ...] = (2.804, 1.289, 0.785, 0.470, 0.542, 0.629)
#: Slope of theta_w,new against theta_w(t_end) in the paper's Fig. 9.
PAPER_FIG9_SLOPE = 1.261


def _num(v: float | None) -> float | None:
    return None if v is None or not math.isfinite(v) else float(v)


# ------------------------------------------------------------- Table 2
@dataclass(frozen=True)
class IterationsStudy:
    """The Table 2 analog: peak-to-peak after n_max = 0 ... N shapings.

    Attributes
    ----------
    result : IterativeResult
        Every iteration (trajectories, simulations, fits, corrections).
    settings : StudySettings
    """

    result: IterativeResult
    settings: StudySettings

    def table(self) -> dict[str, list[Any]]:
        """Columns n_max, peak_to_peak_m (configured reading), both readings, f_d_hz, zeta, ..."""
        tb = self.result.table(self.settings.reading)
        n = len(tb["n_max"])
        tb["paper_peak_to_peak_m"] = [
            PAPER_TABLE2_M[i] if i < len(PAPER_TABLE2_M) else None for i in range(n)
        ]
        return tb

    def to_dict(self) -> dict[str, Any]:
        """The JSON of ``flycast study iterations``."""
        tb = self.table()
        p = [v for v in tb["peak_to_peak_m"] if v is not None]
        best = int(np.nanargmin([np.nan if v is None else v for v in tb["peak_to_peak_m"]]))
        return {
            **tb,
            "peak_to_peak_reading": self.settings.reading,
            "best_n_max": best,
            "reduction_at_best": (1.0 - p[best] / p[0]) if p and p[0] > 0 else None,
            "stopped": self.result.stopped,
            "settings": self.settings.to_dict(),
            "iterations": [r.to_dict() for r in self.result.records],
            # the twin iteration's calibration, interval and trials spent
            **({"twin": self.result.details} if self.result.details is not None else {}),
        }


def iterations_study(settings: StudySettings, n_max: int = 5) -> IterationsStudy:
    """Run the Table 2 study: the nominal cast and n_max successive shapings.

    An iteration that cannot be designed or measured (e.g. a take whose
    damping is not identifiable) ends the study there: the iterations so far
    are kept and ``stopped`` says why, as a lab's loop would.
    """
    return IterationsStudy(settings.run(n_max, on_failure="stop"), settings)


# --------------------------------------------------------------- Fig. 6
@dataclass(frozen=True)
class ModelComparison:
    """Fig. 6: the simulated lag deflection after the RSP and the identified model's.

    Attributes
    ----------
    t_rel : ndarray
        Time from the RSP [s].
    lag_sim_m : ndarray
        Simulated lag deflection of the tip [m].
    model_free_m : ndarray
        offset + L2 x free response of the identified model from (delta0, delta_dot0) [m].
    model_full_m : ndarray
        offset + L2 x (free response + forced response to gamma_in u_nom) [m].
    fit : dict
        The identified model (sysid fit).
    rmse_free_m, rmse_full_m : float
        RMS differences to the simulation [m].
    """

    t_rel: _F64
    lag_sim_m: _F64
    model_free_m: _F64
    model_full_m: _F64
    fit: dict[str, Any]
    gamma_in: float
    rmse_free_m: float
    rmse_full_m: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-able (time series as lists)."""
        return {
            "t_rel_s": self.t_rel.tolist(),
            "lag_sim_m": self.lag_sim_m.tolist(),
            "model_free_m": self.model_free_m.tolist(),
            "model_full_m": self.model_full_m.tolist(),
            "fit": self.fit,
            "gamma_in": self.gamma_in,
            "rmse_free_m": self.rmse_free_m,
            "rmse_full_m": self.rmse_full_m,
        }


def model_comparison(record: IterationRecord, gamma_in: float) -> ModelComparison:
    """Compare the full rod model with the identified second-order model after the RSP.

    Raises
    ------
    IdentificationError
        The record has no fit.
    """
    from ..errors import IdentificationError

    m = record.measurement
    if m.fit is None:
        raise IdentificationError(f"iteration {record.n} has no identified model: {m.fit_error}")
    f = m.fit
    lag, _, _ = tip_lag(record.sim)
    t = record.sim.t
    k = int(np.searchsorted(t, m.rsp.t_s))
    tr = t[k:] - m.rsp.t_s
    _, _, qdd = record.trajectory.evaluate(t[k:])
    u = qdd[:, 2]  # theta_w'' in the arm's reading: the model input
    wn, z = f.omega_n_rad_s, f.zeta
    A = np.array([[0.0, 1.0], [-(wn**2), -2 * z * wn]])
    C = np.array([[1.0, 0.0]])
    x0 = np.array([f.delta0, f.delta_dot0])
    _, free, _ = lsim((A, np.array([[0.0], [0.0]]), C, [[0.0]]), np.zeros_like(tr), tr, X0=x0)
    _, full, _ = lsim((A, np.array([[0.0], [gamma_in]]), C, [[0.0]]), u, tr, X0=x0)
    base = f.offset_m + f.drift_m_s * tr
    mf = base + f.L2_m * np.asarray(free)
    mu = base + f.L2_m * np.asarray(full)
    y = lag[k:]
    return ModelComparison(
        tr,
        y,
        mf,
        mu,
        f.to_dict(),
        float(gamma_in),
        float(np.sqrt(np.mean((mf - y) ** 2))),
        float(np.sqrt(np.mean((mu - y) ** 2))),
    )


# --------------------------------------------------------------- Fig. 9
@dataclass(frozen=True)
class TerminalAngleStudy:
    """Fig. 9: the shaped terminal wrist angle against the nominal one.

    Attributes
    ----------
    theta_w_scale_deg : list of float
        The wrist rotations theta_w,scale tried [deg].
    theta_w_end_deg : list of float
        Nominal terminal wrist angle theta_w(t_end) [deg].
    theta_w_new_deg : list of float or None
        Terminal wrist angle after n_max shapings (None where it failed) [deg].
    slope, intercept_deg : float
        Least-squares line theta_w,new = slope theta_w(t_end) + intercept [1, deg].
    failures : list of str or None
    """

    theta_w_scale_deg: list[float]
    theta_w_end_deg: list[float]
    theta_w_new_deg: list[float | None]
    slope: float
    intercept_deg: float
    n_max: int
    failures: list[str | None]
    settings: StudySettings

    def to_dict(self) -> dict[str, Any]:
        """The JSON of ``flycast study terminal-angle``."""
        return {
            "theta_w_scale_deg": self.theta_w_scale_deg,
            "theta_w_end_deg": self.theta_w_end_deg,
            "theta_w_new_deg": self.theta_w_new_deg,
            "slope": _num(self.slope),
            "intercept_deg": _num(self.intercept_deg),
            "paper_slope": PAPER_FIG9_SLOPE,
            "n_max": self.n_max,
            "failures": self.failures,
            "settings": self.settings.to_dict(),
        }


def terminal_angle_study(
    settings: StudySettings, scales_deg: Sequence[float], n_max: int = 3
) -> TerminalAngleStudy:
    """Shape the cast for each wrist rotation theta_w,scale and fit theta_w,new(theta_w(t_end)).

    Raises
    ------
    ConfigError
        The study cast is not a Gaussian cast, or fewer than 2 scales succeed.
    """
    cast = settings.cast
    if not isinstance(cast, GaussianCast):
        raise ConfigError(
            "studies.cast must be a Gaussian cast preset for the terminal-angle study"
        )
    if len(scales_deg) < 2:
        raise ConfigError(f"terminal-angle study needs >= 2 scales, got {list(scales_deg)!r}")
    ends: list[float] = []
    news: list[float | None] = []
    fails: list[str | None] = []
    casts = []
    for sc in scales_deg:
        scale = cast.theta_scale.copy()
        scale[2] = math.radians(float(sc))
        casts.append(replace(cast, theta_scale=scale, name=f"{cast.name}_w{float(sc):g}"))
    # every scale's loop in step: each iteration's casts of all scales in one batch
    runs = settings.run_many(n_max, [StudyVariant(cast=c) for c in casts], on_failure="stop")
    for c, res in zip(casts, runs, strict=True):
        last = res.records[-1]
        end = float(c.evaluate([c.t_end_s])[0][0, 2])
        ends.append(math.degrees(end))
        if res.stopped is None:
            tr = last.trajectory
            news.append(math.degrees(float(tr.evaluate([tr.t_end_s])[0][0, 2])))
            fails.append(None)
        else:
            news.append(None)
            fails.append(res.stopped)
    ok = [i for i, v in enumerate(news) if v is not None]
    if len(ok) < 2:
        raise ConfigError(
            f"terminal-angle study: only {len(ok)} of {len(scales_deg)} scales could be shaped "
            f"({'; '.join(f for f in fails if f)})"
        )
    slope, icpt = np.polyfit([ends[i] for i in ok], [float(news[i]) for i in ok], 1)  # type: ignore[arg-type]
    return TerminalAngleStudy(
        [float(s) for s in scales_deg],
        ends,
        news,
        float(slope),
        float(icpt),
        n_max,
        fails,
        settings,
    )


# -------------------------------------------------------------- Fig. 10
def detect_rebound(t: _F64, omega: _F64, t_s: float, threshold_rad_s: float) -> dict[str, Any]:
    """Does the handle angular velocity fall after the RSP and then rise again?

    Parameters
    ----------
    t : ndarray
        Time [s].
    omega : ndarray
        Handle angular velocity [rad/s] (the sign of its largest magnitude is
        taken as the cast's direction).
    t_s : float
        RSP time [s].
    threshold_rad_s : float
        Least rise after the minimum that counts as a rebound [rad/s]
        (heuristic; guards against round-off wiggles).

    Returns
    -------
    dict
        ``rebound`` (bool), ``t_min_s``, ``omega_min_rad_s``: the first local
        minimum of the speed after the RSP below its RSP value;
        ``t_peak_after_s``, ``rise_rad_s``: the local maximum that follows it
        and the rise from the minimum to it (the re-acceleration of the handle,
        section 5.4).
    """
    k0 = int(np.searchsorted(t, t_s))
    sgn = 1.0 if np.nanmax(omega) >= -np.nanmin(omega) else -1.0
    w = sgn * np.asarray(omega[k0:], dtype=float)
    out: dict[str, Any] = {
        "rebound": False,
        "t_min_s": None,
        "omega_min_rad_s": None,
        "rise_rad_s": 0.0,
        "t_peak_after_s": None,
        "threshold_rad_s": float(threshold_rad_s),
    }
    mins, _ = find_peaks(-w)
    maxs, _ = find_peaks(w)
    for k in mins:
        if w[k] >= w[0]:  # it must have fallen from its RSP value first
            continue
        later = maxs[maxs > k]
        if later.size == 0:
            break
        j = int(later[0])
        out.update(
            t_min_s=float(t[k0 + k]),
            omega_min_rad_s=float(sgn * w[k]),
            rise_rad_s=float(w[j] - w[k]),
            t_peak_after_s=float(t[k0 + j]),
        )
        break
    out["rebound"] = bool(out["rise_rad_s"] > threshold_rad_s)
    return out


@dataclass(frozen=True)
class ReboundStudy:
    """Fig. 10: link angular velocities before and after shaping.

    Attributes
    ----------
    t : ndarray
        Time [s].
    omega_nominal, omega_shaped : ndarray, shape (N, 3)
        Angular velocity of upper arm, forearm, handle (absolute) [rad/s].
    rsp_time_s : float
    rebound_shaped, rebound_nominal : dict
        :func:`detect_rebound` of the handle velocity.
    """

    t: _F64
    omega_nominal: _F64
    omega_shaped: _F64
    rsp_time_s: float
    rebound_shaped: dict[str, Any]
    rebound_nominal: dict[str, Any]
    n_max: int
    settings: StudySettings
    peak_to_peak: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The JSON of ``flycast study rebound``."""
        return {
            "rebound": self.rebound_shaped["rebound"],
            "rebound_nominal": self.rebound_nominal["rebound"],
            "shaped": self.rebound_shaped,
            "nominal": self.rebound_nominal,
            "rsp_time_s": self.rsp_time_s,
            "n_max": self.n_max,
            "peak_to_peak": self.peak_to_peak,
            "settings": self.settings.to_dict(),
        }

    def columns(self) -> dict[str, _F64]:
        """The CSV columns (time, the three link rates before and after)."""
        out: dict[str, _F64] = {"t_s": self.t}
        for k, nm in enumerate(("upper_arm", "forearm", "handle")):
            out[f"omega_{nm}_nominal_rad_s"] = self.omega_nominal[:, k]
            out[f"omega_{nm}_shaped_rad_s"] = self.omega_shaped[:, k]
        return out


def rebound_study(
    settings: StudySettings, n_max: int = 3, threshold_rad_s: float = 0.5
) -> ReboundStudy:
    """Shape n_max times and test the handle velocity for the rebound (section 5.4).

    Raises
    ------
    ShapingError, IdentificationError, EventNotFound, SimulationError
        An iteration fails.
    """
    res = settings.run(n_max)
    nom, last = res.records[0], res.records[-1]
    reading = settings.arm.angle_reading
    w_nom = to_link_angles(reading, nom.sim.qd)
    w_new = to_link_angles(reading, last.sim.qd)
    t = nom.sim.t
    ts = nom.measurement.rsp.t_s
    return ReboundStudy(
        t,
        w_nom,
        w_new,
        ts,
        detect_rebound(t, w_new[:, 2], ts, threshold_rad_s),
        detect_rebound(t, w_nom[:, 2], ts, threshold_rad_s),
        n_max,
        settings,
        {
            "nominal_m": nom.measurement.peak_to_peak_m(settings.reading),
            "shaped_m": last.measurement.peak_to_peak_m(settings.reading),
        },
    )
