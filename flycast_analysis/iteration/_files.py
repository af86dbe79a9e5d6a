"""The loop's files: each iteration's robot file and probes on disk, and its history read back.

An iteration's robot files are ``results/trajectories/{cast}_iter{k}.csv`` and,
for an update with probes, ``..._probe_slow.csv`` and ``..._probe_fast.csv``
(the file played 1 + b / 1 - b times slower), each with its JSON sidecar. The
main file's sidecar carries the step's record under ``loop`` (how the file was
made: the update, its base, its coefficients, the verdict on every iteration
before it), so the next step restores the loop's state from the files, and a
run needs no other state.

A step the loop refuses (a calibration that does not fit, missing takes) still
leaves its outputs, so the run goes on and the report says why: the sidecar has
``"status": "refused"`` and the reason, and the CSV holds one comment line
that every reader refuses (:func:`flycast_analysis.io.read_trajectory_csv`).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import FlycastError, LoopError, TakeError
from ..io import read_trajectory_csv, write_text_atomic, write_trajectory_csv
from ..sim import JointTrajectory, SampledTrajectory
from ._history import Design, Iteration, LoopContext
from ._probes import probe_scale, time_scaled
from ._take import Take, take_from_analysis

#: First line of the CSV of a refused step (readers refuse it by this mark).
REFUSED_MARK = "# refused:"


@dataclass(frozen=True)
class TakeFiles:
    """A take's files and what it is: its analysis JSON, its track, its iteration and purpose."""

    name: str
    iteration: int
    purpose: str
    analysis: str
    track: str


def probe_path(path: str | Path, purpose: str) -> Path:
    """The probe file beside an iteration's file ``path``."""
    p = Path(path)
    return p.with_name(f"{p.stem}_{purpose}{p.suffix}")


def write_iteration(
    path: str | Path,
    design: Design,
    *,
    probes: Sequence[str],
    ctx: LoopContext,
    provenance: Mapping[str, Any],
    start: tuple[Any, Any, Any] | None = None,
) -> list[Path]:
    """Write an iteration's file and its probes (each checked against the limits first).

    Every file is checked before any is written, so either all of them are
    written or none (a :class:`~flycast_analysis.errors.TrajectoryError` names
    the file, row, joint and value).
    """
    main = design.trajectory
    out = [(Path(path), main, "repeat")]
    for purpose in probes:
        c = probe_scale(purpose, ctx.settings.twin.band)
        out.append((probe_path(path, purpose), time_scaled(main, c, ctx.dt_s), purpose))
    from ..io import check_trajectory, round_as_written

    r = round_as_written
    for p, traj, _ in out:
        problems = check_trajectory(
            r(traj.t), r(traj.q), r(traj.qd), r(traj.qdd), ctx.limits,
            ctx.limits.controller_rate_hz, start=start,
        )  # fmt: skip
        if problems:
            raise LoopError(f"{p}: the designed file breaks a check: {problems[0]}")
    written = []
    for p, traj, purpose in out:
        side = {
            **provenance,
            "cast": ctx.cast,
            "iteration": design.record.get("iteration", provenance.get("iteration")),
            "purpose": purpose,
            "status": "ok",
            **({"loop": design.record} if purpose == "repeat" else {"probe_of": Path(path).name}),
        }
        if purpose != "repeat":
            side["time_scale"] = probe_scale(purpose, ctx.settings.twin.band)
        written.append(
            write_trajectory_csv(
                p, traj.t, traj.q, traj.qd, traj.qdd, side, ctx.limits, start=start
            )
        )
    return written


def write_refused(
    path: str | Path, reason: str, *, probes: Sequence[str], provenance: Mapping[str, Any]
) -> None:
    """A refused step's outputs: sidecars saying why, CSVs every reader refuses (module doc)."""
    for p, purpose in [(Path(path), "repeat")] + [(probe_path(path, pr), pr) for pr in probes]:
        side = {**provenance, "purpose": purpose, "status": "refused", "refused": reason}
        write_text_atomic(p.with_suffix(".json"), json.dumps(side, indent=2, sort_keys=True) + "\n")
        write_text_atomic(p, f"{REFUSED_MARK} {reason}\n")


def read_sidecar(path: str | Path) -> dict[str, Any]:
    """An iteration file's sidecar (``.json`` beside it); {} if it has none."""
    p = Path(path).with_suffix(".json")
    try:
        obj = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return {}
    except (OSError, ValueError) as exc:
        raise LoopError(f"{p}: not a readable sidecar: {exc}") from None
    return obj if isinstance(obj, dict) else {}


def read_iteration_file(path: str | Path) -> tuple[SampledTrajectory, dict[str, Any]]:
    """An iteration's robot file as played, and its sidecar; a refused step is a LoopError."""
    side = read_sidecar(path)
    if side.get("status") == "refused":
        raise LoopError(f"{path}: this iteration was refused: {side.get('refused')}")
    t, q, qd, qdd, side = read_trajectory_csv(path)
    return SampledTrajectory(t, q, qd, qdd, name=Path(path).stem, source=str(path)), side


def _read_json(path: str) -> dict[str, Any]:
    try:
        obj = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise TakeError(f"{path}: not a readable take analysis: {exc}") from None
    if not isinstance(obj, dict):
        raise TakeError(f"{path}: a take analysis must be a JSON object")
    return obj


def load_take(tf: TakeFiles, trajectory: JointTrajectory, ctx: LoopContext) -> Take:
    """One take from its analysis and track (a refused analysis is a TakeError)."""
    from ..analysis import read_track_parquet

    a = _read_json(tf.analysis)
    if a.get("status") == "rejected":
        raise TakeError(f"{tf.name}: the analysis refused this take: {a.get('error')}")
    track, _ = read_track_parquet(tf.track)
    cols = {c: track[c].to_numpy() for c in track.columns}
    return take_from_analysis(
        a, cols, purpose=tf.purpose, trajectory=trajectory, arm=ctx.arm, source=tf.name
    )


def load_history(
    files: Sequence[str | Path],
    takes: Sequence[TakeFiles],
    ctx: LoopContext,
) -> tuple[list[Iteration], dict[str, str]]:
    """The loop's history from its files: iteration j's file ``files[j]`` and its takes.

    Returns the history and the takes left out, each with the reason (a refused
    analysis, a handle that does not follow its file, a bad field).

    Raises
    ------
    LoopError
        An iteration's file was refused, or cannot be read.
    """
    history: list[Iteration] = []
    excluded: dict[str, str] = {}
    for j, f in enumerate(files):
        traj, side = read_iteration_file(f)
        loaded = []
        for tf in sorted((t for t in takes if t.iteration == j), key=lambda t: t.name):
            played: JointTrajectory = traj
            if tf.purpose != "repeat":
                played = time_scaled(
                    traj, probe_scale(tf.purpose, ctx.settings.twin.band), ctx.dt_s
                )
            try:
                loaded.append(load_take(tf, played, ctx))
            except FlycastError as exc:
                excluded[tf.name] = str(exc)
        history.append(Iteration(j, traj, tuple(loaded), side.get("loop", {})))
    return history, excluded
