"""``flycast shape`` (a shaped robot trajectory) and ``flycast check-trajectory``.

``flycast shape (--trial ANALYSIS.json [--trial ...] | --simulate) --out TRAJ.csv``
writes the next shaped joint trajectory for the robot: from measured trial
analyses and the commanded trajectory they were recorded with
(``--trajectory FILE`` or the ``--cast`` preset), or from ``--iteration K``
shapings on the simulator. Robot trajectories use ``shaping.robot_terminal``
(the wrist at rest at the last row), are sampled at
``limits.controller_rate_hz`` and checked before anything is written; the
arm holds the last row's angles afterwards. With ``--simulate`` the file as
written is also played back on the configured rod and the sidecar's
``simulated`` block gives its peak-to-peak and reduction, measured as the
studies measure, beside the study reading's (``shaping.terminal``).

``flycast check-trajectory TRAJ.csv [--start-like BASE.csv]`` re-reads a
trajectory and checks it (:func:`flycast_analysis.io.check_trajectory`):
time at the stated rate, the joint limits including jerk, first and last rows
at rest (or the first equal to BASE's first row), continuity, and the angle,
velocity and acceleration columns consistent.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import __version__
from ..config import config_hash, load_config
from ..errors import ConfigError, IdentificationError, TrajectoryError
from ..io import (
    REST_ACCELERATION_DEG_S2,
    REST_VELOCITY_DEG_S,
    JointLimits,
    check_trajectory,
    read_trajectory_csv,
    round_as_written,
    write_trajectory_csv,
)
from ..shaping import ShapingSettings, sample_trajectory, shape_from_trial, trajectory_to_dict
from ..sim import JointTrajectory, SampledTrajectory, cast_from_config

if TYPE_CHECKING:  # studies is imported when --simulate needs it (it pulls in the simulator)
    from ..studies import IterativeResult, StudySettings


def register(sub: Any) -> None:
    """Add ``shape`` and ``check-trajectory``."""
    p = sub.add_parser(
        "shape",
        help="write a shaped joint trajectory for the robot (from trials or the simulator)",
        description=__doc__.split("\n\n")[1],
    )
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument(
        "--trial",
        action="append",
        metavar="ANALYSIS.json",
        help="a trial analysis (flycast analyze); repeat to average several trials",
    )
    src.add_argument(
        "--simulate",
        action="store_true",
        help="shape on the simulator instead (iterative, section 4.6)",
    )
    p.add_argument("--config", metavar="FILE", help="YAML config over the defaults")
    p.add_argument(
        "--cast",
        metavar="NAME",
        help="cast preset (the commanded trajectory of the trials, or the one simulated)",
    )
    p.add_argument(
        "--trajectory",
        metavar="FILE",
        help="the commanded trajectory CSV the trials were recorded with",
    )
    p.add_argument(
        "--iteration",
        type=int,
        metavar="K",
        help="iteration number of the output (default: --simulate: shaping.n_max; "
        "--trial: the commanded trajectory's iteration + 1)",
    )
    p.add_argument("--out", required=True, metavar="TRAJ.csv", help="output CSV (sidecar: .json)")
    p.set_defaults(func=run_shape)

    c = sub.add_parser("check-trajectory", help="check a robot trajectory file")
    c.add_argument("path", metavar="TRAJ.csv")
    c.add_argument("--config", metavar="FILE", help="YAML config (joint limits, controller rate)")
    c.add_argument(
        "--start-like",
        metavar="BASE.csv",
        help="the robot starts in BASE's first row (default: the first row must be at rest)",
    )
    c.set_defaults(func=run_check)


def _read_json(path: str) -> dict[str, Any]:
    p = Path(path)
    try:
        obj = json.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise IdentificationError(f"{p}: cannot read trial analysis: {exc.strerror}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise IdentificationError(f"{p}: not a JSON trial analysis: {exc}") from None
    if not isinstance(obj, dict):
        raise IdentificationError(f"{p}: a trial analysis must be a JSON object")
    return obj


def _commanded(args: argparse.Namespace, cfg: dict[str, Any]) -> tuple[JointTrajectory, int]:
    """The commanded trajectory and its iteration number (0 for a preset)."""
    if args.trajectory:
        t, q, qd, qdd, side = read_trajectory_csv(args.trajectory)
        traj = SampledTrajectory(
            t, q, qd, qdd, name=Path(args.trajectory).stem, source=str(args.trajectory)
        )
        it = side.get("iteration", 0)
        return traj, int(it) if isinstance(it, int) and not isinstance(it, bool) else 0
    name = args.cast or cfg.get("studies", {}).get("cast") or cfg["simulation"]["cast"]
    return cast_from_config(cfg, name), 0


def _provenance(cfg: dict[str, Any], args: argparse.Namespace) -> dict[str, Any]:
    return {
        "kind": "flycast.shaped_trajectory",
        "package_version": __version__,
        "config_hash": config_hash(cfg),
        "config_file": args.config,
        "controller_rate_hz": float(cfg["limits"]["controller_rate_hz"]),
        "angle_reading": cfg["arm"]["angle_reading"],
        "after_end": (
            "the arm holds the last row's angles (velocity and acceleration 0); the last row is "
            f"at rest (|velocity| < {REST_VELOCITY_DEG_S:g} deg/s, |acceleration| < "
            f"{REST_ACCELERATION_DEG_S2:g} deg/s^2 per joint, checked before writing), so the "
            "hold joins smoothly"
        ),
        "terminal": {
            "file": cfg["shaping"]["robot_terminal"],
            "studies": cfg["shaping"]["terminal"],
            "why": "the robot file must end at rest; the studies (Table 2) use the paper's rows",
        },
    }


def _num(v: float) -> float | None:
    """A finite float, or None (JSON has no NaN: a measure that failed)."""
    return float(v) if math.isfinite(v) else None


def _simulated(
    cfg: dict[str, Any],
    st: StudySettings,
    study_st: StudySettings,
    res: IterativeResult,
    traj: SampledTrajectory,
    k: int,
) -> dict[str, Any]:
    """The written file's own simulated effect, beside the studies' reading of the same n.

    The file's values as written (``%.9g``) are played back through the
    simulator on the configured rod and measured as ``flycast study
    iterations`` measures (peak-to-peak of the tip over the window from the
    arm stop), with the record and identification ``st`` the file was shaped
    with; ``flycast study iterations`` itself (``study_st``: the studies'
    design, terminal, identification and record) is re-run to the same n for
    comparison, each reduction against its own nominal.
    """
    from ..studies import measure_trajectory

    r = round_as_written
    written = SampledTrajectory(r(traj.t), r(traj.q), r(traj.qd), r(traj.qdd), name="written")
    rec = measure_trajectory(
        st.rod,
        st.arm,
        written,
        k,
        sysid_method=st.sysid_method,
        dt_s=st.dt_s,
        duration_s=st.duration_s,
        window_s=st.window_s,
        sysid_rate_hz=st.sysid_rate_hz,
        fit_start=st.fit_start,
        fit_window_s=st.fit_window_s,
    )
    nominal = res.records[0].measurement
    p0 = nominal.peak_to_peak_m(st.reading)
    p_file = rec.measurement.peak_to_peak_m(st.reading)
    study = study_st.run(k, on_failure="stop")
    p0_study = study.records[0].measurement.peak_to_peak_m(study_st.reading)
    p_study = study.records[-1].measurement.peak_to_peak_m(study_st.reading)
    robot_terminal = cfg["shaping"]["robot_terminal"]
    study_terminal = cfg["shaping"]["terminal"]
    robot_design = cfg["shaping"].get("robot_design", "paper")
    study_design = cfg["shaping"].get("design", "paper")
    return {
        "what": (
            "this file as written, played back through the simulator on the configured rod "
            "and arm, measured as flycast study iterations measures (Table 2)"
        ),
        "peak_to_peak_reading": st.reading,
        "peak_to_peak_window_s": st.window_s,
        "duration_s": st.duration_s,
        "dt_s": st.dt_s,
        "nominal_peak_to_peak_m": _num(p0),
        "file_peak_to_peak_m": _num(p_file),
        "file_reduction": _num(1.0 - p_file / p0),
        "file_arm_stop_time_s": rec.measurement.arm_stop_t_s,
        "file_window_clipped": bool(rec.measurement.p2p_stop.clipped),
        "file_terminal": robot_terminal,
        "file_design": robot_design,
        "file_sysid_method": st.sysid_method,
        "studies_terminal": study_terminal,
        "studies_design": study_design,
        "studies_sysid_method": study_st.sysid_method,
        "studies_duration_s": study_st.duration_s,
        "studies_iteration": study.records[-1].n,
        "studies_stopped": study.stopped,
        "studies_peak_to_peak_m": _num(p_study),
        "studies_nominal_peak_to_peak_m": _num(p0_study),
        "studies_reduction": _num(1.0 - p_study / p0_study),
        "note": (
            f"this file uses shaping.robot_design = {robot_design!r} and shaping.robot_terminal "
            f"= {robot_terminal!r}, so it ends at rest; flycast study iterations (Table 2) shapes "
            f"with shaping.design = {study_design!r} and shaping.terminal = {study_terminal!r}"
            + (
                ", which leaves the wrist moving at beta dv after the last correction (not a "
                "robot trajectory): the studies' numbers are not this file's"
                if study_terminal == "paper"
                else ""
            )
        ),
    }


def run_shape(args: argparse.Namespace) -> int:
    """``flycast shape``: compute, check and write one shaped trajectory."""
    cfg = load_config(args.config)
    limits = JointLimits.from_config(cfg["limits"])
    dt = 1.0 / limits.controller_rate_hz
    settings = ShapingSettings.from_config(
        cfg["shaping"], terminal_key="robot_terminal", grid_dt_s=dt
    )
    if settings.design.terminal == "paper":
        raise ConfigError(
            "shaping.robot_terminal: 'paper' leaves the wrist moving after the correction, so the "
            "file would not end at rest; use velocity or velocity+acceleration"
        )
    out = Path(args.out)
    if args.iteration is not None and args.iteration < (0 if args.simulate else 1):
        raise ConfigError(
            f"--iteration must be >= {0 if args.simulate else 1}, got {args.iteration}"
        )
    if args.simulate:
        traj, side, k, start = _shape_on_simulator(args, cfg, settings, dt)
    else:
        traj, side, k, start = _shape_from_trials(args, cfg, settings, out)
    side.update(_provenance(cfg, args))
    write_trajectory_csv(out, traj.t, traj.q, traj.qd, traj.qdd, side, limits, start=start)
    print(_summary_line(out, traj, k, side))
    return 0


def _shape_on_simulator(
    args: argparse.Namespace, cfg: dict[str, Any], settings: ShapingSettings, dt: float
) -> tuple[SampledTrajectory, dict[str, Any], int, None]:
    """``--simulate``: iterate on the configured rod; the trajectory, sidecar, k, no start."""
    if args.trajectory:
        raise ConfigError("--trajectory goes with --trial (the commanded trajectory of a trial)")
    from ..studies import study_settings

    st = study_settings(cfg, cast=args.cast)
    study_st = st  # what flycast study iterations runs, for the comparison
    if settings.design.design == "robust":
        # the robust iteration reads the residual from the free decay after the
        # arm stop (ILC), so it needs that identification and a long record
        from dataclasses import replace

        from ..studies import ROBUST_RECORD_S

        st = replace(
            st, sysid_method="free", x0_source="measured",
            duration_s=max(st.duration_s, ROBUST_RECORD_S),
        )  # fmt: skip
    k = int(cfg["shaping"]["n_max"]) if args.iteration is None else int(args.iteration)
    res = st.run(k, shaping=settings)
    traj = res.records[-1].trajectory
    if not isinstance(traj, SampledTrajectory):  # k = 0: sample the nominal cast
        traj = sample_trajectory(traj, dt)
    side: dict[str, Any] = {
        "source": {
            "kind": "simulation",
            "cast": trajectory_to_dict(st.cast),
            "sysid_method": st.sysid_method,
            "x0_source": st.x0_source,
            "fit_start": st.fit_start,
        },
        "identified": [
            r.measurement.fit.to_dict() if r.measurement.fit else None for r in res.records
        ],
        "iterations": [r.to_dict() for r in res.records[:-1]],
        "shaping": settings.to_dict(),
        "iteration": k,
        # the iteration may stop early (a worse trial is refused): the file is the kept one
        "kept_iteration": res.records[-1].n,
        "stopped": res.stopped,
        **({"twin": res.details} if res.details is not None else {}),
        "simulated": _simulated(cfg, st, study_st, res, traj, k),
    }
    return traj, side, k, None


def _shape_from_trials(
    args: argparse.Namespace, cfg: dict[str, Any], settings: ShapingSettings, out: Path
) -> tuple[SampledTrajectory, dict[str, Any], int, tuple[Any, Any, Any] | None]:
    """``--trial``: the next trajectory from measured analyses; trajectory, sidecar, k, start."""
    # A trial the analysis refused (`flycast reject`: status "rejected")
    # carries no model; the others still make the next trajectory.
    read = [(p, _read_json(p)) for p in args.trial]
    accepted = [(p, a) for p, a in read if a.get("status") != "rejected"]
    if not accepted:
        raise IdentificationError(
            f"no accepted trial to shape from (all rejected: {', '.join(args.trial)})"
        )
    for p, _ in read:
        if all(p != q for q, _ in accepted):
            print(f"flycast shape: skipping rejected trial {p}", file=sys.stderr)
    commanded, it0 = _commanded(args, cfg)
    start = None
    if isinstance(commanded, SampledTrajectory):  # the robot starts where its base did
        start = (commanded.q[0], commanded.qd[0], commanded.qdd[0])
    k = it0 + 1 if args.iteration is None else int(args.iteration)
    traj, side = shape_from_trial(
        [a for _, a in accepted],
        commanded,
        settings=settings,
        labels=[p for p, _ in accepted],
        name=f"{out.stem}",
    )
    side["iteration"] = k
    return traj, side, k, start


def _summary_line(out: Path, traj: SampledTrajectory, k: int, side: dict[str, Any]) -> str:
    """The one line ``flycast shape`` prints: rows, duration and the simulated playback."""
    msg = f"{out}: {traj.t.size} rows, {traj.t[-1]:.3f} s, iteration {k}"
    s = side.get("simulated")
    keys = ("nominal_peak_to_peak_m", "file_peak_to_peak_m", "studies_peak_to_peak_m")
    if s and all(s[key] is not None for key in keys):
        msg += (
            f"; simulated peak-to-peak {s['file_peak_to_peak_m']:.3f} m "
            f"({100 * s['file_reduction']:.0f} % below the nominal "
            f"{s['nominal_peak_to_peak_m']:.3f} m"
            f"; the study reading {s['studies_terminal']!r}: {s['studies_peak_to_peak_m']:.3f} m)"
        )
    return msg


def run_check(args: argparse.Namespace) -> int:
    """``flycast check-trajectory``: 0 and "OK", or 1 and the problems (row and joint)."""
    cfg = load_config(args.config)
    limits = JointLimits.from_config(cfg["limits"])
    t, q, qd, qdd, side = read_trajectory_csv(args.path)
    rate = side.get("controller_rate_hz", limits.controller_rate_hz)
    if not (isinstance(rate, int | float) and math.isfinite(rate) and rate > 0):
        raise TrajectoryError(f"{args.path}: sidecar controller_rate_hz is not a rate: {rate!r}")
    start = None
    if args.start_like:
        _, bq, bqd, bqdd, _ = read_trajectory_csv(args.start_like)
        start = (bq[0], bqd[0], bqdd[0])
    problems = check_trajectory(t, q, qd, qdd, limits, float(rate), start=start)
    if problems:
        for line in problems:
            print(f"{args.path}: {line}", file=sys.stderr)
        return 1
    v_end, a_end = (float(np.rad2deg(np.abs(a[-1]).max())) for a in (qd, qdd))
    print(
        f"{args.path}: OK ({t.size} rows at {float(rate):g} Hz; last row max |velocity| "
        f"{v_end:.3g} deg/s, |acceleration| {a_end:.3g} deg/s^2)"
    )
    return 0
