"""``flycast shape`` (a shaped robot trajectory) and ``flycast check-trajectory``.

``flycast shape (--trial ANALYSIS.json [--trial ...] | --simulate) --out TRAJ.csv``
writes the next shaped joint trajectory for the robot: from measured trial
analyses and the commanded trajectory they were recorded with
(``--trajectory FILE`` or the ``--cast`` preset), or from ``--iteration K``
shapings on the simulator. Robot trajectories use ``shaping.robot_terminal``
(zero terminal wrist velocity), are sampled at ``limits.controller_rate_hz``
and checked against the joint limits before anything is written; the arm
holds after the last row.

``flycast check-trajectory TRAJ.csv`` re-reads a trajectory and checks it:
time monotonic at the stated rate, angle and velocity continuous, limits.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from .. import __version__, iterative
from ..config import config_hash, load_config
from ..errors import ConfigError, IdentificationError, TrajectoryError
from ..io.trajectory import JointLimits, check_trajectory, read_trajectory_csv, write_trajectory_csv
from ..sim.casts import JointTrajectory, SampledTrajectory, cast_from_config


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
        "after_end": "the arm holds the last row's angles (velocity and acceleration 0)",
    }


def run_shape(args: argparse.Namespace) -> int:
    """``flycast shape``: compute, check and write one shaped trajectory."""
    cfg = load_config(args.config)
    limits = JointLimits.from_config(cfg["limits"])
    dt = 1.0 / limits.controller_rate_hz
    settings = iterative.ShapingSettings.from_config(
        cfg["shaping"], terminal_key="robot_terminal", grid_dt_s=dt
    )
    out = Path(args.out)
    if args.iteration is not None and args.iteration < (0 if args.simulate else 1):
        raise ConfigError(
            f"--iteration must be >= {0 if args.simulate else 1}, got {args.iteration}"
        )
    if args.simulate:
        if args.trajectory:
            raise ConfigError(
                "--trajectory goes with --trial (the commanded trajectory of a trial)"
            )
        from ..studies import study_settings

        st = study_settings(cfg, cast=args.cast)
        if settings.design.design == "robust":
            # the robust iteration reads the residual from the free decay after the
            # arm stop (ILC), so it needs that identification and a long record
            from dataclasses import replace

            from ..iterative_ilc import ROBUST_RECORD_S

            st = replace(
                st, sysid_method="free", x0_source="measured",
                duration_s=max(st.duration_s, ROBUST_RECORD_S),
            )  # fmt: skip
        k = int(cfg["shaping"]["n_max"]) if args.iteration is None else int(args.iteration)
        res = st.run(k, shaping=settings)
        rec = res.records[-1]
        traj = rec.trajectory
        if not isinstance(traj, SampledTrajectory):  # k = 0: sample the nominal cast
            traj = iterative.sample_trajectory(traj, dt)
        side: dict[str, Any] = {
            "source": {
                "kind": "simulation",
                "cast": iterative.trajectory_to_dict(st.cast),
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
        }
    else:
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
        analyses = [a for _, a in accepted]
        commanded, it0 = _commanded(args, cfg)
        k = it0 + 1 if args.iteration is None else int(args.iteration)
        traj, side = iterative.shape_from_trial(
            analyses,
            commanded,
            settings=settings,
            labels=[p for p, _ in accepted],
            name=f"{out.stem}",
        )
        side["iteration"] = k
    side.update(_provenance(cfg, args))
    write_trajectory_csv(out, traj.t, traj.q, traj.qd, traj.qdd, side, limits)
    print(f"{out}: {traj.t.size} rows, {traj.t[-1]:.3f} s, iteration {k}")
    return 0


def run_check(args: argparse.Namespace) -> int:
    """``flycast check-trajectory``: 0 and "OK", or 1 and the problems (row and joint)."""
    cfg = load_config(args.config)
    limits = JointLimits.from_config(cfg["limits"])
    t, q, qd, qdd, side = read_trajectory_csv(args.path)
    rate = side.get("controller_rate_hz", limits.controller_rate_hz)
    if not (isinstance(rate, int | float) and math.isfinite(rate) and rate > 0):
        raise TrajectoryError(f"{args.path}: sidecar controller_rate_hz is not a rate: {rate!r}")
    problems = check_trajectory(t, q, qd, qdd, limits, float(rate))
    if problems:
        for line in problems:
            print(f"{args.path}: {line}", file=sys.stderr)
        return 1
    print(f"{args.path}: OK ({t.size} rows at {float(rate):g} Hz)")
    return 0
