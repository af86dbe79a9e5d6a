"""Robot controller files: a plain CSV, and ROS 2 ``trajectory_msgs/msg/JointTrajectory`` YAML.

Both hold a :class:`RobotTrajectory` (controller angles, rates and
accelerations at whole-nanosecond times from the start, ``_robot_export``),
and state the joint names, the angle convention and the units in the file.
:func:`write_robot_trajectory` renders one, reads the text back with the
format's reader and checks it (:func:`check_robot_trajectory`: limits in both
conventions, rest at both ends, consistency, and the round trip to the source
within 1e-9 rad) before anything is written; :func:`read_robot_trajectory`
reads either, bounded (CSV: :data:`MAX_ROBOT_FILE_BYTES`,
:data:`MAX_TRAJECTORY_ROWS`; ROS 2: :data:`MAX_ROS2_BYTES`,
:data:`MAX_ROS2_POINTS`, :data:`MAX_ROS2_TOKENS`), refusing a file above a
bound before parsing it.

CSV (``csv``)
-------------
One header line, then one row per point::

    t_s,shoulder_joint_angle_rad,elbow_joint_angle_rad,wrist_joint_angle_rad,
    shoulder_joint_velocity_rad_s,...,wrist_joint_acceleration_rad_s2

Columns ``<joint name>_<convention>_<quantity>_<unit>``: the names of
``robot.joint_names``, the convention ``joint`` or ``link``, angle [rad],
velocity [rad/s], acceleration [rad/s²]; ``t_s`` is the time from the start
[s] (whole nanoseconds). Each value is the shortest text that reads back as
the same float64 (Python's ``repr``), so the file holds the numbers exactly.

ROS 2 YAML (``ros2``)
---------------------
A ``trajectory_msgs/msg/JointTrajectory`` mapping, as ``ros2 topic pub`` and
``rosidl_runtime_py.set_message_fields`` take it (for a
``control_msgs/action/FollowJointTrajectory`` goal the same mapping goes under
the goal's ``trajectory`` key)::

    # comment lines: the message, the convention, the map, the units, the source
    header:
      stamp: {sec: 0, nanosec: 0}
      frame_id: ""
    joint_names: ["shoulder", "elbow", "wrist"]
    points:
    - positions: [0.0, 0.0, 0.0]
      velocities: [0.0, 0.0, 0.0]
      accelerations: [0.0, 0.0, 0.0]
      time_from_start: {sec: 0, nanosec: 0}

The message definitions (ros2/common_interfaces, ros2/rcl_interfaces):
``JointTrajectory`` = ``std_msgs/Header header``, ``string[] joint_names``,
``JointTrajectoryPoint[] points``; ``JointTrajectoryPoint`` = ``float64[]
positions, velocities, accelerations, effort`` and ``builtin_interfaces/Duration
time_from_start``; ``Header`` = ``builtin_interfaces/Time stamp``, ``string
frame_id``; ``Time`` and ``Duration`` = ``int32 sec`` and ``uint32 nanosec``
(in [0, 1e9)). A zero stamp tells ``joint_trajectory_controller`` to start
now; ``effort`` is left out (empty: the controller takes positions,
velocities and accelerations). The comment lines state the convention
(``# angle convention: joint``), which the reader takes back.

Quirks
------
* Floats are written with a ``.`` and a signed exponent (``1.0e-05``, not
  ``1e-05``): YAML 1.1 (PyYAML, which ``ros2 topic pub`` reads the message
  with) reads ``1e-05`` as a string.
* Joint names are double-quoted: a joint named ``on`` or ``1e3`` would
  otherwise be read as a boolean or a number.
* ``ros2 topic pub`` takes the message as one command-line argument, at most
  128 KiB on Linux (about 400 points); a longer file is loaded in a node with
  ``yaml.safe_load`` and ``rosidl_runtime_py.set_message_fields``.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import IO, Any, Literal

import numpy as np
import yaml

from ..errors import TrajectoryError
from ._atomic import write_text_atomic
from ._numeric_csv import count_rows, parse_rows, read_capped, split_header
from ._robot_export import RobotExport, RobotTrajectory, check_robot_trajectory
from ._trajectory import ANGLE_CONVENTIONS, CONVENTION_MEANS, MAX_TRAJECTORY_ROWS

RobotFormat = Literal["csv", "ros2"]
ROBOT_FORMATS: tuple[str, ...] = ("csv", "ros2")
#: Largest robot CSV read back [bytes]: MAX_TRAJECTORY_ROWS rows of 10 values of up to
#: 24 characters are ~50 MB.
MAX_ROBOT_FILE_BYTES = 64 * 2**20
#: Most points of a ROS 2 file: 20 s at 1 kHz, 9 times the package's longest file.
#: PyYAML builds every scalar in Python (~10 us each even with CSafeLoader; measured
#: 3.5 s and 0.29 GB for 20,000 points, 56 s and 2.4 GB for 200,000), so this is what
#: bounds a read; ROS 2 controllers take trajectories of thousands of points, not millions.
MAX_ROS2_POINTS = 20_000
#: Largest ROS 2 file [bytes] (20,000 points take ~5.5 MB) and most YAML tokens in it
#: (a point has 18; counted by a regular expression before YAML parses anything, so a
#: file of dense tiny scalars cannot take minutes either).
MAX_ROS2_BYTES = 16 * 2**20
MAX_ROS2_TOKENS = 24 * MAX_ROS2_POINTS
_TOKEN = re.compile(rb"[^\s,\[\]{}:]+")

_QUANTITIES = (("angle", "rad"), ("velocity", "rad_s"), ("acceleration", "rad_s2"))
_CSV_COLUMN = re.compile(r"(?P<name>.+)_(?P<conv>joint|link)_(?P<what>angle_rad|velocity_rad_s|"
                         r"acceleration_rad_s2)")  # fmt: skip
_CONVENTION_COMMENT = re.compile(rb"^#\s*angle convention:\s*(\w+)", re.MULTILINE)
_NS = 1_000_000_000


# ------------------------------------------------------------------- CSV
def csv_columns(joint_names: Sequence[str], convention: str) -> list[str]:
    """The robot CSV header: ``t_s`` and ``<name>_<convention>_<quantity>_<unit>`` x 9."""
    return ["t_s"] + [
        f"{n}_{convention}_{what}_{unit}" for what, unit in _QUANTITIES for n in joint_names
    ]


def _render_robot_csv(robot: RobotTrajectory) -> str:
    """The robot CSV text of ``robot`` (module docstring)."""
    if robot.convention is None:
        raise TrajectoryError("a robot CSV states its convention: convention is None")
    lines = [",".join(csv_columns(robot.joint_names, robot.convention))]
    table = np.column_stack([robot.positions, robot.velocities, robot.accelerations])
    for ns, row in zip(robot.time_ns.tolist(), table.tolist(), strict=True):
        lines.append(",".join([repr(ns / 1e9), *map(repr, row)]))
    return "\n".join(lines) + "\n"


def _parse_robot_csv(data: bytes, where: str) -> RobotTrajectory:
    """Read robot CSV bytes (:func:`_render_robot_csv`'s layout); errors name ``where``."""
    _bound_rows(count_rows(data) - 1, where)
    header, body = split_header(data, where)
    if len(header) != 10 or header[0] != "t_s":
        raise TrajectoryError(
            f"{where}: line 1: expected t_s and 9 columns <joint>_<joint|link>_<angle_rad|"
            f"velocity_rad_s|acceleration_rad_s2>, got {','.join(header)!r:.160}"
        )
    names: list[str] = []
    convs: set[str] = set()
    for k, col in enumerate(header[1:]):
        m = _CSV_COLUMN.fullmatch(col)
        what, unit = _QUANTITIES[k // 3]
        if m is None or m["what"] != f"{what}_{unit}":
            raise TrajectoryError(
                f"{where}: line 1, column {k + 2}: expected <joint>_<joint|link>_{what}_{unit}, "
                f"got {col!r:.60}"
            )
        convs.add(m["conv"])
        if k < 3:
            names.append(m["name"])
        elif m["name"] != names[k % 3]:
            raise TrajectoryError(
                f"{where}: line 1, column {k + 2}: joint {m['name']!r:.40} where the angle columns "
                f"name {names[k % 3]!r}"
            )
    if len(convs) != 1:
        raise TrajectoryError(f"{where}: line 1: columns of both conventions ({sorted(convs)})")
    table = parse_rows(body, 10, range(10), header, where)
    t = table[:, 0]
    if np.any(t < 0) or np.any(t > 2**31 - 1):
        r = int(np.flatnonzero((t < 0) | (t > 2**31 - 1))[0])
        raise TrajectoryError(
            f"{where}: row {r + 1} (line {r + 2}), column t_s: time {t[r]!r} s is not a "
            "time from the start (0 to 2^31 - 1 s)"
        )
    time_ns = np.rint(t * 1e9).astype(np.int64)
    return RobotTrajectory(
        time_ns,
        table[:, 1:4],
        table[:, 4:7],
        table[:, 7:10],
        tuple(names),
        convs.pop(),  # type: ignore[arg-type]
    )


# ------------------------------------------------------------------ ROS 2
def _yaml_float(x: float) -> str:
    """A float as YAML 1.1 reads it back as the same float (a '.' before any exponent)."""
    s = repr(float(x))
    if "e" in s:
        mant, exp = s.split("e")
        if "." not in mant:
            s = f"{mant}.0e{exp}"
    return s


def _render_ros2_yaml(robot: RobotTrajectory, comments: Sequence[str] = ()) -> str:
    """The ROS 2 ``JointTrajectory`` YAML text of ``robot``, after ``comments`` lines."""
    out = [f"# {c}".rstrip() for line in comments for c in line.splitlines()]
    if robot.convention is not None:
        out.append(f"# angle convention: {robot.convention} ({CONVENTION_MEANS[robot.convention]})")
    names = ", ".join(f'"{n}"' for n in robot.joint_names)
    out += ["header:", "  stamp: {sec: 0, nanosec: 0}", '  frame_id: ""', f"joint_names: [{names}]",
            "points:"]  # fmt: skip

    def vec(row: list[float]) -> str:
        return "[" + ", ".join(_yaml_float(v) for v in row) + "]"

    for ns, p, v, a in zip(robot.time_ns.tolist(), robot.positions.tolist(),
                           robot.velocities.tolist(), robot.accelerations.tolist(),
                           strict=True):  # fmt: skip
        out.append(f"- positions: {vec(p)}")
        out.append(f"  velocities: {vec(v)}")
        out.append(f"  accelerations: {vec(a)}")
        out.append(f"  time_from_start: {{sec: {ns // _NS}, nanosec: {ns % _NS}}}")
    return "\n".join(out) + "\n"


_LOADER: Any = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def _parse_ros2_yaml(data: bytes, where: str) -> RobotTrajectory:
    """Read ROS 2 ``JointTrajectory`` YAML bytes; errors name ``where`` and the field.

    Accepted: a mapping of ``header`` (optional: ``stamp`` {sec, nanosec},
    ``frame_id``), ``joint_names`` (distinct strings) and ``points`` (each:
    ``positions``, ``velocities``, ``accelerations`` of one number per joint,
    ``effort`` empty or absent, ``time_from_start`` {sec >= 0, 0 <= nanosec <
    1e9}). The convention is the ``# angle convention:`` comment's, if any.
    """
    _bound_rows(data.count(b"time_from_start"), where, MAX_ROS2_POINTS, "MAX_ROS2_POINTS")
    tokens = sum(1 for _ in _TOKEN.finditer(data))
    if tokens > MAX_ROS2_TOKENS:
        raise TrajectoryError(
            f"{where}: {tokens} YAML tokens, above the bound of {MAX_ROS2_TOKENS} "
            "(MAX_ROS2_TOKENS); refused before parsing"
        )
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise TrajectoryError(f"{where}: not UTF-8 text (byte {exc.start + 1})") from None
    try:
        doc = yaml.load(text, Loader=_LOADER)  # a safe loader (CSafeLoader if built)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
        at = f" line {mark.line + 1}, column {mark.column + 1}:" if mark else ""
        raise TrajectoryError(f"{where}:{at} not valid YAML") from None
    except RecursionError:
        raise TrajectoryError(f"{where}: YAML nested too deeply to be read") from None
    m = _CONVENTION_COMMENT.search(data)
    conv = m.group(1).decode("ascii", "replace") if m else None
    if conv is not None and conv not in ANGLE_CONVENTIONS:
        raise TrajectoryError(
            f"{where}: the comment states angle convention {conv!r:.30}, not one of "
            f"{', '.join(ANGLE_CONVENTIONS)}"
        )
    msg = _mapping(doc, where, "the document", ("header", "joint_names", "points"))
    header = _mapping(msg.get("header", {}), where, "header", ("stamp", "frame_id"))
    if "stamp" in header:
        _duration(header["stamp"], where, "header.stamp", allow_negative=True)
    if not isinstance(header.get("frame_id", ""), str):
        raise TrajectoryError(f"{where}: header.frame_id must be a string")
    names = msg.get("joint_names")
    if not (isinstance(names, list) and names and all(isinstance(n, str) for n in names)
            and len(set(names)) == len(names)):  # fmt: skip
        raise TrajectoryError(
            f"{where}: joint_names must be a list of distinct strings, got {names!r:.80}"
        )
    points = msg.get("points")
    if not (isinstance(points, list) and points):
        raise TrajectoryError(f"{where}: points must be a non-empty list, got {points!r:.60}")
    _bound_rows(len(points), where, MAX_ROS2_POINTS, "MAX_ROS2_POINTS")
    n = len(points)
    time_ns = np.empty(n, dtype=np.int64)
    arrays = {k: np.empty((n, len(names))) for k in ("positions", "velocities", "accelerations")}
    fields = ("positions", "velocities", "accelerations", "effort", "time_from_start")
    for k, point in enumerate(points):
        pt = _mapping(point, where, f"points[{k}]", fields)
        for key, arr in arrays.items():
            arr[k] = _numbers(pt.get(key), len(names), where, f"points[{k}].{key}")
        if pt.get("effort", []) != []:
            raise TrajectoryError(f"{where}: points[{k}].effort must be empty (not used)")
        time_ns[k] = _duration(pt.get("time_from_start"), where, f"points[{k}].time_from_start")
    return RobotTrajectory(
        time_ns, arrays["positions"], arrays["velocities"], arrays["accelerations"],
        tuple(names), conv,  # type: ignore[arg-type]
    )  # fmt: skip


def _mapping(obj: Any, where: str, what: str, known: tuple[str, ...]) -> Mapping[str, Any]:
    if not isinstance(obj, Mapping):
        raise TrajectoryError(f"{where}: {what} must be a mapping, got {type(obj).__name__}")
    unknown = [k for k in obj if k not in known]
    if unknown:
        raise TrajectoryError(
            f"{where}: {what}: unknown field {unknown[0]!r:.40} (known: {', '.join(known)})"
        )
    return obj


def _numbers(v: Any, n: int, where: str, what: str) -> list[float]:
    ok = isinstance(v, list) and len(v) == n
    ok = ok and all(isinstance(x, int | float) and not isinstance(x, bool) for x in v)
    if not ok or not all(np.isfinite(v)):
        raise TrajectoryError(f"{where}: {what} must be {n} finite numbers, got {v!r:.80}")
    return [float(x) for x in v]


def _duration(v: Any, where: str, what: str, *, allow_negative: bool = False) -> int:
    """{sec, nanosec} as whole nanoseconds (int32 sec, 0 <= nanosec < 1e9)."""
    d = _mapping(v, where, what, ("sec", "nanosec"))
    sec, nsec = d.get("sec"), d.get("nanosec")
    lo = -(2**31) if allow_negative else 0
    if not (isinstance(sec, int) and not isinstance(sec, bool) and lo <= sec < 2**31):
        raise TrajectoryError(
            f"{where}: {what}.sec must be an integer in [{lo}, 2^31), got {sec!r:.40}"
        )
    if not (isinstance(nsec, int) and not isinstance(nsec, bool) and 0 <= nsec < _NS):
        raise TrajectoryError(
            f"{where}: {what}.nanosec must be an integer in [0, 1e9), got {nsec!r:.40}"
        )
    return sec * _NS + nsec


# ------------------------------------------------------------ read, write
def _bound_rows(
    n: int, where: str, bound: int = MAX_TRAJECTORY_ROWS, name: str = "MAX_TRAJECTORY_ROWS"
) -> None:
    if n > bound:
        raise TrajectoryError(
            f"{where}: {n} points, above the bound of {bound} ({name}); refused before parsing"
        )


def parse_robot_trajectory(data: bytes, fmt: RobotFormat, where: str) -> RobotTrajectory:
    """Read robot file bytes of format ``fmt`` (``csv`` or ``ros2``)."""
    if fmt == "csv":
        return _parse_robot_csv(data, where)
    if fmt == "ros2":
        return _parse_ros2_yaml(data, where)
    raise TrajectoryError(
        f"robot file format must be one of {', '.join(ROBOT_FORMATS)}, got {fmt!r}"
    )


def read_robot_trajectory(path: str | Path, fmt: RobotFormat) -> RobotTrajectory:
    """Read a robot file (CSV or ROS 2 YAML), bounded.

    Raises
    ------
    TrajectoryError
        Not a regular file, above a bound (module docstring; refused before
        parsing), or not a file of the format; the message names the file and
        the line, column or field.
    """
    if fmt == "ros2":
        data = read_capped(path, "ROS 2 trajectory", MAX_ROS2_BYTES, "MAX_ROS2_BYTES")
    else:
        data = read_capped(path, "robot trajectory", MAX_ROBOT_FILE_BYTES, "MAX_ROBOT_FILE_BYTES")
    return parse_robot_trajectory(data, fmt, str(path))


def render_robot_trajectory(export: RobotExport, fmt: RobotFormat, *, source: str) -> str:
    """The text of the robot file of ``export`` (``source``: the source file, for comments)."""
    if fmt == "csv":
        return _render_robot_csv(export.trajectory)
    st = export.settings
    seg = export.move_to_start
    home = [float(x) for x in np.rad2deg(st.home_rad)]
    move = "none" if seg is None else f"{seg.duration_s:g} s from home_deg {home} (at rest)"
    comments = [
        "trajectory_msgs/msg/JointTrajectory (ROS 2), written by flycast export-trajectory",
        f"source: {source} ({export.source_convention} angles)",
        "controller angle = sign * (angle - zero_offset), angle in the convention below; "
        f"signs {[int(s) for s in st.signs]}, zero_offsets_deg "
        f"{[float(x) for x in np.rad2deg(st.zero_offsets_rad)]}",
        "units: positions rad, velocities rad/s, accelerations rad/s^2; time_from_start "
        f"{{sec, nanosec}}; {export.rate_hz:g} Hz",
        f"move to start: {move}",
        "the last point is the hold: the last angles, velocity and acceleration 0",
    ]
    return _render_ros2_yaml(export.trajectory, comments)


def write_robot_trajectory(
    out: str | Path,
    export: RobotExport,
    fmt: RobotFormat,
    *,
    source: str,
    stdout: IO[str] | None = None,
) -> RobotTrajectory:
    """Render, read back, check and write a robot file; ``out = "-"`` writes to ``stdout``.

    Parameters
    ----------
    out : str or Path
        The file (written atomically), or ``"-"``.
    export : RobotExport
        What to write (:func:`export_robot_trajectory`).
    fmt : {"csv", "ros2"}
        The format.
    source : str
        The source file's name, for the YAML comments.
    stdout : text stream, optional
        Where ``"-"`` writes (default ``sys.stdout``).

    Returns
    -------
    RobotTrajectory
        The file as read back from the text written.

    Raises
    ------
    TrajectoryError
        The text read back fails :func:`check_robot_trajectory` (nothing
        written; the message names the first problem).
    """
    n = export.trajectory.time_ns.size
    if fmt == "ros2" and n > MAX_ROS2_POINTS:
        raise TrajectoryError(
            f"{out}: {n} points, above the bound of {MAX_ROS2_POINTS} of a ROS 2 file "
            "(MAX_ROS2_POINTS); lower robot.rate_hz or write --format csv"
        )
    text = render_robot_trajectory(export, fmt, source=source)
    back = parse_robot_trajectory(text.encode("utf-8"), fmt, str(out))
    problems = check_robot_trajectory(back, export)
    if problems:
        more = f" (and {len(problems) - 1} more problems)" if len(problems) > 1 else ""
        raise TrajectoryError(f"{out}: robot file refused, nothing written: {problems[0]}{more}")
    if str(out) == "-":
        (stdout or sys.stdout).write(text)
    else:
        write_text_atomic(out, text)
    return back
