"""A trajectory as the robot controller takes it: its convention, zeros, signs, rate and start.

The package's trajectory files (``_trajectory``) hold the arm's angles in the
configured convention (``link`` or ``joint``, :data:`CONVENTION_MEANS`) at
``limits.controller_rate_hz``. A controller may count its joints in the other
convention, from its own zero and in its own direction, run at another period,
and start from its home pose. :func:`export_robot_trajectory` makes that
trajectory from a source file, checked; :func:`check_robot_trajectory` checks a
file of it read back (``_robot_formats`` writes and reads the CSV and ROS 2
YAML forms). :class:`RobotSettings` is the ``robot`` config section.

The map
-------
With ``a`` the angles in the source's convention, ``M`` the 3 x 3 map to the
controller's convention (the identity; ``L``, lower-triangular ones, joint to
link: phi_i = theta_1 + ... + theta_i; ``D = L^-1``, link to joint: theta_i =
phi_i - phi_(i-1)), ``S = diag(signs)`` and ``o`` the zero offsets::

    c = S (M a - o),     c' = S M a',     c'' = S M a''
    a = M^-1 (S c + o)                       (S^-1 = S: signs are +-1)

``o_i`` is the angle (controller's convention, before the sign) at which the
controller reads 0; sign -1: the controller counts clockwise. Units: rad,
rad/s, rad/s² (the config gives degrees; ROS 2's revolute joints take
radians, and so does the CSV, so one number means the same in both).

Limits
------
The ``limits`` section is in the source's convention (``arm.angle_reading``).
:func:`controller_limits` maps it: offsets and signs exactly; a change of
convention by the tight bounding box of the image of the limit box
(row i of ``M``: ``|sum_j M_ij x_j| <= sum_j |M_ij| x_max_j``, the angle range
from ``min``/``max`` of ``M_ij lo_j``, ``M_ij hi_j``). The box is necessary,
not sufficient, after a change of convention, so every check also maps the
trajectory back and checks it against the limits as configured.

Resampling
----------
Times are integer nanoseconds (ROS 2's ``builtin_interfaces/Duration``),
``t_k = round(k 1e9 / rate_hz)`` ns, so both formats hold the same instants.
The source is evaluated at them by its own quintic Hermite interpolant
(``source.evaluate``: :class:`flycast_analysis.sim.SampledTrajectory`, the
angle, rate and acceleration of one C² piecewise quintic, so the three
columns stay consistent at any rate; at the source's own rate the samples are
its rows). The last row is one period after the source's end: the hold (the
last angles, velocity and acceleration exactly 0), which is what the arm does
after a file ends and what ROS 2's ``joint_trajectory_controller`` asks of a
last point (|velocity| below float epsilon unless
``allow_nonzero_velocity_at_trajectory_end``).

The move-to-start segment before the source is planned in ``_move_to_start``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import is_number, require_choice, require_keys
from ..errors import ConfigError, TrajectoryError
from ._move_to_start import MoveToStart, grid_ns, plan_move_to_start
from ._trajectory import (
    ANGLE_CONVENTIONS,
    CONVENTION_MEANS,
    MAX_TRAJECTORY_ROWS,
    AngleConvention,
)
from ._trajectory_checks import JOINTS, JointLimits, check_trajectory

_F64 = NDArray[np.float64]
Triple = tuple[_F64, _F64, _F64]

_ROBOT_KEYS = (
    "joint_names",
    "convention",
    "zero_offsets_deg",
    "signs",
    "rate_hz",
    "home_deg",
    "move_to_start_s",
)
#: A joint name: what a URDF / ROS 2 joint is usually called, and safe unquoted in a
#: CSV header and (quoted) in YAML.
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_./-]{0,63}")
#: Largest |zero offset| and |home angle| [deg]: beyond a turn it is a typo.
_MAX_ANGLE_DEG = 360.0
#: A file read back must invert to the source within this [rad, rad/s, rad/s²]
#: (the map's round-off is ~1e-15; the files hold every float exactly).
ROUND_TRIP_TOL = 1e-9


@dataclass(frozen=True)
class RobotSettings:
    """The ``robot`` config section: how the controller counts its joints and samples time.

    Attributes
    ----------
    joint_names : tuple of 3 str
        The controller's names of the shoulder, elbow and wrist joints.
    convention : {"joint", "link"}
        The controller's angles: relative joint angles or absolute link angles.
    zero_offsets_rad : ndarray, shape (3,)
        Angle (in ``convention``) at which the controller reads 0 [rad].
    signs : ndarray, shape (3,)
        +1 (counter-clockwise positive, as the package) or -1 per joint.
    rate_hz : float or None
        Controller sample rate [Hz]; None: ``limits.controller_rate_hz``.
    home_rad : ndarray, shape (3,)
        The controller's angles at its home pose [rad], the start of the
        move-to-start segment.
    move_to_start_s : float
        Shortest duration of the move-to-start segment [s]; 0: none.
    """

    joint_names: tuple[str, str, str] = ("shoulder", "elbow", "wrist")
    convention: AngleConvention = "joint"
    zero_offsets_rad: _F64 = field(default_factory=lambda: np.zeros(3))
    signs: _F64 = field(default_factory=lambda: np.ones(3))
    rate_hz: float | None = None
    home_rad: _F64 = field(default_factory=lambda: np.zeros(3))
    move_to_start_s: float = 0.0

    def __post_init__(self) -> None:
        for name in ("zero_offsets_rad", "signs", "home_rad"):
            a = np.array(getattr(self, name), dtype=np.float64).reshape(3)
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        if not np.all(np.abs(self.signs) == 1.0):
            raise ConfigError(f"RobotSettings.signs must be +-1, got {self.signs.tolist()!r}")

    @classmethod
    def from_config(cls, section: Mapping[str, Any], key: str = "robot") -> RobotSettings:
        """Build and validate from the ``robot`` config section (degrees there, radians here).

        Raises
        ------
        ConfigError
            A key is unknown or missing, or a value is out of range; the
            message names ``robot.<key>`` (with the index of a list entry) and
            the value.
        """
        if not isinstance(section, Mapping):
            raise ConfigError(f"{key} must be a mapping, got {section!r:.60}")
        require_keys(section, _ROBOT_KEYS, key)
        names = section["joint_names"]
        if not (
            isinstance(names, list | tuple)
            and len(names) == 3
            and all(isinstance(n, str) and _NAME.fullmatch(n) for n in names)
            and len(set(names)) == 3
        ):
            raise ConfigError(
                f"{key}.joint_names must be 3 distinct joint names (a letter or _, then letters, "
                f"digits, _ . / -, at most 64 characters), got {names!r:.120}"
            )
        conv = require_choice(section["convention"], f"{key}.convention", ANGLE_CONVENTIONS)
        offsets = _angles(section["zero_offsets_deg"], f"{key}.zero_offsets_deg")
        home = _angles(section["home_deg"], f"{key}.home_deg")
        signs = section["signs"]
        if not (isinstance(signs, list | tuple) and len(signs) == 3):
            raise ConfigError(f"{key}.signs must be a list of 3 signs (1 or -1), got {signs!r:.60}")
        for i, s in enumerate(signs):
            if isinstance(s, bool) or s not in (1, -1):
                raise ConfigError(f"{key}.signs[{i}] must be 1 or -1, got {s!r:.60}")
        rate = section["rate_hz"]
        if rate is not None and not (is_number(rate) and math.isfinite(rate) and rate > 0):
            raise ConfigError(
                f"{key}.rate_hz must be a number > 0 [Hz] or null (limits.controller_rate_hz), "
                f"got {rate!r:.60}"
            )
        move = section["move_to_start_s"]
        if not (is_number(move) and math.isfinite(move) and move >= 0):
            raise ConfigError(
                f"{key}.move_to_start_s must be a number >= 0 [s] (0: none), got {move!r:.60}"
            )
        return cls(
            joint_names=(names[0], names[1], names[2]),
            convention=conv,  # type: ignore[arg-type]
            zero_offsets_rad=np.deg2rad(offsets),
            signs=np.array(signs, dtype=np.float64),
            rate_hz=None if rate is None else float(rate),
            home_rad=np.deg2rad(home),
            move_to_start_s=float(move),
        )

    def rate_for(self, limits: JointLimits) -> float:
        """The controller sample rate [Hz]: ``rate_hz``, else the limits' rate."""
        return float(self.rate_hz) if self.rate_hz is not None else limits.controller_rate_hz

    def to_dict(self) -> dict[str, Any]:
        """The settings in the config's layout and units (degrees)."""
        return {
            "joint_names": list(self.joint_names),
            "convention": self.convention,
            "zero_offsets_deg": [float(x) for x in np.rad2deg(self.zero_offsets_rad)],
            "signs": [int(s) for s in self.signs],
            "rate_hz": self.rate_hz,
            "home_deg": [float(x) for x in np.rad2deg(self.home_rad)],
            "move_to_start_s": self.move_to_start_s,
        }


def _angles(value: Any, key: str) -> _F64:
    """Three finite angles within +-_MAX_ANGLE_DEG [deg], or ConfigError naming key[i]."""
    if not (isinstance(value, list | tuple) and len(value) == 3):
        raise ConfigError(f"{key} must be a list of 3 angles [deg], got {value!r:.60}")
    for i, v in enumerate(value):
        if not (is_number(v) and math.isfinite(v) and abs(v) <= _MAX_ANGLE_DEG):
            raise ConfigError(
                f"{key}[{i}] must be a number within +-{_MAX_ANGLE_DEG:g} [deg], got {v!r:.60}"
            )
    return np.array(value, dtype=np.float64)


# ------------------------------------------------------------------ the map
def convention_matrix(source: AngleConvention, target: AngleConvention) -> _F64:
    """The 3 x 3 matrix taking angles (or rates, accelerations) from ``source`` to ``target``.

    The identity for equal conventions; joint to link: the lower-triangular
    ones (link angle i = sum of joint angles 1..i); link to joint: its
    inverse (joint angle i = link angle i - link angle i-1). The same maps as
    :func:`flycast_analysis.sim.to_link_angles` / ``from_link_angles``.
    """
    for c in (source, target):
        if c not in ANGLE_CONVENTIONS:
            raise TrajectoryError(
                f"angle convention must be one of {', '.join(ANGLE_CONVENTIONS)}, got {c!r}"
            )
    if source == target:
        return np.eye(3)
    if source == "joint":
        return np.tril(np.ones((3, 3)))
    return np.array([[1.0, 0.0, 0.0], [-1.0, 1.0, 0.0], [0.0, -1.0, 1.0]])


def to_controller(
    settings: RobotSettings, source: AngleConvention, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike
) -> Triple:
    """Controller angles [rad], rates [rad/s], accelerations [rad/s²] from the source's.

    ``c = S (M q - o)``, ``c' = S M q'``, ``c'' = S M q''`` (module docstring);
    each array has shape (..., 3).
    """
    m = settings.signs[:, None] * convention_matrix(source, settings.convention)
    off = settings.signs * settings.zero_offsets_rad
    return (
        np.asarray(q, dtype=np.float64) @ m.T - off,
        np.asarray(qd, dtype=np.float64) @ m.T,
        np.asarray(qdd, dtype=np.float64) @ m.T,
    )


def from_controller(
    settings: RobotSettings, source: AngleConvention, c: ArrayLike, cd: ArrayLike, cdd: ArrayLike
) -> Triple:
    """The inverse of :func:`to_controller`: ``q = M^-1 (S c + o)`` and so on."""
    back = convention_matrix(settings.convention, source)
    s = settings.signs
    return (
        (np.asarray(c, dtype=np.float64) * s + settings.zero_offsets_rad) @ back.T,
        (np.asarray(cd, dtype=np.float64) * s) @ back.T,
        (np.asarray(cdd, dtype=np.float64) * s) @ back.T,
    )


def controller_limits(
    limits: JointLimits, settings: RobotSettings, source: AngleConvention
) -> JointLimits:
    """The joint limits (source convention) in the controller's convention, at its rate.

    Offsets and signs map the angle range exactly; a change of convention
    maps each limit to the tight bounding box of the image (module
    docstring), a necessary condition only. The rate is
    :meth:`RobotSettings.rate_for`.
    """
    m = convention_matrix(source, settings.convention)
    lo_terms = np.minimum(m * limits.angle_min_rad, m * limits.angle_max_rad)
    hi_terms = np.maximum(m * limits.angle_min_rad, m * limits.angle_max_rad)
    lo, hi = lo_terms.sum(axis=1), hi_terms.sum(axis=1)
    s, o = settings.signs, settings.zero_offsets_rad
    a, b = s * (lo - o), s * (hi - o)
    mag = np.abs(m)
    return JointLimits(
        angle_min_rad=np.minimum(a, b),
        angle_max_rad=np.maximum(a, b),
        velocity_max_rad_s=mag @ limits.velocity_max_rad_s,
        acceleration_max_rad_s2=mag @ limits.acceleration_max_rad_s2,
        jerk_max_rad_s3=mag @ limits.jerk_max_rad_s3,
        controller_rate_hz=settings.rate_for(limits),
    )


# ------------------------------------------------------------- the results
class KnotTrajectory(Protocol):
    """Knots and their interpolant, as :class:`flycast_analysis.sim.SampledTrajectory` has."""

    @property
    def t(self) -> _F64:
        """Knot times [s], strictly increasing."""
        ...

    def evaluate(self, t: ArrayLike) -> Triple:
        """(q [rad], q' [rad/s], q'' [rad/s²]) at times ``t`` [s], each (len(t), 3)."""
        ...


@dataclass(frozen=True)
class RobotTrajectory:
    """What a robot file holds: controller angles, rates and accelerations at times from start.

    Attributes
    ----------
    time_ns : ndarray of int64, shape (N,)
        Time from the start [ns] (ROS 2 ``time_from_start``).
    positions, velocities, accelerations : ndarray, shape (N, 3)
        [rad], [rad/s], [rad/s²] in the controller's convention, joints in
        the order of ``joint_names``.
    joint_names : tuple of str
        The controller's joint names.
    convention : {"joint", "link"} or None
        The convention the file states (None: it states none).
    """

    time_ns: NDArray[np.int64]
    positions: _F64
    velocities: _F64
    accelerations: _F64
    joint_names: tuple[str, ...]
    convention: AngleConvention | None

    @property
    def t_s(self) -> _F64:
        """Time from the start [s]."""
        return self.time_ns / 1e9


@dataclass(frozen=True)
class RobotExport:
    """A trajectory made for the controller (:func:`export_robot_trajectory`), and its origin.

    Attributes
    ----------
    trajectory : RobotTrajectory
        What the file holds (controller's convention).
    q, qd, qdd : ndarray, shape (N, 3)
        The same rows in the source's convention [rad, rad/s, rad/s²]: what
        the file must map back to (:func:`check_robot_trajectory`).
    source_convention : {"link", "joint"}
        The source file's convention (the limits').
    settings : RobotSettings
    limits : JointLimits
        The limits in the source's convention.
    rate_hz : float
        Controller sample rate [Hz].
    move_to_start : MoveToStart or None
        The segment before the source, if any.
    first_source_row : int
        0-based row at which the source's first row is (the segment's length).
    """

    trajectory: RobotTrajectory
    q: _F64
    qd: _F64
    qdd: _F64
    source_convention: AngleConvention
    settings: RobotSettings
    limits: JointLimits
    rate_hz: float
    move_to_start: MoveToStart | None
    first_source_row: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-able summary (what ``flycast export-trajectory --json`` prints)."""
        m = self.move_to_start
        traj = self.trajectory
        return {
            "rows": int(traj.time_ns.size),
            "rate_hz": self.rate_hz,
            "duration_s": float(traj.time_ns[-1] / 1e9),
            "joint_names": list(traj.joint_names),
            "convention": self.settings.convention,
            "convention_means": CONVENTION_MEANS[self.settings.convention],
            "source_convention": self.source_convention,
            "units": {"positions": "rad", "velocities": "rad/s", "accelerations": "rad/s^2"},
            "controller_angle": "sign * (angle - zero_offset)",
            "robot": self.settings.to_dict(),
            "first_source_row": self.first_source_row + 1,
            "move_to_start_s": 0.0 if m is None else m.duration_s,
            "move_to_start_configured_s": self.settings.move_to_start_s,
            "move_to_start_lengthened": bool(m is not None and m.lengthened),
            "last_row": "the hold: the source's last angles, velocity and acceleration 0",
        }


# ------------------------------------------------------------------ export
def home_within_limits(
    settings: RobotSettings, limits: JointLimits, source: AngleConvention
) -> _F64:
    """Home (``settings.home_rad``, controller angles) in the source's convention [rad].

    Raises
    ------
    ConfigError
        Home maps outside the angle limits (given in ``source``); the message
        names ``robot.home_deg``, the joint, its angle and the limits.
    """
    home, _, _ = from_controller(settings, source, settings.home_rad, np.zeros(3), np.zeros(3))
    outside = (home < limits.angle_min_rad) | (home > limits.angle_max_rad)
    if outside.any():
        j = int(np.flatnonzero(outside)[0])
        raise ConfigError(
            f"robot.home_deg {[round(float(x), 6) for x in np.rad2deg(settings.home_rad)]} puts "
            f"the {JOINTS[j]} at {np.rad2deg(home[j]):.6g} deg ({source} angles), outside "
            f"limits.{JOINTS[j]} [{np.rad2deg(limits.angle_min_rad[j]):.6g}, "
            f"{np.rad2deg(limits.angle_max_rad[j]):.6g}] deg"
        )
    return home


def move_to_start(
    settings: RobotSettings,
    limits: JointLimits,
    source: AngleConvention,
    first: Triple,
    rate_hz: float,
) -> MoveToStart | None:
    """The move-to-start segment from home to the source's first state ``first``, or None.

    Parameters
    ----------
    settings : RobotSettings
        ``home_rad`` (controller angles) and ``move_to_start_s`` (0: None).
    limits : JointLimits
        In the source's convention.
    source : {"link", "joint"}
        The source's convention.
    first : tuple of 3 ndarray, shape (3,)
        (q [rad], q' [rad/s], q'' [rad/s²]) of the source's first row.
    rate_hz : float
        Controller rate [Hz]: the duration is a whole number of periods.

    Raises
    ------
    ConfigError
        Home maps outside the angle limits (``robot.home_deg`` named).
    TrajectoryError
        No duration up to 50 x the first guess keeps the segment within the
        limits (the first row itself beyond them).

    Notes
    -----
    Home is mapped to the source's convention and checked here; the duration is
    searched by :func:`~._move_to_start.plan_move_to_start`.
    """
    if settings.move_to_start_s <= 0:
        return None
    home = home_within_limits(settings, limits, source)
    return plan_move_to_start(home, first, settings.move_to_start_s, limits, rate_hz)


def export_robot_trajectory(
    source: KnotTrajectory,
    settings: RobotSettings,
    limits: JointLimits,
    source_convention: AngleConvention,
) -> RobotExport:
    """The source trajectory as the controller takes it, checked in both conventions.

    Parameters
    ----------
    source : KnotTrajectory
        The source (e.g. ``SampledTrajectory`` of a file that
        :func:`read_commanded_trajectory` accepted): knots ``t`` [s] and its
        interpolant ``evaluate``.
    settings : RobotSettings
        The controller's joint names, convention, zeros, signs, rate and start.
    limits : JointLimits
        Joint limits in the source's convention (the ``limits`` section).
    source_convention : {"link", "joint"}
        The source's convention.

    Returns
    -------
    RobotExport

    Raises
    ------
    TrajectoryError
        The export would have more than :data:`MAX_TRAJECTORY_ROWS` rows, the
        move-to-start segment cannot be made within the limits, or the
        result fails :func:`check_trajectory`, in the controller's
        convention with :func:`controller_limits` or mapped back with
        ``limits`` (the message names the row and joint).
    ConfigError
        Home outside the angle limits.

    Notes
    -----
    Rows: the move-to-start segment (if any) from t = 0, the source resampled
    at ``settings.rate_for(limits)`` from the segment's end, then the hold
    one period after the source's end (module docstring).
    """
    rate = settings.rate_for(limits)
    knots = np.asarray(source.t, dtype=np.float64)
    t0, span = float(knots[0]), float(knots[-1] - knots[0])
    k_end = math.floor(span * rate + 1e-6)  # last row within the source (round-off aside)
    first = tuple(a[0] for a in source.evaluate(knots[:1]))
    seg = move_to_start(settings, limits, source_convention, first, rate)  # type: ignore[arg-type]
    m = 0 if seg is None else round(seg.duration_s * rate)
    n = m + k_end + 2  # segment rows, source rows 0..k_end, the hold
    if n > MAX_TRAJECTORY_ROWS:
        raise TrajectoryError(
            f"the export would have {n} rows ({n / rate:.6g} s at {rate:g} Hz), above the bound "
            f"of {MAX_TRAJECTORY_ROWS} rows (MAX_TRAJECTORY_ROWS)"
        )
    time_ns = grid_ns(n, rate)
    t_src = t0 + (time_ns[m:] - time_ns[m]) / 1e9
    t_src[:-1] = np.minimum(t_src[:-1], knots[-1])  # the last source row is the source's last
    q, qd, qdd = (np.empty((n, 3)) for _ in range(3))
    q[m:], qd[m:], qdd[m:] = source.evaluate(t_src)
    if seg is not None:
        q[:m], qd[:m], qdd[:m] = seg.evaluate(time_ns[:m] / 1e9)
    c, cd, cdd = to_controller(settings, source_convention, q, qd, qdd)
    traj = RobotTrajectory(time_ns, c, cd, cdd, settings.joint_names, settings.convention)
    out = RobotExport(traj, q, qd, qdd, source_convention, settings, limits, rate, seg, m)
    problems = _check_both(out, traj.t_s, c, cd, cdd)
    if problems:
        more = f" (and {len(problems) - 1} more problems)" if len(problems) > 1 else ""
        raise TrajectoryError(f"export refused: {problems[0]}{more}")
    return out


def _check_both(exp: RobotExport, t: _F64, c: _F64, cd: _F64, cdd: _F64) -> list[str]:
    """check_trajectory in the controller's convention and mapped back to the limits'."""
    own = controller_limits(exp.limits, exp.settings, exp.source_convention)
    out = [
        f"in the controller's {exp.settings.convention} angles: {p}"
        for p in check_trajectory(t, c, cd, cdd, own, exp.rate_hz)
    ]
    q, qd, qdd = from_controller(exp.settings, exp.source_convention, c, cd, cdd)
    out += [
        f"mapped back to the limits' {exp.source_convention} angles: {p}"
        for p in check_trajectory(t, q, qd, qdd, exp.limits, exp.rate_hz)
    ]
    return out


def round_trip_error(robot: RobotTrajectory, expected: RobotExport) -> dict[str, float]:
    """Largest |difference| between a file mapped back and the source rows it was made from.

    Returns ``{"angle_rad", "velocity_rad_s", "acceleration_rad_s2"}`` (inf when
    the row counts differ).
    """
    if robot.positions.shape != expected.q.shape:
        return dict.fromkeys(("angle_rad", "velocity_rad_s", "acceleration_rad_s2"), math.inf)
    back = from_controller(
        expected.settings,
        expected.source_convention,
        robot.positions,
        robot.velocities,
        robot.accelerations,
    )
    want = (expected.q, expected.qd, expected.qdd)
    return {
        key: float(np.max(np.abs(b - w)))
        for key, b, w in zip(
            ("angle_rad", "velocity_rad_s", "acceleration_rad_s2"), back, want, strict=True
        )
    }


def check_robot_trajectory(robot: RobotTrajectory, expected: RobotExport) -> list[str]:
    """List what is wrong with a robot file read back (empty if it may be sent).

    Parameters
    ----------
    robot : RobotTrajectory
        The file as read (``read_robot_trajectory``).
    expected : RobotExport
        The export of the source with the current settings and limits.

    Returns
    -------
    list of str
        One line per problem: joint names or convention other than the
        settings', another number of rows or other times than the export's,
        a :func:`check_trajectory` problem in the controller's convention
        (:func:`controller_limits`) or mapped back to the source's (the
        configured limits), and a round trip to the source rows beyond
        :data:`ROUND_TRIP_TOL` (1e-9 rad, rad/s, rad/s²).
    """
    st = expected.settings
    out: list[str] = []
    if tuple(robot.joint_names) != st.joint_names:
        out.append(f"joint names {list(robot.joint_names)!r:.120} are not robot.joint_names "
                   f"{list(st.joint_names)!r}")  # fmt: skip
    if robot.convention != st.convention:
        out.append(
            f"the file states {robot.convention or 'no'} angle convention, robot.convention is "
            f"{st.convention!r}"
        )
    want = expected.trajectory.time_ns
    if robot.time_ns.shape != want.shape:
        out.append(f"{robot.time_ns.size} rows, the export has {want.size}")
        return out
    diff = np.flatnonzero(robot.time_ns != want)
    if diff.size:
        k = int(diff[0])
        out.append(
            f"row {k + 1}: time from start {robot.time_ns[k] / 1e9:.9g} s, the export at "
            f"{expected.rate_hz:g} Hz has {want[k] / 1e9:.9g} s"
        )
        return out
    out += _check_both(expected, robot.t_s, robot.positions, robot.velocities, robot.accelerations)
    err = round_trip_error(robot, expected)
    for key, e in err.items():
        if not e <= ROUND_TRIP_TOL:
            out.append(
                f"round trip: the file's {key.split('_')[0]}s map back to the source's within "
                f"{e:.3g} {_UNIT_OF[key]}, more than {ROUND_TRIP_TOL:g}"
            )
    return out


_UNIT_OF = {"angle_rad": "rad", "velocity_rad_s": "rad/s", "acceleration_rad_s2": "rad/s^2"}
