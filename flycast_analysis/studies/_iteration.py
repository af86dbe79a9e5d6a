"""The studies' view of a loop run on the simulator: one record per iteration (Table 2).

The loop itself is :func:`flycast_analysis.iteration.iterate` (the engine the
lab's workflow runs too); a study plays it on the simulator
(:class:`~flycast_analysis.iteration.SimulatorPlant`) and reads the result as
:class:`IterativeResult`: per iteration the trajectory, its simulation, RSP,
fit, peak-to-peak and the step designed from it (:func:`result_from_loop`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ..analysis import SimMeasurement
from ..iteration import LoopResult
from ..shaping import KktStep, ShapingSettings, trajectory_to_dict
from ..sim import JointTrajectory, SimResult

__all__ = ["IterationRecord", "IterativeResult", "result_from_loop"]


@dataclass(frozen=True)
class IterationRecord:
    """One iteration of a study's loop.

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
    step : KktStep or None
        The KKT step designed from this iteration (giving iteration n + 1);
        None for the last one and for the twin update (no KKT step).
    status : str
        The engine's verdict: "nominal", "accepted" or "refused".
    """

    n: int
    trajectory: JointTrajectory
    sim: SimResult
    measurement: SimMeasurement
    step: KktStep | None = None
    status: str = "accepted"

    def to_dict(self) -> dict[str, Any]:
        """JSON-able summary (no time series)."""
        return {
            "n": self.n,
            "status": self.status,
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
        Why the loop stopped before n_max (None if it reached it).
    x0_source, fit_start : str
    details : dict or None
        What the twin update records besides the takes (its calibration,
        interval, takes played), written as ``"twin"``.
    update : str
        The update rule ("paper", "ilc", "twin").
    """

    records: tuple[IterationRecord, ...]
    settings: ShapingSettings
    sysid_method: str = "nls"
    stopped: str | None = None
    x0_source: str = "fit"
    fit_start: str = "rsp"
    details: dict[str, Any] | None = None
    update: str = "paper"

    def table(self, reading: str = "rsp") -> dict[str, list[Any]]:
        """The Table 2 analog: one entry per iteration n (NaN -> None)."""

        def num(v: float | None) -> float | None:
            return None if v is None or not math.isfinite(v) else float(v)

        keys = (
            "n_max", "peak_to_peak_m", "peak_to_peak_rsp_m", "peak_to_peak_arm_stop_m",
            "f_d_hz", "zeta", "rsp_time_s", "arm_stop_time_s", "T_s", "status",
        )  # fmt: skip
        out: dict[str, list[Any]] = {k: [] for k in keys}
        # the twin keeps one interval for every step (no per-step KktStep)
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
            out["status"].append(r.status)
            if r.step is not None:
                out["T_s"].append(num(r.step.T_s))
            else:
                last = i == len(self.records) - 1
                out["T_s"].append(num(twin_T) if twin_T is not None and not last else None)
        return out

    def best(self, reading: str = "rsp") -> IterationRecord:
        """The accepted iteration with the least peak-to-peak in ``reading``."""
        ok = [r for r in self.records if r.status != "refused"] or list(self.records)
        return min(ok, key=lambda r: r.measurement.peak_to_peak_m(reading))

    def to_dict(self) -> dict[str, Any]:
        """JSON-able summary (no time series)."""
        return {
            "settings": self.settings.to_dict(),
            "update": self.update,
            "sysid_method": self.sysid_method,
            "x0_source": self.x0_source,
            "fit_start": self.fit_start,
            "stopped": self.stopped,
            "iterations": [r.to_dict() for r in self.records],
            **({"twin": self.details} if self.details is not None else {}),
        }


def result_from_loop(
    loop: LoopResult,
    settings: ShapingSettings,
    *,
    update: str,
    worse_by_points: float,
    acceptance: str,
    sysid_method: str,
    x0_source: str,
    fit_start: str,
) -> IterativeResult:
    """A loop run on the simulator as the studies read it (one record per iteration).

    Each record is the iteration's first repeat (a study plays one take per
    file, on the one rod); its ``step`` is the KKT step that designed the next
    iteration's file (the paper's and the ILC's updates).
    """
    hist = loop.history
    verdicts = {v.k: v.status for v in loop.verdicts(worse_by_points, acceptance)}  # type: ignore[arg-type]
    records = []
    for i, it in enumerate(hist):
        tk = it.repeats[0]
        step = hist[i + 1].details if i + 1 < len(hist) else None
        records.append(
            IterationRecord(
                it.k,
                it.trajectory,
                tk.sim,
                tk.measurement,
                step if isinstance(step, KktStep) else None,
                verdicts.get(it.k, "accepted"),
            )
        )
    details = None
    if update == "twin" and len(hist) > 1:
        tw = hist[1].record.get("twin") or {}
        details = {
            "calibration": tw.get("calibration"),
            "t_s": tw.get("t_s"),
            "interval_s": tw.get("T_s"),
            "twin_first_mode_hz": tw.get("twin_first_mode_hz"),
            "model_first_mode_hz": tw.get("model_first_mode_hz"),
            "takes": loop.takes,
            "iterations": [
                {
                    "n": it.k,
                    "kind": it.record.get("kind"),
                    "base_iteration": it.record.get("base_iteration"),
                    "coefficients_rad": it.record.get("coefficients_rad"),
                    "peak_correction_deg": it.record.get("peak_correction_deg"),
                }
                for it in hist[1:]
            ],
        }
    return IterativeResult(
        tuple(records), settings, sysid_method, loop.stopped, x0_source, fit_start, details, update
    )
