"""Time-scaled probe trials: a rod whose modes are off by a factor, measured on the rod itself.

Scale every stiffness of a chain by c^2 and its response to a trajectory
q(t) is, up to gravity and damping, the response of the *unscaled* chain to
the slowed trajectory q(t / c) read in time t / c: with t' = c t the
equations M x'' + C x' + c^2 K x = F(q'') become, in t', those of the
nominal chain driven by q(t' / c) (its joint accelerations are q'' / c^2),
with C / c in place of C and gravity scaled by 1 / c^2. So a lab can measure
how its trajectory would do on a rod whose first mode is off by c - 1 without
that rod: it plays the trajectory slowed (c > 1, a stiffer rod) or sped up
(c < 1, a softer rod) on its own rod. Measured on the Table 1 rod (the
robust iteration's trajectories 0, 1 and 3, c = 0.9 and 1.1 against rods
whose first mode is off by -10 % / +10 %): the first mode's residual at the
end of the correction agrees within 0.02 rad and the tip's peak-to-peak within
1-11 %.

The loop's probes (:data:`PROBE_SCALES`): ``probe_slow`` plays an
iteration's file 1 + b times slower (a rod whose modes are b higher),
``probe_fast`` 1 - b times (b lower), b = ``loop.twin.band_pct`` / 100.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ShapingError
from ..sim import JointTrajectory, SampledTrajectory


def time_scaled(traj: JointTrajectory, c: float, dt_s: float = 1e-3) -> SampledTrajectory:
    """``traj`` played ``c`` times slower: q~(t) = q(t / c) [rad], sampled every ``dt_s`` [s].

    Rates are divided by c and accelerations by c^2 (the chain rule). The
    result is sampled on the controller's grid (every ``dt_s`` from 0 to the
    first sample at or after c t_end), so a probe is a robot file like any
    other; ``traj`` is evaluated between its own samples by its quintic
    interpolation (exact for the polynomial corrections, ~1e-9 rad otherwise).
    c > 1 probes a rod whose modes are c times higher, c < 1 one whose modes
    are lower.
    """
    if not (math.isfinite(c) and c > 0):
        raise ShapingError(f"time scale c must be a finite number > 0, got {c!r}")
    n = math.ceil(c * float(traj.t_end_s) / dt_s - 1e-9)
    t = np.arange(n + 1, dtype=np.float64) * dt_s
    q, qd, qdd = traj.evaluate(np.minimum(t / c, float(traj.t_end_s)))
    return SampledTrajectory(t, q, qd / c, qdd / c**2, name=f"{traj.name}_time_x{c:g}")


def probe_scale(purpose: str, band: float) -> float:
    """The time scale c of a take's ``purpose`` for the band ``band`` [1] (1 for a repeat)."""
    if purpose == "probe_slow":
        return 1.0 + band
    if purpose == "probe_fast":
        return 1.0 - band
    if purpose == "repeat":
        return 1.0
    raise ShapingError(f"unknown take purpose {purpose!r}")


#: The probes of an iteration, slow first (the order of every list of probes).
PROBES: tuple[str, ...] = ("probe_slow", "probe_fast")
