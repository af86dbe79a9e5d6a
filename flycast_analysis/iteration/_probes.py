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
from ..shaping import sample_trajectory
from ..sim import JointTrajectory, SampledTrajectory


def time_scaled(traj: JointTrajectory, c: float, dt_s: float = 1e-3) -> SampledTrajectory:
    """``traj`` played ``c`` times slower: q~(t) = q(t / c) [rad], sampled every ``dt_s`` [s].

    Rates are divided by c and accelerations by c^2 (the chain rule), so the
    table is the exact time scaling of ``traj`` at its knots; c > 1 probes a
    rod whose modes are c times higher, c < 1 one whose modes are lower.
    """
    if not (math.isfinite(c) and c > 0):
        raise ShapingError(f"time scale c must be a finite number > 0, got {c!r}")
    s = sample_trajectory(traj, dt_s)
    t = np.asarray(s.t * c, dtype=np.float64)
    return SampledTrajectory(t, s.q, s.qd / c, s.qdd / c**2, name=f"{s.name}_time_x{c:g}")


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
