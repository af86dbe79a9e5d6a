"""``flycast export-trajectory``: a trajectory file as the robot controller takes it.

``flycast export-trajectory TRAJ.csv --format csv|ros2 (-o OUT | --check OUT)
[--config FILE] [--json] [--quiet]`` reads a trajectory the robot is commanded
with (a whole cast, at the configured rate and angle convention), resamples it
at the controller rate (``robot.rate_hz``), maps it to the controller's
convention, zero offsets and signs (the ``robot`` config section), puts the
move-to-start segment from ``robot.home_deg`` before it, checks the result in
both conventions and writes it as a plain CSV or a ROS 2
``trajectory_msgs/msg/JointTrajectory`` YAML (``-o -``: standard output).
Nothing is written unless the file read back passes the checks and maps back
to TRAJ within 1e-9 rad. ``--check OUT`` reads an exported file instead and
checks it against the same export.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from ..config import load_config
from ..errors import ConfigError, TrajectoryError


def register(sub: Any) -> None:
    """Add ``export-trajectory`` to the ``flycast`` subparsers ``sub``."""
    p = sub.add_parser(
        "export-trajectory",
        help="write a trajectory as the robot controller takes it (CSV or ROS 2 YAML)",
        description="Read a robot file (a whole cast at the configured rate and angle "
        "convention), resample it at the controller rate (robot.rate_hz), map it to the "
        "controller's convention, zero offsets and signs (the robot section), put the "
        "move-to-start segment from robot.home_deg before it, check the result in both "
        "conventions and write it as a plain CSV or a ROS 2 trajectory_msgs/msg/JointTrajectory "
        "YAML (-o -: standard output). Nothing is written unless the file read back passes the "
        "checks and maps back to the source within 1e-9 rad; --check OUT checks an exported file.",
    )
    p.add_argument("path", metavar="TRAJ.csv", help="a trajectory CSV (flycast shape)")
    p.add_argument("--format", required=True, choices=("csv", "ros2"), help="file format")
    out = p.add_mutually_exclusive_group(required=True)
    out.add_argument("-o", "--output", metavar="OUT", help="file to write ('-': standard output)")
    out.add_argument("--check", metavar="OUT", help="check an exported file instead of writing")
    p.add_argument("--config", metavar="FILE", help="YAML config (robot, limits, arm sections)")
    p.add_argument("--json", action="store_true", help="print a summary as JSON")
    p.add_argument("--quiet", action="store_true", help="no summary line")
    p.set_defaults(func=run_export_trajectory)


def run_export_trajectory(args: argparse.Namespace) -> int:
    """Run ``flycast export-trajectory``; returns the exit code."""
    from ..io import (
        CONVENTION_OF_READING,
        JointLimits,
        RobotSettings,
        check_robot_trajectory,
        export_robot_trajectory,
        read_commanded_trajectory,
        read_robot_trajectory,
        round_trip_error,
        write_robot_trajectory,
    )
    from ..sim import ArmParams, SampledTrajectory

    if args.json and args.output == "-":
        raise ConfigError("--json prints to standard output, which -o - fills with the file")
    cfg = load_config(args.config)
    limits = JointLimits.from_config(cfg["limits"])
    conv = CONVENTION_OF_READING[ArmParams.from_config(cfg["arm"]).angle_reading]
    settings = RobotSettings.from_config(cfg["robot"])
    t, q, qd, qdd, _ = read_commanded_trajectory(args.path, limits, conv)
    source = SampledTrajectory(t, q, qd, qdd, name=Path(args.path).stem, source=str(args.path))
    try:
        export = export_robot_trajectory(source, settings, limits, conv)
    except TrajectoryError as exc:
        raise TrajectoryError(f"{args.path}: {exc}") from None
    if args.check:
        robot = read_robot_trajectory(args.check, args.format)
        problems = check_robot_trajectory(robot, export)
        if problems:
            for line in problems:
                print(f"{args.check}: {line}", file=sys.stderr)
            return 1
        target = args.check
    else:
        target = args.output
        robot = write_robot_trajectory(
            args.output, export, args.format, source=Path(args.path).name
        )
    err = round_trip_error(robot, export)
    summary = {
        "file": target,
        "format": args.format,
        "source": str(args.path),
        "checks": "passed",
        "round_trip_max_error": err,
        **export.to_dict(),
    }
    if args.json:
        print(json.dumps(summary, sort_keys=True))
    elif not args.quiet:
        seg = export.move_to_start
        move = "no move to start" if seg is None else f"move to start {seg.duration_s:g} s"
        if seg is not None and seg.lengthened:
            move += (
                f" (robot.move_to_start_s {settings.move_to_start_s:g} s is too short for "
                "the limits)"
            )
        print(
            f"{target}: {'OK, ' if args.check else ''}{summary['rows']} points at "
            f"{export.rate_hz:g} Hz ({summary['duration_s']:.3f} s), {settings.convention} angles "
            f"of {', '.join(settings.joint_names)} [rad]; {move}; maps back to {args.path} within "
            f"{err['angle_rad']:.2g} rad",
            file=sys.stderr if target == "-" else sys.stdout,
        )
    return 0
