"""File formats: Motive CSV and C3D in, synthetic takes out, robot trajectories, atomic writes.

* :func:`read_motive_csv` reads a Motive export (format versions 1.21 to 1.25)
  into a take DataFrame in SI units and a :class:`MotiveMeta`
  (``_motive_header``, ``_motive_layout`` and ``_motive_block`` parse its parts);
  :func:`read_motive_take` reads the same into a :class:`MotiveTake` of plain
  arrays, without pandas (``_motive_take``: also :func:`column_keys` and
  :func:`column_values`, which read either form).
* :func:`read_c3d_take` (``_c3d``) reads a C3D file into the same
  :class:`MotiveTake` and a :class:`C3DMeta`; :func:`read_take` (``_takes``)
  chooses the reader by the file's suffix (:data:`TAKE_SUFFIXES`).
* :func:`export_motive_csv` writes a simulated cast as a Motive export
  (``_motive_writer_markers`` places the markers); :func:`export_c3d`
  (``_c3d_export``) writes the same markers as a C3D file.
* :func:`read_trajectory_csv`, :func:`write_trajectory_csv`: the robot's joint
  trajectory CSV and its JSON sidecar, which states the angle convention, units
  and rate (:class:`TrajectoryFile`); reads are bounded (``_numeric_csv``);
  :func:`read_commanded_trajectory` refuses a file that is not a whole cast;
  :func:`check_trajectory` (``_trajectory_checks``): what a trajectory must
  pass before it is written.
* :func:`export_robot_trajectory` (``_robot_export``): a trajectory in the
  controller's convention, zeros, signs and rate (:class:`RobotSettings`, the
  ``robot`` config section), with a move-to-start segment (:class:`MoveToStart`,
  ``_move_to_start``);
  :func:`write_robot_trajectory`, :func:`read_robot_trajectory`
  (``_robot_formats``): it as a plain CSV or ROS 2 ``JointTrajectory`` YAML.
* :func:`atomic_path`, :func:`atomic_open`, :func:`write_text_atomic`: every
  output is written to a temporary file, then renamed.
* :func:`acquire_run_lock` (``_run_lock``): the workflow's one-live-run lock.
* :func:`read_trials_sheet` (``_sheet``): the optional per-take metadata sheet;
  :func:`scan_raw_dir` (``_raw_folder``): which entries of the raw folder are takes.
* :func:`update_manifest` (``_checksums``): a source file's SHA-256 in a small
  manifest file that changes only with the content (reruns by content, not by date).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import attach

if TYPE_CHECKING:
    from ._atomic import atomic_open, atomic_path, write_text_atomic
    from ._c3d import LABEL_SYNTAXES, C3DMeta, read_c3d_take
    from ._c3d_export import C3DExportInfo, export_c3d
    from ._checksums import (
        SourceDigest,
        digest_source,
        file_sha256,
        read_manifest,
        update_manifest,
    )
    from ._motive import (
        MotiveMeta,
        list_markers,
        marker_positions,
        parse_capture_start,
        read_motive_csv,
        read_motive_take,
    )
    from ._motive_header import parse_header
    from ._motive_take import MotiveTake, column_keys, column_values
    from ._motive_writer import ExportInfo, export_kwargs, export_motive_csv, parse_gaps
    from ._motive_writer_markers import parse_stations
    from ._move_to_start import MoveToStart
    from ._raw_folder import RawScan, classify_entry, printable_name, scan_raw_dir
    from ._robot_export import (
        ROUND_TRIP_TOL,
        KnotTrajectory,
        RobotExport,
        RobotSettings,
        RobotTrajectory,
        check_robot_trajectory,
        controller_limits,
        convention_matrix,
        export_robot_trajectory,
        from_controller,
        home_within_limits,
        move_to_start,
        round_trip_error,
        to_controller,
    )
    from ._robot_formats import (
        MAX_ROBOT_FILE_BYTES,
        MAX_ROS2_BYTES,
        MAX_ROS2_POINTS,
        MAX_ROS2_TOKENS,
        ROBOT_FORMATS,
        RobotFormat,
        csv_columns,
        parse_robot_trajectory,
        read_robot_trajectory,
        render_robot_trajectory,
        write_robot_trajectory,
    )
    from ._run_lock import RUN_LOCK, RunLockedError, acquire_run_lock, release_run_lock
    from ._sheet import SHEET_COLUMNS, TRIAL_NAME_RE, read_trials_sheet, split_markers
    from ._takes import TAKE_SUFFIXES, read_take
    from ._trajectory import (
        ANGLE_CONVENTIONS,
        COLUMNS,
        CONVENTION_MEANS,
        CONVENTION_OF_READING,
        MAX_SIDECAR_BYTES,
        MAX_TRAJECTORY_BYTES,
        MAX_TRAJECTORY_ROWS,
        MIN_COMMANDED_S,
        UNITS,
        AngleConvention,
        TrajectoryFile,
        read_commanded_trajectory,
        read_trajectory_csv,
        require_stated_format,
        write_trajectory_csv,
    )
    from ._trajectory_checks import (
        REST_ACCELERATION_DEG_S2,
        REST_VELOCITY_DEG_S,
        JointLimits,
        check_trajectory,
        consistency_tolerances,
        round_as_written,
    )


__all__ = [
    "ANGLE_CONVENTIONS",
    "COLUMNS",
    "CONVENTION_MEANS",
    "CONVENTION_OF_READING",
    "LABEL_SYNTAXES",
    "MAX_ROBOT_FILE_BYTES",
    "MAX_ROS2_BYTES",
    "MAX_ROS2_POINTS",
    "MAX_ROS2_TOKENS",
    "MAX_SIDECAR_BYTES",
    "MAX_TRAJECTORY_BYTES",
    "MAX_TRAJECTORY_ROWS",
    "MIN_COMMANDED_S",
    "REST_ACCELERATION_DEG_S2",
    "REST_VELOCITY_DEG_S",
    "ROBOT_FORMATS",
    "ROUND_TRIP_TOL",
    "RUN_LOCK",
    "SHEET_COLUMNS",
    "TAKE_SUFFIXES",
    "TRIAL_NAME_RE",
    "UNITS",
    "AngleConvention",
    "C3DExportInfo",
    "C3DMeta",
    "ExportInfo",
    "JointLimits",
    "KnotTrajectory",
    "MotiveMeta",
    "MotiveTake",
    "MoveToStart",
    "RawScan",
    "RobotExport",
    "RobotFormat",
    "RobotSettings",
    "RobotTrajectory",
    "RunLockedError",
    "SourceDigest",
    "TrajectoryFile",
    "acquire_run_lock",
    "atomic_open",
    "atomic_path",
    "check_robot_trajectory",
    "check_trajectory",
    "classify_entry",
    "column_keys",
    "column_values",
    "consistency_tolerances",
    "controller_limits",
    "convention_matrix",
    "csv_columns",
    "digest_source",
    "export_c3d",
    "export_kwargs",
    "export_motive_csv",
    "export_robot_trajectory",
    "file_sha256",
    "from_controller",
    "home_within_limits",
    "list_markers",
    "marker_positions",
    "move_to_start",
    "parse_capture_start",
    "parse_gaps",
    "parse_header",
    "parse_robot_trajectory",
    "parse_stations",
    "printable_name",
    "read_c3d_take",
    "read_commanded_trajectory",
    "read_manifest",
    "read_motive_csv",
    "read_motive_take",
    "read_robot_trajectory",
    "read_take",
    "read_trajectory_csv",
    "read_trials_sheet",
    "release_run_lock",
    "render_robot_trajectory",
    "require_stated_format",
    "round_as_written",
    "round_trip_error",
    "scan_raw_dir",
    "split_markers",
    "to_controller",
    "update_manifest",
    "write_robot_trajectory",
    "write_text_atomic",
    "write_trajectory_csv",
]

__getattr__, __dir__ = attach(__name__, __file__)
