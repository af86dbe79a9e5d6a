"""The move-to-start segment of a robot file: a quintic from home, at rest, to the source's start.

With ``robot.move_to_start_s > 0`` the file begins at home
(``robot.home_deg``, controller angles) at rest and reaches the source's
first row at ``T`` by the quintic per joint that matches (home, 0, 0) at 0
and the first row's (q, q', q'') at ``T``, in the source's convention (where
the limits are exact): C² at the join, at rest at home, and at rest at its
end as the source's first row is (|q'| < 0.5 deg/s, |q''| < 100 deg/s²).
Rest to rest it is ``D (10 u³ - 15 u⁴ + 6 u⁵)``, whose peaks 15/8 D/T
(velocity), 10/√3 D/T² (acceleration) and 60 D/T³ (jerk, at the ends) give a
first ``T``; then ``T`` (on the controller's grid) grows by 2 % steps until
the quintic's exact extrema (the roots of its derivatives) are within the
limits. Our choice: a configured duration too short for the limits is
lengthened, not refused, and the export says so
(:attr:`MoveToStart.lengthened`); a home outside the angle limits is refused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import polynomial as P
from numpy.typing import ArrayLike, NDArray

from ..errors import TrajectoryError
from ._trajectory_checks import JOINTS, JointLimits

_F64 = NDArray[np.float64]
Triple = tuple[_F64, _F64, _F64]
#: Steps of the move-to-start duration search: x1.02 per step, up to x50.
_GROW, _MAX_STEPS = 1.02, 200


@dataclass(frozen=True)
class MoveToStart:
    """The quintic from home (at rest) to the source's first row, in the source's convention.

    Attributes
    ----------
    duration_s : float
        Its duration T [s] (on the controller's grid).
    configured_s : float
        ``robot.move_to_start_s`` [s]; T is longer when the limits need it.
    coefficients : ndarray, shape (6, 3)
        Per joint, p(u) = sum_k c_k u^k on u = tau / T in [0, 1] [rad].
    home : ndarray, shape (3,)
        Home in the source's convention [rad].
    """

    duration_s: float
    configured_s: float
    coefficients: _F64
    home: _F64

    @property
    def lengthened(self) -> bool:
        """True when the limits needed more than the configured duration."""
        return self.duration_s > self.configured_s + 1e-12

    def evaluate(self, tau: ArrayLike) -> Triple:
        """(q [rad], q' [rad/s], q'' [rad/s²]) at ``tau`` in [0, T] [s], each (len(tau), 3)."""
        T = self.duration_s
        u = np.asarray(tau, dtype=np.float64) / T
        c = self.coefficients
        out: list[_F64] = []
        for n in range(3):
            d = P.polyder(c, n) if n else c
            out.append(np.asarray(P.polyval(u, d).T / T**n, dtype=np.float64))
        return out[0], out[1], out[2]

    def extrema(self) -> dict[str, tuple[_F64, _F64]]:
        """Exact (min, max) per joint of the angle, velocity, acceleration and jerk on [0, T]."""
        T = self.duration_s
        out = {}
        for n, name in enumerate(("angle", "velocity", "acceleration", "jerk")):
            lo, hi = np.empty(3), np.empty(3)
            for j in range(3):
                f = P.polyder(self.coefficients[:, j], n) if n else self.coefficients[:, j]
                u = np.concatenate([[0.0, 1.0], _roots_in_unit(P.polyder(f))])
                v = P.polyval(u, f) / T**n
                lo[j], hi[j] = v.min(), v.max()
            out[name] = (lo, hi)
        return out


def _roots_in_unit(c: ArrayLike) -> _F64:
    """Real roots in (0, 1) of the polynomial sum c_k u^k (none for a constant)."""
    c = np.trim_zeros(np.asarray(c, dtype=np.float64), "b")
    if c.size < 2:
        return np.zeros(0)
    r = P.polyroots(c)
    r = r.real[np.abs(r.imag) < 1e-9]
    return r[(r > 0.0) & (r < 1.0)]


def _quintic(p0: _F64, p1: _F64, v1: _F64, a1: _F64, T: float) -> _F64:
    """Coefficients (6, 3) on u = tau / T of the quintic from (p0, 0, 0) to (p1, v1, a1).

    The quintic Hermite basis of ``SampledTrajectory.evaluate`` with the
    start at rest (v0 = a0 = 0); v1, a1 are scaled to u (v1 T, a1 T²).
    """
    dp, v, a = p1 - p0, v1 * T, a1 * T * T
    return np.array([
        p0, np.zeros(3), np.zeros(3),
        10 * dp - 4 * v + 0.5 * a,
        -15 * dp + 7 * v - a,
        6 * dp - 3 * v + 0.5 * a,
    ])  # fmt: skip


def grid_ns(n: int, rate_hz: float) -> NDArray[np.int64]:
    """Times of rows 0..n-1 at ``rate_hz`` [ns], rounded to whole nanoseconds."""
    return np.rint(np.arange(n) * (1e9 / rate_hz)).astype(np.int64)


def plan_move_to_start(
    home: _F64, first: Triple, configured_s: float, limits: JointLimits, rate_hz: float
) -> MoveToStart:
    """The shortest segment from ``home`` to ``first`` within ``limits``, at least ``configured_s``.

    Parameters
    ----------
    home : ndarray, shape (3,)
        Home in the source's convention [rad].
    first : tuple of 3 ndarray, shape (3,)
        (q [rad], q' [rad/s], q'' [rad/s²]) of the source's first row.
    configured_s : float
        ``robot.move_to_start_s`` [s], > 0.
    limits : JointLimits
        In the source's convention.
    rate_hz : float
        Controller rate [Hz]: the duration is a whole number of periods.

    Raises
    ------
    TrajectoryError
        No duration up to 50 x the first guess keeps the segment within the
        limits (the first row itself beyond them).

    Notes
    -----
    The first guess is the largest of 15/8 |D|/v, sqrt(10/sqrt(3) |D|/a),
    cbrt(60 |D|/j) over the joints (rest to rest, D = first angle - home), or
    the configured duration if longer (module docstring).
    """
    q0, qd0, qdd0 = (np.asarray(a, dtype=np.float64).reshape(3) for a in first)
    d = np.abs(q0 - home)
    guess = max(
        configured_s,
        float(np.max(15 / 8 * d / limits.velocity_max_rad_s)),
        float(np.max(np.sqrt(10 / math.sqrt(3) * d / limits.acceleration_max_rad_s2))),
        float(np.max(np.cbrt(60 * d / limits.jerk_max_rad_s3))),
    )
    n = max(1, math.ceil(guess * rate_hz - 1e-6))
    for _ in range(_MAX_STEPS):
        T = float(grid_ns(n + 1, rate_hz)[-1]) / 1e9
        seg = MoveToStart(T, configured_s, _quintic(home, q0, qd0, qdd0, T), home)
        worst = _beyond(seg, limits)
        if worst is None:
            return seg
        n = max(n + 1, math.ceil(n * _GROW))
    raise TrajectoryError(
        f"no move-to-start duration up to {T:.6g} s keeps the segment within the limits "
        f"({worst}); the source's first row is too far from home or not at rest"
    )


def _beyond(seg: MoveToStart, limits: JointLimits) -> str | None:
    """The first limit the segment breaks (a phrase), or None."""
    ext = seg.extrema()
    lo, hi = ext["angle"]
    for j in range(3):
        if lo[j] < limits.angle_min_rad[j] or hi[j] > limits.angle_max_rad[j]:
            return f"{JOINTS[j]} angle {np.rad2deg(lo[j]):.6g}..{np.rad2deg(hi[j]):.6g} deg"
    for name, bound, unit in (
        ("velocity", limits.velocity_max_rad_s, "deg/s"),
        ("acceleration", limits.acceleration_max_rad_s2, "deg/s^2"),
        ("jerk", limits.jerk_max_rad_s3, "deg/s^3"),
    ):
        lo, hi = ext[name]
        peak = np.maximum(-lo, hi)
        over = np.flatnonzero(peak > bound)
        if over.size:
            j = int(over[0])
            return (
                f"{JOINTS[j]} {name} {np.rad2deg(peak[j]):.6g} {unit} beyond "
                f"+-{np.rad2deg(bound[j]):.6g} {unit}"
            )
    return None
