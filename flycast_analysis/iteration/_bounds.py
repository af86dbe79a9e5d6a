"""What the arm can do, as linear bounds on a wrist correction's coefficients.

A :class:`~flycast_analysis.shaping.WristCorrector` adds ``B(t) c`` to the
wrist's angle, rate and acceleration, so every joint limit of the wrist
(angle range, |rate|, |acceleration|, the jerk as the acceleration's change
between rows, as :func:`flycast_analysis.io.check_trajectory` reads it) and a
lab's own bound on the correction (its largest |angle| and |rate|) is a linear
inequality ``A c <= b``. The design (:mod:`._twin`) carries them as penalties
while it searches, and the written file is then cut back along the step from a
feasible base until every bound holds (:meth:`CorrectionBounds.largest_step`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from ..io import JointLimits
from ..shaping import WristCorrector

_F64 = NDArray[np.float64]

#: Share of each limit the design may use [1]: the rest is room for the %.9g
#: round-off of the written file and the checks' own slack (heuristic; the
#: checks themselves allow ~5e-9 relative).
LIMIT_USE = 0.995
#: Wrist column of a joint trajectory.
WRIST = 2


@dataclass(frozen=True)
class CorrectionBounds:
    """``A c <= b``, one row per grid time and bound, with each row's name and scale.

    Attributes
    ----------
    A : ndarray, shape (m, n)
    b : ndarray, shape (m,)
    scale : ndarray, shape (m,)
        The bound each row compares with (for a relative violation) [rad, rad/s, ...].
    kind : tuple of str, length m
        What the row bounds ("wrist angle", "wrist rate", ..., "correction angle").
    t : ndarray, shape (m,)
        The grid time of the row [s].
    """

    A: _F64
    b: _F64
    scale: _F64
    kind: tuple[str, ...]
    t: _F64

    def violation(self, c: _F64) -> _F64:
        """(A c - b) / scale per row [1]: > 0 where a bound is broken."""
        return (self.A @ c - self.b) / self.scale

    def worst(self, c: _F64) -> tuple[float, str, float]:
        """(largest relative violation [1], its bound's name, its time [s])."""
        if self.b.size == 0:
            return -math.inf, "", math.nan
        v = self.violation(c)
        i = int(np.argmax(v))
        return float(v[i]), self.kind[i], float(self.t[i])

    @cached_property
    def _groups(self) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """The rows sorted by kind (kinds in sorted order), and where each kind starts."""
        names = sorted(set(self.kind))
        index = {name: i for i, name in enumerate(names)}
        which = np.array([index[k] for k in self.kind], dtype=np.intp)
        order = np.argsort(which, kind="stable")
        starts = np.searchsorted(which[order], np.arange(len(names)))
        return order, starts

    def penalty(self, c: _F64) -> _F64:
        """One residual per kind of bound (kinds sorted by name): its largest relative
        violation, or 0 [1]."""
        if self.b.size == 0:
            return np.zeros(0)
        v = self.violation(c)
        # the design calls this for every trial of its search: one reduction, no per-kind masks
        order, starts = self._groups
        worst = np.maximum.reduceat(v[order], starts)
        return np.where(worst > 0.0, worst, 0.0)  # max(0, x) as Python's max reads a NaN

    def largest_step(self, c0: _F64, c1: _F64) -> float:
        """Largest a in [0, 1] with c0 + a (c1 - c0) inside every bound (c0 must be inside)."""
        if self.b.size == 0:
            return 1.0
        r0 = self.A @ c0 - self.b
        d = self.A @ (c1 - c0)
        grow = d > 0
        if not grow.any():
            return 1.0
        return float(np.clip(np.min(-r0[grow] / d[grow]), 0.0, 1.0))


def correction_bounds(
    corrector: WristCorrector,
    limits: JointLimits,
    *,
    correction_max_rad: float = math.inf,
    correction_rate_max_rad_s: float = math.inf,
    fastest_scale: float = 1.0,
) -> CorrectionBounds:
    """The wrist's joint limits and the correction's own bounds on ``corrector``'s grid.

    Rows are made only where the correction can change the file (from the
    correction's start on; the angle also after its end, where the terminal
    shift holds). The jerk rows bound the change of the acceleration from one
    row to the next by ``jerk_max h``, as the trajectory check does.

    ``fastest_scale`` c <= 1 is the time scale of the fastest file played from
    this one (the fast probe, played c times as long): its rates are the file's
    / c, accelerations / c^2 and jerks / c^3, so the file's own bounds are
    tightened by c, c^2 and c^3 for that probe to keep the limits too.
    """
    c = float(fastest_scale)
    t = corrector.t
    q, qd, qdd = corrector.cast_samples()
    b0, b1, b2 = corrector.basis()
    h = float(t[1] - t[0])
    on = t >= corrector.shape.t_s - 0.5 * h
    inside = on & (t <= corrector.shape.t_end_s + 0.5 * h)
    rows_A: list[_F64] = []
    rows_b: list[_F64] = []
    rows_s: list[_F64] = []
    kinds: list[str] = []
    rows_t: list[_F64] = []

    def add(
        mask: NDArray[np.bool_],
        A: _F64,
        base: _F64,
        lo: float,
        hi: float,
        name: str,
        times: _F64 = t,
    ) -> None:
        """lo <= base + A c <= hi on the masked rows (an infinite bound adds no row)."""
        scale = max(abs(b) for b in (lo, hi) if math.isfinite(b))
        n_rows = int(mask.sum())
        for sign, bound in ((1.0, hi), (-1.0, lo)):
            if math.isfinite(bound):
                rows_A.append(sign * A[mask])
                rows_b.append(sign * (bound - base[mask]))
                rows_s.append(np.full(n_rows, scale))
                kinds.extend([name] * n_rows)
                rows_t.append(times[mask])

    w = WRIST
    lo, hi = float(limits.angle_min_rad[w]), float(limits.angle_max_rad[w])
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo) * LIMIT_USE
    add(on, b0, q[:, w], mid - half, mid + half, "wrist angle")
    v = float(limits.velocity_max_rad_s[w]) * LIMIT_USE * c
    add(inside, b1, qd[:, w], -v, v, "wrist rate")
    a = float(limits.acceleration_max_rad_s2[w]) * LIMIT_USE * c**2
    add(inside, b2, qdd[:, w], -a, a, "wrist acceleration")
    # the jerk check reads the acceleration change between rows: a probe played
    # c times as long has rows h apart in its own time, jerks / c^3
    j = float(limits.jerk_max_rad_s3[w]) * h * LIMIT_USE * c**3
    dmask = inside[1:] | inside[:-1]
    add(dmask, np.diff(b2, axis=0), np.diff(qdd[:, w]), -j, j, "wrist jerk", t[1:])
    zero = np.zeros(t.size)
    if math.isfinite(correction_max_rad):
        add(on, b0, zero, -correction_max_rad, correction_max_rad, "correction angle")
    if math.isfinite(correction_rate_max_rad_s):
        r = correction_rate_max_rad_s
        add(inside, b1, zero, -r, r, "correction rate")
    n = corrector.shape.n_coefficients
    if not rows_A:
        e = np.zeros(0)
        return CorrectionBounds(np.zeros((0, n)), e, e, (), e)
    return CorrectionBounds(
        np.concatenate(rows_A),
        np.concatenate(rows_b),
        np.concatenate(rows_s),
        tuple(kinds),
        np.concatenate(rows_t),
    )
