"""Checks a robot joint trajectory must pass before it is written or sent.

:func:`check_trajectory` lists every problem of a sampled joint trajectory, one
line each naming the row, the joint, the value and the limit: time steps at
the controller rate, finite values, the joint limits of :class:`JointLimits`
(angle, velocity, acceleration, jerk), the first and last rows at rest, angle
and velocity continuous, and the three columns consistent with each other.
:func:`round_as_written` gives the values as the CSV holds them (``%.9g``),
which is what the checks see before a file is written.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ConfigError

_F64 = NDArray[np.float64]

JOINTS: tuple[str, ...] = ("shoulder", "elbow", "wrist")
_LIMIT_KEYS = (
    "angle_min_deg",
    "angle_max_deg",
    "velocity_max_deg_s",
    "acceleration_max_deg_s2",
    "jerk_max_deg_s3",
)
#: Relative tolerance on the sample interval (heuristic: timing well below any
#: controller's jitter, above %.9g round-off of the time column).
RATE_RTOL = 1e-4
#: Slack of the continuity checks for %.9g round-off [rad, rad/s] (heuristic).
_ABS_SLACK = 1e-7
#: Relative round-off of a ``%.9g`` value: half a unit of the 9th significant digit.
ROUND_REL = 5e-9
#: The first and last rows are "at rest" when every |velocity| is below this
#: [deg/s] and every |acceleration| below REST_ACCELERATION_DEG_S2 [deg/s²]
#: (the arm holds the last row's angles with velocity and acceleration
#: 0, so what the last row leaves is a velocity step of at most 0.5 deg/s and
#: an acceleration step of 100 deg/s², below any jerk limit x 1 ms).
REST_VELOCITY_DEG_S = 0.5
REST_ACCELERATION_DEG_S2 = 100.0
#: Largest disagreement between the central difference of the angle column and
#: the velocity column [deg/s] (see :func:`consistency_tolerances`).
ANGLE_RATE_TOL_DEG_S = 1.0
#: Largest disagreement between the velocity change since row 1 and the
#: trapezoid integral of the acceleration column [deg/s], and the same for the
#: angle and the velocity column [deg] (heuristics; see :func:`_check_integrals`).
INTEGRAL_RATE_TOL_DEG_S = 1.0
INTEGRAL_ANGLE_TOL_DEG = 0.01


@dataclass(frozen=True)
class JointLimits:
    """Per-joint limits (shoulder, elbow, wrist) a robot trajectory must respect.

    Attributes
    ----------
    angle_min_rad, angle_max_rad : ndarray, shape (3,)
        Angle range [rad].
    velocity_max_rad_s : ndarray, shape (3,)
        Largest |velocity| [rad/s].
    acceleration_max_rad_s2 : ndarray, shape (3,)
        Largest |acceleration| [rad/s²].
    jerk_max_rad_s3 : ndarray, shape (3,)
        Largest |jerk| [rad/s³]: the acceleration may change by at most
        jerk_max h from one row to the next (h the sample interval).
    controller_rate_hz : float
        Sample rate of the trajectory [Hz].
    """

    angle_min_rad: _F64
    angle_max_rad: _F64
    velocity_max_rad_s: _F64
    acceleration_max_rad_s2: _F64
    jerk_max_rad_s3: _F64
    controller_rate_hz: float = 1000.0

    @classmethod
    def from_config(cls, section: Mapping[str, Any], key: str = "limits") -> JointLimits:
        """Build from the ``limits`` config section (degrees there, radians here).

        Raises ConfigError naming the dotted key for a missing, non-numeric or
        inconsistent value (min >= max, a non-positive maximum or rate).
        """
        vals: dict[str, list[float]] = {k: [] for k in _LIMIT_KEYS}
        for joint in JOINTS:
            entry = section.get(joint)
            if not isinstance(entry, Mapping):
                raise ConfigError(f"{key}.{joint} must be a mapping of {', '.join(_LIMIT_KEYS)}")
            for k in _LIMIT_KEYS:
                v = entry.get(k)
                if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                    raise ConfigError(f"{key}.{joint}.{k} must be a finite number, got {v!r}")
                if k != "angle_min_deg" and k != "angle_max_deg" and v <= 0:
                    raise ConfigError(f"{key}.{joint}.{k} must be > 0, got {v!r}")
                vals[k].append(float(v))
            if entry["angle_min_deg"] >= entry["angle_max_deg"]:
                raise ConfigError(
                    f"{key}.{joint}: angle_min_deg {entry['angle_min_deg']!r} must be below "
                    f"angle_max_deg {entry['angle_max_deg']!r}"
                )
        rate = section.get("controller_rate_hz")
        if isinstance(rate, bool) or not isinstance(rate, int | float) or not rate > 0:
            raise ConfigError(f"{key}.controller_rate_hz must be a number > 0, got {rate!r}")
        d = {k: np.deg2rad(np.array(v)) for k, v in vals.items()}
        return cls(
            d["angle_min_deg"], d["angle_max_deg"], d["velocity_max_deg_s"],
            d["acceleration_max_deg_s2"], d["jerk_max_deg_s3"], float(rate),
        )  # fmt: skip

    def to_dict(self) -> dict[str, Any]:
        """The limits in the config's layout and units (degrees)."""
        out: dict[str, Any] = {"controller_rate_hz": self.controller_rate_hz}
        for j, joint in enumerate(JOINTS):
            out[joint] = {
                "angle_min_deg": float(np.rad2deg(self.angle_min_rad[j])),
                "angle_max_deg": float(np.rad2deg(self.angle_max_rad[j])),
                "velocity_max_deg_s": float(np.rad2deg(self.velocity_max_rad_s[j])),
                "acceleration_max_deg_s2": float(np.rad2deg(self.acceleration_max_rad_s2[j])),
                "jerk_max_deg_s3": float(np.rad2deg(self.jerk_max_rad_s3[j])),
            }
        return out


def _row(t: _F64, k: int) -> str:
    return f"row {k + 1} (t = {t[k]:.6g} s)"


def _more(n: int, what: str = "rows") -> str:
    return f" (and {n - 1} more {what})" if n > 1 else ""


def _check_finite(t: _F64, arrs: Mapping[str, _F64]) -> list[str]:
    """Every time, angle, velocity and acceleration is finite."""
    if not np.all(np.isfinite(t)):
        k = int(np.flatnonzero(~np.isfinite(t))[0])
        return [f"row {k + 1}: time is {float(t[k])!r}"]
    out: list[str] = []
    for name, a in arrs.items():
        for j, joint in enumerate(JOINTS):
            bad = np.flatnonzero(~np.isfinite(a[:, j]))
            if bad.size:
                out.append(f"{_row(t, int(bad[0]))}: {joint} {name} is {float(a[bad[0], j])!r}")
    return out


def _check_time(t: _F64, rate_hz: float | None) -> tuple[list[str], bool]:
    """Time strictly increasing (fatal if not) and, given a rate, at 1/rate_hz within RATE_RTOL."""
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        k = int(bad[0]) + 1
        return [f"{_row(t, k)}: time does not increase (previous row t = {t[k - 1]:.6g} s)"], True
    if rate_hz is None:
        return [], False
    h0 = 1.0 / rate_hz
    bad = np.flatnonzero(np.abs(dt - h0) > RATE_RTOL * h0)
    if not bad.size:
        return [], False
    k = int(bad[0]) + 1
    return [
        f"{_row(t, k)}: time step {dt[k - 1]:.6g} s, expected {h0:.6g} s ({rate_hz:g} Hz)"
        + _more(bad.size, "steps")
    ], False


def _check_limits(t: _F64, q: _F64, qd: _F64, qdd: _F64, limits: JointLimits) -> list[str]:
    """Angle range, |velocity|, |acceleration| and |jerk| (first difference / h) per joint."""
    jerk = np.diff(qdd, axis=0) / np.diff(t)[:, None]
    # %.9g round-off of two accelerations (ROUND_REL each) must not trip the jerk limit.
    slack = ROUND_REL * (np.abs(qdd[1:]) + np.abs(qdd[:-1])) / np.diff(t)[:, None]
    checks = (
        ("angle", q, q, limits.angle_min_rad, limits.angle_max_rad, "deg", 0),
        ("velocity", qd, np.abs(qd), None, limits.velocity_max_rad_s, "deg/s", 0),
        ("acceleration", qdd, np.abs(qdd), None, limits.acceleration_max_rad_s2, "deg/s^2", 0),
        ("jerk", jerk, np.abs(jerk) - slack, None, limits.jerk_max_rad_s3, "deg/s^3", 1),
    )
    out: list[str] = []
    for name, raw, a, lo, hi, unit, shift in checks:
        for j, joint in enumerate(JOINTS):
            for side, mask in (("below", None if lo is None else a[:, j] < lo[j]),
                               ("above", a[:, j] > hi[j] * (1 + 1e-12))):  # fmt: skip
                if mask is None or not mask.any():
                    continue
                rows = np.flatnonzero(mask)
                k = int(rows[0])
                bound = (lo if side == "below" else hi)[j]  # type: ignore[index]
                # Velocity, acceleration and jerk limits bound the magnitude: say +-.
                pm = "" if name == "angle" else "+-"
                where = f"{side} the limit" if name == "angle" else "beyond the limit"
                what = f"{joint} {name}" + (" (acceleration step / h)" if name == "jerk" else "")
                out.append(
                    f"{_row(t, k + shift)}: {what} {np.rad2deg(raw[k, j]):.6g} {unit} is {where} "
                    f"{pm}{np.rad2deg(bound):.6g} {unit}{_more(rows.size)}"
                )
    return out


def _check_rest(
    t: _F64, qd: _F64, qdd: _F64, start: tuple[_F64, _F64, _F64] | None, q0: _F64
) -> list[str]:
    """The last row at rest (the arm holds after it); the first at rest or equal to ``start``."""
    v_rest, a_rest = np.deg2rad(REST_VELOCITY_DEG_S), np.deg2rad(REST_ACCELERATION_DEG_S2)
    out: list[str] = []
    ends = [(t.size - 1, "last", "the arm holds its angles after it")]
    if start is None:
        ends.insert(0, (0, "first", "the arm starts from rest"))
    for k, which, why in ends:
        for name, a, lim, unit in (("velocity", qd, v_rest, "deg/s"),
                                   ("acceleration", qdd, a_rest, "deg/s^2")):  # fmt: skip
            for j, joint in enumerate(JOINTS):
                if abs(a[k, j]) >= lim:
                    out.append(
                        f"{_row(t, k)}: {joint} {name} {np.rad2deg(a[k, j]):.6g} {unit} at the "
                        f"{which} row, not at rest (|{name}| < {np.rad2deg(lim):.6g} {unit}: "
                        f"{why})"
                    )
    if start is not None:
        for name, got, want in zip(("angle", "velocity", "acceleration"), (q0, qd[0], qdd[0]),
                                   start, strict=True):  # fmt: skip
            want = np.asarray(want, dtype=float)
            tol = 2 * ROUND_REL * (1 + np.abs(want))
            for j, joint in enumerate(JOINTS):
                if abs(got[j] - want[j]) > tol[j]:
                    out.append(
                        f"{_row(t, 0)}: {joint} {name} {got[j]:.9g} differs from the state the "
                        f"robot starts in ({want[j]:.9g}, SI units)"
                    )
    return out


def _check_continuity(t: _F64, q: _F64, qd: _F64, a_max: _F64) -> list[str]:
    """No velocity step above a_max h, no angle step its velocity does not explain.

    A C^1 trajectory with |q''| <= a has |qd_{k+1} - qd_k| <= a h, and the
    trapezoid rule on qd misses the angle step by at most a h^2 / 4.
    """
    dt = np.diff(t)
    tol_v = a_max[None, :] * dt[:, None] * (1 + 1e-6) + _ABS_SLACK * (1 + np.abs(qd[1:]))
    dq_err = np.abs(np.diff(q, axis=0) - dt[:, None] * (qd[1:] + qd[:-1]) / 2)
    tol_q = a_max[None, :] * dt[:, None] ** 2 / 4 * (1 + 1e-6) + _ABS_SLACK * (1 + np.abs(q[1:]))
    out: list[str] = []
    for j, joint in enumerate(JOINTS):
        jump_v = np.flatnonzero(np.abs(np.diff(qd[:, j])) > tol_v[:, j])
        if jump_v.size:
            k = int(jump_v[0]) + 1
            out.append(
                f"{_row(t, k)}: {joint} velocity jumps by "
                f"{np.rad2deg(qd[k, j] - qd[k - 1, j]):.6g} deg/s in one step "
                f"(the acceleration bound allows {np.rad2deg(a_max[j] * dt[k - 1]):.6g})"
                f"{_more(jump_v.size)}"
            )
        jump_q = np.flatnonzero(dq_err[:, j] > tol_q[:, j])
        if jump_q.size:
            k = int(jump_q[0]) + 1
            out.append(
                f"{_row(t, k)}: {joint} angle jumps by {np.rad2deg(q[k, j] - q[k - 1, j]):.6g} deg "
                f"({np.rad2deg(dq_err[k - 1, j]):.3g} deg more than its velocity explains)"
                f"{_more(jump_q.size)}"
            )
    return out


def consistency_tolerances(
    t: _F64, q: _F64, qd: _F64, qdd: _F64, j_max: _F64
) -> tuple[_F64, _F64, _F64, _F64]:
    """Central differences of q and qd at the interior rows, and how far they may miss qd, qdd.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Times [s], strictly increasing, N >= 3.
    q, qd, qdd : ndarray, shape (N, 3)
        [rad], [rad/s], [rad/s²].
    j_max : ndarray, shape (3,)
        Jerk bound per joint [rad/s³].

    Returns
    -------
    dq, tol_q : ndarray, shape (N - 2, 3)
        (q_{k+1} - q_{k-1}) / (t_{k+1} - t_{k-1}) [rad/s] and its tolerance
        against qd_k [rad/s].
    dqd, tol_qd : ndarray, shape (N - 2, 3)
        The same for qd against qdd_k [rad/s²].

    Notes
    -----
    With h = t_{k+1} - t_k (both sides alike at a fixed rate):

    * angle: the central difference of q is the mean of qd over
      [t_{k-1}, t_{k+1}]; with |q'''| <= J it misses qd_k by at most J h² / 6
      (0.17 deg/s at J = 1e6 deg/s³, h = 1 ms). The tolerance is the
      fixed 1 deg/s (ANGLE_RATE_TOL_DEG_S) plus round-off.
    * velocity: the central difference of qd is the mean of qdd over
      [t_{k-1}, t_{k+1}] (qd is qdd's integral), and |qdd(t) - qdd_k| <=
      J |t - t_k|, so it misses qdd_k by at most J h / 2 (J = j_max: a file
      breaking the jerk limit is refused by that check). At J = 1e6 deg/s³
      and h = 1 ms that is 500 deg/s², 1 % of the wrist's acceleration limit.
    * round-off: every %.9g value is within ROUND_REL |x| of the true one, so
      the difference quotient is off by at most ROUND_REL (|x_{k+1}| +
      |x_{k-1}|) / (2h) from the values, ROUND_REL |quotient| (|t_{k+1}| +
      |t_{k-1}|) / (2h) from the times, and the column by ROUND_REL |x'_k|.
    """
    span = (t[2:] - t[:-2])[:, None]
    h = np.maximum(np.diff(t)[1:], np.diff(t)[:-1])[:, None]
    t_rel = ROUND_REL * (np.abs(t[2:]) + np.abs(t[:-2]))[:, None] / span

    def quotient(x: _F64, xd: _F64) -> tuple[_F64, _F64]:
        d = (x[2:] - x[:-2]) / span
        rnd = ROUND_REL * (np.abs(x[2:]) + np.abs(x[:-2])) / span + np.abs(d) * t_rel
        return d, rnd + ROUND_REL * np.abs(xd[1:-1])

    dq, rnd_q = quotient(q, qd)
    dqd, rnd_qd = quotient(qd, qdd)
    tol_q = np.deg2rad(ANGLE_RATE_TOL_DEG_S) + rnd_q
    tol_qd = j_max[None, :] * h / 2 * (1 + 1e-6) + rnd_qd
    return dq, tol_q, dqd, tol_qd


def _check_consistency(t: _F64, q: _F64, qd: _F64, qdd: _F64, j_max: _F64) -> list[str]:
    """The angle, velocity and acceleration columns agree (:func:`consistency_tolerances`)."""
    if t.size < 3:
        return []
    dq, tol_q, dqd, tol_qd = consistency_tolerances(t, q, qd, qdd, j_max)
    out: list[str] = []
    for col, der, tol, name, of, unit in ((qd, dq, tol_q, "velocity", "angle", "deg/s"),
                                          (qdd, dqd, tol_qd, "acceleration", "velocity",
                                           "deg/s^2")):  # fmt: skip
        err = np.abs(der - col[1:-1])
        for j, joint in enumerate(JOINTS):
            bad = np.flatnonzero(err[:, j] > tol[:, j])
            if bad.size:
                i = int(bad[0])
                out.append(
                    f"{_row(t, i + 1)}: {joint} {name} {np.rad2deg(col[i + 1, j]):.6g} {unit} "
                    f"disagrees with the central difference of the {of} column, "
                    f"{np.rad2deg(der[i, j]):.6g} {unit} (tolerance {np.rad2deg(tol[i, j]):.3g} "
                    f"{unit}){_more(bad.size)}"
                )
    return out


def _check_integrals(t: _F64, q: _F64, qd: _F64, qdd: _F64) -> list[str]:
    """Each column, integrated from row 1 (trapezoid), follows the one it is the rate of.

    This catches what a central difference cannot see row by row: an
    acceleration (velocity) column off by less than the pointwise tolerance,
    but for many rows. Tolerances (heuristic, Euler-Maclaurin): the trapezoid
    sum of a C² acceleration misses the velocity change by
    (h²/12) (jerk(t_k) - jerk(t_1)) + O(h⁴), at most J h²/6 = 0.17 deg/s at
    J = 1e6 deg/s³ and h = 1 ms, and each acceleration kink (a jerk step) adds
    at most |jerk step| h²/8; INTEGRAL_RATE_TOL_DEG_S = 1 deg/s leaves room for
    a few kinks (measured: at most 0.16 deg/s on the package's shaped files,
    0.33 deg/s on the fixed_end reading's at J = 4.4e6 deg/s³). For the angle,
    (h²/12) |qdd(t_k) - qdd(t_1)| <= a h²/6 = 0.006 deg at a = 36,000 deg/s²:
    INTEGRAL_ANGLE_TOL_DEG = 0.01 deg (measured at most 3e-4 deg). %.9g
    round-off adds ROUND_REL |x| per value (a few 1e-8 here, far below).
    """
    h = np.diff(t)[:, None]
    out: list[str] = []
    for x, xd, name, of, tol, unit in (
        (qd, qdd, "velocity", "acceleration", np.deg2rad(INTEGRAL_RATE_TOL_DEG_S), "deg/s"),
        (q, qd, "angle", "velocity", np.deg2rad(INTEGRAL_ANGLE_TOL_DEG), "deg"),
    ):
        change = x[1:] - x[0]
        integral = np.cumsum(h * (xd[1:] + xd[:-1]) / 2, axis=0)
        err = np.abs(change - integral)
        lim = tol + ROUND_REL * (np.abs(x[1:]) + np.abs(x[0]))
        for j, joint in enumerate(JOINTS):
            bad = np.flatnonzero(err[:, j] > lim[:, j])
            if bad.size:
                k = int(bad[0])
                out.append(
                    f"{_row(t, k + 1)}: {joint} {name} changed by {np.rad2deg(change[k, j]):.6g} "
                    f"{unit} since row 1, the {of} column integrates to "
                    f"{np.rad2deg(integral[k, j]):.6g} {unit} (tolerance {np.rad2deg(tol):.3g} "
                    f"{unit})"
                )
    return out


def check_trajectory(
    t: ArrayLike,
    q: ArrayLike,
    qd: ArrayLike,
    qdd: ArrayLike,
    limits: JointLimits | None = None,
    rate_hz: float | None = None,
    *,
    start: tuple[ArrayLike, ArrayLike, ArrayLike] | None = None,
    max_problems: int = 20,
) -> list[str]:
    """List what is wrong with a joint trajectory (empty if it may be sent to the robot).

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times [s].
    q, qd, qdd : array_like, shape (N, 3)
        Angles [rad], velocities [rad/s], accelerations [rad/s²]; columns
        shoulder, elbow, wrist.
    limits : JointLimits, optional
        Joint limits; without them the limit checks are skipped and the
        continuity and consistency checks use each joint's own max |qdd| and
        max |acceleration step| / h as bounds (heuristic: they then only catch
        steps in angle and velocity and gross disagreements).
    rate_hz : float, optional
        Expected sample rate [Hz]: the step must be 1/rate_hz within RATE_RTOL.
    start : tuple of 3 array_like, shape (3,) each, optional
        The state (q [rad], qd [rad/s], qdd [rad/s²]) the robot is known to be
        in before the first row (e.g. the first row of the commanded base
        trajectory): the first row must equal it to %.9g round-off. Default:
        the first row must be at rest, like the last.
    max_problems : int
        Stop after this many problems.

    Returns
    -------
    list of str
        One line per problem, naming the (1-based data) row, time, joint, the
        value and the limit.

    Notes
    -----
    The checks, each a small function here:

    * finite values; time strictly increasing at the stated rate;
    * limits: angle range, |velocity|, |acceleration|, and the jerk: the
      acceleration may change by at most jerk_max h between rows (h the step);
    * at rest: the last row has |qd| < REST_VELOCITY_DEG_S (0.5 deg/s) and
      |qdd| < REST_ACCELERATION_DEG_S2 (100 deg/s²) for every joint, because
      the arm holds the last angles afterwards (a moving last row is a
      velocity step); the first row likewise, or equal to ``start``;
    * continuity: no velocity step above a_max h and no angle step the
      velocity does not explain (trapezoid, a_max h² / 4);
    * consistency: central differences of the angle match the velocity within
      1 deg/s, and of the velocity match the acceleration within
      jerk_max h / 2 plus %.9g round-off (derived in
      :func:`consistency_tolerances`); and, integrated from the first row by
      the trapezoid rule, the acceleration column follows the velocity within
      1 deg/s and the velocity column the angle within 0.01 deg (heuristic
      tolerances, :func:`_check_integrals`), which catches a column off by
      less than the row-by-row tolerance for many rows.
    """
    tt = np.asarray(t, dtype=float)
    arrs = {n: np.asarray(a, dtype=float) for n, a in (("angle", q), ("velocity", qd),
                                                      ("acceleration", qdd))}  # fmt: skip
    if tt.ndim != 1 or tt.size < 2:
        return [f"time must be a 1-D array of at least 2 samples, got shape {tt.shape}"]
    for name, a in arrs.items():
        if a.shape != (tt.size, 3):
            return [f"{name} must have shape ({tt.size}, 3), got {a.shape}"]
    st: tuple[_F64, _F64, _F64] | None = None
    if start is not None:
        st = tuple(np.asarray(s, dtype=float).reshape(3) for s in start)  # type: ignore[assignment]
    out = _check_finite(tt, arrs)
    if out:
        return out[:max_problems]
    out, fatal = _check_time(tt, rate_hz)
    if fatal:
        return out
    q_, qd_, qdd_ = arrs["angle"], arrs["velocity"], arrs["acceleration"]
    if limits is not None:
        out += _check_limits(tt, q_, qd_, qdd_, limits)
        a_max, j_max = limits.acceleration_max_rad_s2, limits.jerk_max_rad_s3
    else:
        a_max = np.abs(qdd_).max(axis=0)
        j_max = (np.abs(np.diff(qdd_, axis=0)) / np.diff(tt)[:, None]).max(axis=0)
    out += _check_rest(tt, qd_, qdd_, st, q_[0])
    out += _check_continuity(tt, q_, qd_, a_max)
    out += _check_consistency(tt, q_, qd_, qdd_, j_max)
    out += _check_integrals(tt, q_, qd_, qdd_)
    return out[:max_problems]


def round_as_written(a: ArrayLike) -> _F64:
    """The values a trajectory CSV holds for ``a``: each rounded to ``%.9g`` (same shape)."""
    arr = np.asarray(a, dtype=float)
    return np.array([float(f"{x:.9g}") for x in arr.ravel()], dtype=float).reshape(arr.shape)
