"""The paper's update (section 4.6): re-design the correction from the identified model.

From the best iteration's repeats, the mean of their identified models (RSP
time, omega_n, zeta, delta0, delta_dot0) gives one KKT correction of the
wrist acceleration on [t_s, t_s + T] (:func:`flycast_analysis.shaping.kkt_step`),
added with the gain beta to that iteration's file. This is the paper's
iteration; it re-designs from the model alone and never reads the measured
residual, so with beta < 1 the accumulated correction approaches the model's
(measured on rods the model does not describe: 90 -> 67 -> 46 % over three
iterations on the Table 1 rod), which is why it is not the lab's default.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import LoopError
from ..shaping import kkt_step, trajectory_to_dict
from ..sim import JointTrajectory, SampledTrajectory
from ._history import Design, Iteration, LoopContext


def blend_trajectories(
    base: JointTrajectory, other: JointTrajectory, fraction: float, dt_s: float, name: str
) -> SampledTrajectory:
    """``base + fraction (other - base)`` on a common grid of step ``dt_s`` [s].

    Both files are sampled from 0 to the later of their ends (the shorter one
    holds its last row, at rest); every angle, rate and acceleration is the
    same convex combination, so the blend ends at rest when both do and keeps
    every convex bound (a joint limit) both keep.
    """
    end = max(float(base.t_end_s), float(other.t_end_s))
    n = int(np.ceil(end / dt_s - 1e-9))
    t = np.arange(n + 1, dtype=np.float64) * dt_s
    qa, qda, qdda = base.evaluate(t)
    qb, qdb, qddb = other.evaluate(t)
    a = float(fraction)
    q, qd, qdd = (
        np.asarray(x, dtype=np.float64)
        for x in (qa + a * (qb - qa), qda + a * (qdb - qda), qdda + a * (qddb - qdda))
    )
    return SampledTrajectory(t, q, qd, qdd, name=name)


class PaperUpdate:
    """The update ``paper`` (module docstring)."""

    name = "paper"
    probes: tuple[str, ...] = ()

    def __init__(self, ctx: LoopContext):
        self.ctx = ctx

    def design(self, history: Sequence[Iteration], base: int) -> Design:
        it = history[base]
        models = [tk.model for tk in it.repeats]
        if not models or any(m is None for m in models):
            missing = [
                tk.name + (f" ({tk.model_error})" if tk.model_error else "")
                for tk in it.repeats
                if tk.model is None
            ]
            raise LoopError(
                f"iteration {it.k}: the paper's update needs the identified model of every repeat"
                + (f"; not identified: {', '.join(missing)}" if missing else "; no repeat")
            )
        mean = {
            "rsp_time_s": float(np.mean([tk.rsp_time_s for tk in it.repeats])),
            "omega_n_rad_s": float(np.mean([m.omega_n_rad_s for m in models])),  # type: ignore[union-attr]
            "zeta": float(np.mean([m.zeta for m in models])),  # type: ignore[union-attr]
            "delta0": float(np.mean([m.delta0 for m in models])),  # type: ignore[union-attr]
            "delta_dot0": float(np.mean([m.delta_dot0 for m in models])),  # type: ignore[union-attr]
        }
        step = kkt_step(
            it.trajectory,
            t_s=mean["rsp_time_s"],
            omega_n_rad_s=mean["omega_n_rad_s"],
            zeta=mean["zeta"],
            delta0=mean["delta0"],
            delta_dot0=mean["delta_dot0"],
            settings=self.ctx.shaping,
            name=f"{self.ctx.cast}_iter{len(history)}",
        )
        record = {
            "identified": {**mean, "takes": [tk.name for tk in it.repeats]},
            "step": step.to_dict(),
            "commanded_trajectory": trajectory_to_dict(it.trajectory),
        }
        return Design(step.trajectory, record, step)

    def blend(self, history: Sequence[Iteration], base: int, last: int, fraction: float) -> Design:
        traj = blend_trajectories(
            history[base].trajectory,
            history[last].trajectory,
            fraction,
            self.ctx.dt_s,
            f"{self.ctx.cast}_iter{len(history)}",
        )
        return Design(traj, {"blend_of": [base, last]})
