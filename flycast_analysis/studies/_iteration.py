"""Iterative trajectory shaping on the simulator (paper section 4.6).

:func:`shape_iteratively`: iteration 0 simulates the nominal cast; for
n = 1 ... n_max the previous iteration's RSP and identified model give the
correction (:func:`flycast_analysis.shaping.shape_step`), and the new
trajectory is simulated and measured again
(:func:`flycast_analysis.analysis.measure_sim`); every iteration's
trajectory, simulation, RSP, fit, correction and peak-to-peak is kept.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

from ..analysis import (
    WINDOW_S,
    SimMeasurement,
    measure_sim,
)
from ..errors import (
    ConfigError,
    EventNotFound,
    IdentificationError,
    ShapingError,
    SimulationError,
    TrackError,
)
from ..shaping import (
    ShapeStep,
    ShapingSettings,
    shape_step,
    trajectory_to_dict,
)
from ..sim import ArmParams, JointTrajectory, RodParams, SimResult, simulate_cast

__all__ = [
    "IterationRecord",
    "IterativeResult",
    "growth_refusal",
    "measure_trajectory",
    "shape_iteratively",
]


#: Relative growth of the measured peak-to-peak that stops a robust-design
#: iteration (:func:`shape_iteratively`): the issue's 2 % "within the best so far".
MONOTONE_TOL = 0.02
#: Largest relative change of the identified frequency an ILC step accepts as
#: "the same first mode" (heuristic: the modes of the chain are >= 3x apart).
ILC_MODE_TOL = 0.3
#: Extra trials per ILC iteration after a worse one (heuristic: the first probe of
#: a higher mode's gain can have the wrong sign; one secant fixes it).
ILC_RETRIES = 2


# ---------------------------------------------------------- the iteration
@dataclass(frozen=True)
class IterationRecord:
    """One iteration of :func:`shape_iteratively`.

    Attributes
    ----------
    n : int
        Shapings applied to the trajectory (0 = nominal).
    trajectory : JointTrajectory
        The trajectory simulated in this iteration.
    sim : SimResult
        Its simulation.
    measurement : SimMeasurement
        RSP, fit and peak-to-peak of ``sim``.
    step : ShapeStep or None
        The shaping designed from this iteration (giving iteration n + 1);
        None for the last one.
    """

    n: int
    trajectory: JointTrajectory
    sim: SimResult
    measurement: SimMeasurement
    step: ShapeStep | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-able summary (no time series)."""
        return {
            "n": self.n,
            "trajectory": trajectory_to_dict(self.trajectory),
            "measurement": self.measurement.to_dict(),
            "step": self.step.to_dict() if self.step is not None else None,
        }


@dataclass(frozen=True)
class IterativeResult:
    """Every iteration of the shaping of one cast.

    Attributes
    ----------
    records : tuple of IterationRecord
        Iterations 0 (nominal) ... n (n <= n_max).
    settings : ShapingSettings
    sysid_method : str
    stopped : str or None
        Why the iteration stopped before n_max (None if it reached it).
    details : dict or None
        What an iteration other than the KKT design's records besides the
        trials (the twin's calibration, interval and trial count,
        :func:`~._twin.shape_with_twin`); written as ``"twin"``.
    """

    records: tuple[IterationRecord, ...]
    settings: ShapingSettings
    sysid_method: str = "nls"
    stopped: str | None = None
    x0_source: str = "fit"
    fit_start: str = "rsp"
    details: dict[str, Any] | None = None

    def table(self, reading: str = "rsp") -> dict[str, list[Any]]:
        """The Table 2 analog: one entry per iteration n (NaN -> None)."""

        def num(v: float | None) -> float | None:
            return None if v is None or not math.isfinite(v) else float(v)

        out: dict[str, list[Any]] = {
            k: []
            for k in (
                "n_max",
                "peak_to_peak_m",
                "peak_to_peak_rsp_m",
                "peak_to_peak_arm_stop_m",
                "f_d_hz",
                "zeta",
                "rsp_time_s",
                "arm_stop_time_s",
                "T_s",
            )
        }
        # the twin iteration keeps one interval for every step (no per-step ShapeStep)
        twin_T = (self.details or {}).get("interval_s")
        for i, r in enumerate(self.records):
            m = r.measurement
            out["n_max"].append(r.n)
            out["peak_to_peak_m"].append(num(m.peak_to_peak_m(reading)))
            out["peak_to_peak_rsp_m"].append(num(m.p2p_rsp.value_m))
            out["peak_to_peak_arm_stop_m"].append(num(m.p2p_stop.value_m))
            out["f_d_hz"].append(num(m.fit.f_d_hz) if m.fit else None)
            out["zeta"].append(num(m.fit.zeta) if m.fit else None)
            out["rsp_time_s"].append(num(m.rsp.t_s))
            out["arm_stop_time_s"].append(num(m.arm_stop_t_s))
            if r.step is not None:
                out["T_s"].append(num(r.step.T_s))
            else:
                last = i == len(self.records) - 1
                out["T_s"].append(num(twin_T) if twin_T is not None and not last else None)
        return out

    def best(self, reading: str = "rsp") -> IterationRecord:
        """The iteration with the least peak-to-peak in ``reading``."""
        return min(self.records, key=lambda r: r.measurement.peak_to_peak_m(reading))

    def to_dict(self) -> dict[str, Any]:
        """JSON-able summary (no time series)."""
        return {
            "settings": self.settings.to_dict(),
            "sysid_method": self.sysid_method,
            "x0_source": self.x0_source,
            "fit_start": self.fit_start,
            "stopped": self.stopped,
            "iterations": [r.to_dict() for r in self.records],
            **({"twin": self.details} if self.details is not None else {}),
        }


def measure_trajectory(
    rod: RodParams,
    arm: ArmParams,
    traj: JointTrajectory,
    n: int = 0,
    *,
    sysid_method: str = "nls",
    dt_s: float = 1e-3,
    duration_s: float = 2.0,
    window_s: float = WINDOW_S,
    sysid_rate_hz: float | None = None,
    fit_start: str = "rsp",
    fit_window_s: float | None = None,
) -> IterationRecord:
    """Simulate ``traj`` and measure it: an :class:`IterationRecord` without a step."""
    sim = simulate_cast(rod, arm, traj, dt_s=dt_s, duration_s=duration_s)
    meas = measure_sim(
        sim,
        traj.t_end_s,
        sysid_method=sysid_method,
        window_s=window_s,
        sysid_rate_hz=sysid_rate_hz,
        fit_start=fit_start,
        fit_window_s=fit_window_s,
    )
    return IterationRecord(n, traj, sim, meas)


def growth_refusal(n: int, got_m: float, best_m: float, kept: int) -> str | None:
    """Why iteration ``n`` is refused, or None: its measured peak-to-peak ``got_m`` [m]
    is above the best so far ``best_m`` [m] by more than :data:`MONOTONE_TOL` (or not
    finite); ``kept`` is the iteration kept instead."""
    if got_m <= best_m * (1.0 + MONOTONE_TOL):
        return None
    return (
        f"iteration {n}: measured peak-to-peak {got_m:.4g} m is above the best "
        f"so far {best_m:.4g} m (+{MONOTONE_TOL:.0%}); kept iteration {kept}"
    )


def shape_iteratively(
    rod: RodParams,
    arm: ArmParams,
    cast: JointTrajectory,
    *,
    n_max: int,
    settings: ShapingSettings,
    sysid_method: str = "nls",
    dt_s: float = 1e-3,
    duration_s: float = 2.0,
    window_s: float = WINDOW_S,
    sysid_rate_hz: float | None = None,
    x0_source: str = "fit",
    fit_start: str = "rsp",
    fit_window_s: float | None = None,
    nominal: IterationRecord | None = None,
    on_failure: Literal["raise", "stop"] = "raise",
) -> IterativeResult:
    """Shape a cast n_max times on the simulator (section 4.6).

    Iteration 0 simulates ``cast``; for n = 1 ... n_max the previous
    iteration's RSP and identified model give the correction (:func:`shape_step`),
    and the new trajectory (sampled every ``settings.grid_dt_s``) is simulated
    and measured again.

    Parameters
    ----------
    rod, arm : RodParams, ArmParams
    cast : JointTrajectory
        Nominal trajectory (a Gaussian cast or a sampled table).
    n_max : int
        Number of shapings, >= 0.
    settings : ShapingSettings
    sysid_method : {"nls", "pencil", "paper"}
    dt_s, duration_s : float
        Simulator step and record length [s].
    window_s : float
        Peak-to-peak window from the arm stop [s].
    sysid_rate_hz : float, optional
        Identification sample rate [Hz] (:func:`measure_sim`); None = the simulator's.
    x0_source : {"fit", "measured"}
        Model state at the RSP: the fit's (delta0, delta_dot0), or read off
        the simulated record (:attr:`SimMeasurement.x0_measured`).
    fit_start : {"rsp", "arm_stop"}
        Start of the identified record (:func:`measure_sim`).
    fit_window_s : float, optional
        Length of the identified record [s] (:func:`measure_sim`).
    nominal : IterationRecord, optional
        A precomputed iteration 0 of this cast (the sweep shares it).
    on_failure : {"raise", "stop"}
        When an iteration cannot be identified or shaped: raise, or return the
        iterations so far with ``stopped`` saying why.

    Returns
    -------
    IterativeResult

    Raises
    ------
    ShapingError, IdentificationError, EventNotFound, SimulationError
        With ``on_failure="raise"``; the message names the iteration.
    """
    if isinstance(n_max, bool) or int(n_max) != n_max or n_max < 0:
        raise ConfigError(f"n_max must be an integer >= 0, got {n_max!r}")
    if x0_source not in ("fit", "measured"):
        raise ConfigError(f"x0_source must be 'fit' or 'measured', got {x0_source!r}")
    if on_failure not in ("raise", "stop"):
        raise ConfigError(f"on_failure must be 'raise' or 'stop', got {on_failure!r}")

    def measure(traj: JointTrajectory, n: int, stretch: float = 1.0) -> IterationRecord:
        return measure_trajectory(
            rod,
            arm,
            traj,
            n,
            sysid_method=sysid_method,
            dt_s=dt_s,
            duration_s=duration_s * stretch,
            window_s=window_s,
            sysid_rate_hz=sysid_rate_hz,
            fit_start=fit_start,
            fit_window_s=fit_window_s,
        )

    rec = nominal or measure(cast, 0)
    records: list[IterationRecord] = []
    stopped: str | None = None
    first: ShapeStep | None = None
    ilc: Any = None  # _ilc.ModalIlc once the robust iteration needs it
    for n in range(1, int(n_max) + 1):
        try:
            fit = rec.measurement.fit
            if fit is None:
                raise IdentificationError(str(rec.measurement.fit_error))
            d0, dd0 = rec.measurement.x0(x0_source)
            if (
                settings.design.design == "robust"
                and first is not None
                and fit.method == "free"
                and abs(fit.omega_n_rad_s / first.model.omega_n_rad_s - 1.0) > ILC_MODE_TOL
            ):
                # the residual's slowest large mode is no longer the first one
                stopped = (
                    f"iteration {n}: the measured residual's mode ({fit.f_n_hz:.3g} Hz) is not "
                    f"the shaped first mode ({first.model.omega_n_rad_s / 2 / math.pi:.3g} Hz): "
                    "the first mode is below the others, nothing left for this model to cancel"
                )
                break
            step = None
            if settings.design.design == "robust" and first is not None and fit.method == "free":
                # robust design, n >= 2: modal ILC increment from the measured residual
                from ._ilc import ModalIlc

                if ilc is None:
                    r0 = records[0]
                    ilc = ModalIlc.start(
                        settings,
                        first,
                        (r0.sim, r0.measurement.arm_stop_t_s),
                        (rec.sim, rec.measurement.arm_stop_t_s),
                    )
                else:
                    ilc.observe(rec.sim, rec.measurement.arm_stop_t_s)
                if ilc.band:
                    # the accepted trajectory, time-scaled: its residual on rods whose
                    # first mode is off by the band (two more trials on the same rod)
                    from ._probes import time_scaled

                    probes = [
                        measure(time_scaled(rec.trajectory, 1.0 + e, dt_s), n, 1.0 + e)
                        for e in ilc.band
                    ]
                    ilc.observe_band([(p.sim, p.measurement.arm_stop_t_s) for p in probes])
                step = ilc.step(rec.trajectory, name=f"{getattr(cast, 'name', 'cast')}_iter{n}")
            step = step or shape_step(
                rec.trajectory,
                t_s=rec.measurement.rsp.t_s,
                omega_n_rad_s=fit.omega_n_rad_s,
                zeta=fit.zeta,
                delta0=d0,
                delta_dot0=dd0,
                settings=settings,
                name=f"{getattr(cast, 'name', 'cast')}_iter{n}",
            )
            first = first or step
            new = measure(step.trajectory, n)
            retries = 0
            while (
                ilc is not None
                and retries < ILC_RETRIES
                and not (new.measurement.p2p_stop.value_m <= rec.measurement.p2p_stop.value_m)
            ):
                # a worse trial still measures the gains: refresh them, retry from the
                # accepted trajectory (each retry is one more trial on the rod)
                accepted = [x.copy() for x in ilc.last]
                ilc.observe(new.sim, new.measurement.arm_stop_t_s)
                ilc.revert(accepted)
                retries += 1
                step = ilc.step(rec.trajectory, name=f"{getattr(cast, 'name', 'cast')}_iter{n}")
                new = measure(step.trajectory, n)
            if settings.design.design == "robust":
                # robust design: accept an iteration only if the *measured*
                # peak-to-peak does not grow (tolerance MONOTONE_TOL); else keep
                # the best trajectory and say why the iteration stopped
                best = min(
                    [r.measurement.p2p_stop.value_m for r in records]
                    + [rec.measurement.p2p_stop.value_m]
                )
                stopped = growth_refusal(n, new.measurement.p2p_stop.value_m, best, rec.n)
                if stopped:
                    break
            records.append(IterationRecord(rec.n, rec.trajectory, rec.sim, rec.measurement, step))
            rec = new
        except (
            ShapingError,
            IdentificationError,
            EventNotFound,
            SimulationError,
            TrackError,
        ) as exc:
            # TrackError: e.g. the shaped arm never stops inside the record, so the
            # peak-to-peak window lies beyond it
            msg = f"iteration {n}: {exc}"
            if on_failure == "raise":
                raise type(exc)(msg) from None
            stopped = msg
            break
    records.append(rec)
    return IterativeResult(tuple(records), settings, sysid_method, stopped, x0_source, fit_start)
