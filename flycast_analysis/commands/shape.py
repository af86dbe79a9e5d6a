"""``flycast shape`` (the loop's next robot file) and ``flycast check-trajectory``.

``flycast shape --cast NAME --iteration K -o results/trajectories/NAME_iterK.csv``
writes iteration K's robot file (and its probes, when the update has them):
K = 0 is the commanded cast (the preset, or ``--trajectory BASE.csv``, the lab's
own); K >= 1 is designed from the takes of iterations 0 ... K-1 (``--takes``:
their analyses, ``--tracks`` their tracks) and the files they played
(``--history``: iterations 0 ... K-1), by the update ``loop.update`` from the
best iteration measured so far, or a step back from it after a worse one.
Every file is checked against the joint limits before anything is written.
``--simulate`` runs the same loop with the bundled simulator playing the lab
(the configured rod, the twin started from a model off by
``studies.twin_model_error_pct``) and writes the file of iteration K.

The lab's base ``--trajectory BASE.csv`` must be a whole cast
(:func:`flycast_analysis.io.read_commanded_trajectory`): at the configured
rate and angle convention if its sidecar states them, at least
``MIN_COMMANDED_S`` long, within the limits, first and last rows at rest; a
fragment or a file starting mid-swing is refused, naming the row and value.
The sidecar of every file written states ``arm.angle_reading`` (so the file
states its angle convention, :data:`flycast_analysis.io.CONVENTION_OF_READING`).

``flycast check-trajectory TRAJ.csv`` re-reads a robot file and checks it
(:func:`flycast_analysis.io.check_trajectory`): time at the configured
``limits.controller_rate_hz`` (a sidecar stating another rate, or another
angle convention than ``arm.angle_reading``'s, is refused with both), the
joint limits including jerk, first and last rows at rest, continuity, and the
angle, velocity and acceleration columns consistent.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..config import config_hash, load_config
from ..errors import ConfigError, FlycastError

USAGE = "write the loop's next robot file (from the takes, or on the simulator)"
DESCRIPTION = (
    "Write iteration K's robot file (and its probes). K = 0 is the commanded cast (the preset, "
    "or --trajectory, the lab's own); K >= 1 is designed from the takes of iterations 0 ... K-1 "
    "(--takes, --tracks) and the files they played (--history), by the update loop.update, from "
    "the best iteration so far or a step back from it after a worse one. Every file is checked "
    "against the joint limits before anything is written. --simulate runs the same loop with the "
    "bundled simulator playing the lab."
)


def register(sub: Any) -> None:
    """Add ``shape`` and ``check-trajectory``."""
    p = sub.add_parser("shape", help=USAGE, description=DESCRIPTION)
    p.add_argument("--config", metavar="FILE", help="YAML config over the defaults")
    p.add_argument("--cast", required=True, metavar="NAME", help="the cast (a preset name)")
    p.add_argument(
        "--iteration", required=True, type=int, metavar="K", help="the iteration to write (>= 0)"
    )
    p.add_argument(
        "--simulate",
        action="store_true",
        help="run the loop on the simulator playing the lab instead of reading takes",
    )
    p.add_argument("--takes", nargs="*", default=[], metavar="ANALYSIS.json", help="take analyses")
    p.add_argument("--tracks", nargs="*", default=[], metavar="TRACK.parquet", help="their tracks")
    p.add_argument(
        "--history",
        nargs="*",
        default=[],
        metavar="ITER.csv",
        help="the files of iterations 0...K-1",
    )
    p.add_argument("--sheet", metavar="TSV", help="the trials sheet (takes' cast and iteration)")
    p.add_argument(
        "--trajectory", metavar="BASE.csv", help="iteration 0: the lab's own commanded cast"
    )
    p.add_argument("-o", "--output", required=True, metavar="TRAJ.csv", help="the file to write")
    p.add_argument(
        "--record-refusal",
        action="store_true",
        help="when the loop refuses the step (a calibration that does not fit, missing takes), "
        "write the refusal's outputs (sidecars saying why; no robot file) and exit 0",
    )
    p.add_argument("--json", action="store_true", help="print the written file's sidecar (JSON)")
    p.add_argument("--quiet", action="store_true", help="no progress on standard error")
    p.set_defaults(func=run_shape)

    c = sub.add_parser(
        "check-trajectory",
        help="check a robot trajectory file against the limits",
        description="Re-read a robot file and check it: time at the controller rate "
        "(limits.controller_rate_hz), the joint limits including jerk, first and last rows at "
        "rest, continuity, and the angle, velocity and acceleration columns consistent.",
    )
    c.add_argument("path", metavar="TRAJ.csv")
    c.add_argument("--config", metavar="FILE", help="YAML config (joint limits, controller rate)")
    c.set_defaults(func=run_check)


def _context(cfg: dict[str, Any], cast: str, model: Any = None) -> Any:
    from ..io import JointLimits
    from ..iteration import LoopContext, LoopSettings
    from ..shaping import ShapingSettings
    from ..sim import ArmParams, RodParams

    limits = JointLimits.from_config(cfg["limits"])
    shaping = ShapingSettings.from_config(
        cfg["shaping"],
        terminal_key="robot_terminal",
        grid_dt_s=1.0 / limits.controller_rate_hz,
        design=cfg["shaping"]["robot_design"],
    )
    if shaping.design.terminal == "paper":
        raise ConfigError(
            "shaping.robot_terminal: 'paper' leaves the wrist moving after the correction, so the "
            "file would not end at rest; use velocity or velocity+acceleration"
        )
    return LoopContext(
        model=model if model is not None else RodParams.from_config(cfg["rod"]),
        arm=ArmParams.from_config(cfg["arm"]),
        limits=limits,
        settings=LoopSettings.from_config(cfg["loop"]),
        shaping=shaping,
        window_s=float(cfg["analysis"]["window_s"]),
        dt_s=1.0 / limits.controller_rate_hz,
        cast=cast,
    )


def _provenance(cfg: dict[str, Any], args: argparse.Namespace) -> dict[str, Any]:
    return {
        "kind": "flycast.robot_trajectory",
        "package_version": __version__,
        "config_hash": config_hash(cfg),
        "config_file": args.config,
        "cast": args.cast,
        "iteration": int(args.iteration),
        "update": cfg["loop"]["update"],
        # the file's angle convention (write_trajectory_csv states it from this)
        "angle_reading": cfg["arm"]["angle_reading"],
    }


def _commanded(cfg: dict[str, Any], args: argparse.Namespace, dt: float) -> Any:
    """Iteration 0's file: the cast preset sampled at the controller rate, or the lab's own."""
    from ..iteration import Design
    from ..shaping import sample_trajectory
    from ..sim import SampledTrajectory, cast_from_config

    if args.trajectory:
        from ..io import JointLimits, read_commanded_trajectory

        limits = JointLimits.from_config(cfg["limits"])
        t, q, qd, qdd, _ = read_commanded_trajectory(args.trajectory, limits, _convention(cfg))
        traj = SampledTrajectory(t, q, qd, qdd, name=f"{args.cast}_iter0", source=args.trajectory)
        source = {"kind": "file", "path": args.trajectory}
    else:
        traj = sample_trajectory(cast_from_config(cfg, args.cast), dt, name=f"{args.cast}_iter0")
        source = {"kind": "preset", "cast": args.cast}
    record = {
        "update": cfg["loop"]["update"],
        "iteration": 0,
        "kind": "commanded",
        "source": source,
    }
    return Design(traj, record)


def _convention(cfg: dict[str, Any]) -> Any:
    """The angle convention (``link`` or ``joint``) of the configured arm reading."""
    from ..io import CONVENTION_OF_READING
    from ..sim import ArmParams

    return CONVENTION_OF_READING[ArmParams.from_config(cfg["arm"]).angle_reading]


def _takes(args: argparse.Namespace) -> list[Any]:
    """The takes' files and what each is (its cast, iteration and purpose)."""
    from ..io import read_trials_sheet
    from ..iteration import TakeFiles
    from ..run import take_metadata

    sheet = read_trials_sheet(args.sheet) if args.sheet else {}
    tracks = {Path(t).stem: t for t in args.tracks}
    out = []
    for a in args.takes:
        name = Path(a).stem
        if name not in tracks:
            raise ConfigError(
                f"{a}: no track given for take {name!r} (--tracks .../{name}.parquet)"
            )
        m = take_metadata(name, sheet, args.sheet or "")
        if m.cast != args.cast:
            continue
        out.append(TakeFiles(name, m.iteration, m.purpose, a, tracks[name]))
    return out


def run_shape(args: argparse.Namespace) -> int:
    """``flycast shape``: one step of the loop (module docstring)."""
    from ..iteration import (
        UPDATES,
        load_history,
        loop_step,
        make_update,
        write_iteration,
        write_refused,
    )

    cfg = load_config(args.config)
    out = Path(args.output)
    k = int(args.iteration)
    if k < 0:
        raise ConfigError(f"--iteration must be >= 0, got {k}")
    probes = UPDATES[cfg["loop"]["update"]].probes
    prov = _provenance(cfg, args)
    excluded: dict[str, str] = {}
    extra: dict[str, Any] = {}
    try:
        if args.simulate:
            ctx, design, extra = _simulated_loop(cfg, args, k)
        else:
            ctx = _context(cfg, args.cast)
            if k == 0:
                design = _commanded(cfg, args, ctx.dt_s)
            else:
                if len(args.history) != k:
                    raise ConfigError(f"--history needs the {k} files of iterations 0 ... {k - 1}")
                history, excluded = load_history(args.history, _takes(args), ctx)
                update = make_update(ctx.settings.update, ctx)
                design = loop_step(history, update, ctx)
                design.record["takes_excluded"] = excluded
                design.record["takes_used"] = {
                    str(it.k): [tk.name for tk in it.takes] for it in history
                }
        written = write_iteration(out, design, probes=probes, ctx=ctx, provenance={**prov, **extra})
    except FlycastError as exc:
        # a step short of takes says which it left out and why (a take's own fault, such
        # as an edited analysis, is otherwise hidden behind "needs at least one take")
        reason = _with_excluded(str(exc), excluded)
        if not args.record_refusal:
            if reason == str(exc):
                raise
            raise type(exc)(reason) from None
        # the takes the step left out, so that the tables list them and the plan replaces them
        write_refused(
            out, reason, probes=probes, provenance={**prov, "loop": {"takes_excluded": excluded}}
        )
        print(f"flycast shape: refused: {out}: {reason}", file=sys.stderr)
        return 0
    if args.json:
        # the main file's sidecar as written: its provenance, the loop's record, the checks
        sys.stdout.write(written[0].with_suffix(".json").read_text(encoding="utf-8"))
    else:
        print(_summary_line(written[0], design))
    return 0


def _with_excluded(message: str, excluded: dict[str, str]) -> str:
    """``message`` and, when the step left takes out, each one's reason."""
    if not excluded:
        return message
    return f"{message} (left out: {'; '.join(excluded.values())})"


def _simulated_loop(
    cfg: dict[str, Any], args: argparse.Namespace, k: int
) -> tuple[Any, Any, dict[str, Any]]:
    """``--simulate``: the loop on the configured rod, to the file of iteration k."""
    from ..iteration import SimulatorPlant, iterate, make_update, perturbed_model
    from ..shaping import sample_trajectory
    from ..sim import RodParams, cast_from_config

    rod = RodParams.from_config(cfg["rod"])
    st = cfg["studies"]
    ctx = _context(cfg, args.cast, model=perturbed_model(rod, st["twin_model_error_pct"]))
    if k == 0:
        return ctx, _commanded(cfg, args, ctx.dt_s), {}
    plant = SimulatorPlant(
        rod, ctx.arm, dt_s=ctx.dt_s, window_s=ctx.window_s, after_end_s=2.5,
        sysid_method="free", x0_source="measured",
    )  # fmt: skip
    start = sample_trajectory(cast_from_config(cfg, args.cast), ctx.dt_s, name=f"{args.cast}_iter0")
    from ._progress import progress_bar

    with progress_bar("loop on the simulator", quiet=args.quiet, unit="iteration") as progress:
        res = iterate(
            plant, make_update(ctx.settings.update, ctx), ctx, start, k - 1,
            on_step=lambda it: progress(it.k + 1, k),
        )  # fmt: skip
    if res.next_design is None:
        raise FlycastError(f"the simulated loop stopped: {res.stopped}")
    design = res.next_design
    check = plant.play(design.trajectory, name=f"{args.cast}_iter{k}_check", purpose="repeat")
    p0 = res.history[0].peak_to_peak()[0]
    extra = {
        "simulated": {
            "what": "the file played on the configured rod (the simulator as the lab); the twin "
            "started from the rod off by studies.twin_model_error_pct",
            "nominal_peak_to_peak_m": p0,
            "file_peak_to_peak_m": check.peak_to_peak_m,
            "file_reduction": 1.0 - check.peak_to_peak_m / p0,
            "takes_played": res.takes,
        }
    }
    return ctx, design, extra


def _summary_line(out: Path, design: Any) -> str:
    traj = design.trajectory
    rec = design.record
    msg = f"{out}: {traj.t.size} rows, {traj.t[-1]:.3f} s, iteration {rec.get('iteration')}"
    if rec.get("kind") in ("design", "step_back"):
        msg += f" ({rec['kind']} from iteration {rec['base_iteration']})"
    return msg


def run_check(args: argparse.Namespace) -> int:
    """``flycast check-trajectory``: 0 and "OK", or 1 and the problems (row and joint).

    The rate is the config's ``limits.controller_rate_hz``; a sidecar that
    states another rate (or another angle convention than the config's
    ``arm.angle_reading``) is refused, naming both.
    """
    from ..io import JointLimits, check_trajectory, read_trajectory_csv, require_stated_format

    cfg = load_config(args.config)
    limits = JointLimits.from_config(cfg["limits"])
    rate = limits.controller_rate_hz
    traj = read_trajectory_csv(args.path)
    require_stated_format(traj, args.path, rate_hz=rate, angle_convention=_convention(cfg))
    t, q, qd, qdd, _ = traj
    problems = check_trajectory(t, q, qd, qdd, limits, rate)
    if problems:
        for line in problems:
            print(f"{args.path}: {line}", file=sys.stderr)
        return 1
    v_end, a_end = (float(np.rad2deg(np.abs(a[-1]).max())) for a in (qd, qdd))
    stated = traj.angle_convention
    print(
        f"{args.path}: OK ({t.size} rows at {rate:g} Hz, "
        f"{stated + ' angles' if stated else 'convention not stated'}; last row max |velocity| "
        f"{v_end:.3g} deg/s, |acceleration| {a_end:.3g} deg/s^2)"
    )
    return 0
