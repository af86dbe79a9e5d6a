"""The loop engine: measure -> judge -> update or step back, written once for every plant.

:func:`judge` reads the history's measured peak-to-peaks (the repeats of each
iteration's file; probes are kept apart) and says which iterations are
accepted: an iteration is refused when it measures more than
``loop.worse_by_points`` points (percent of iteration 0's peak-to-peak) above
the best iteration before it. :func:`loop_step` makes the next file:

* from iteration 0 alone, the update's first design;
* after an accepted iteration, the update's design from the *best* iteration
  measured so far (never from a worse one);
* after a refused one, a step back: the next file is the best iteration plus
  ``loop.step_back`` of the refused step (its square after two refusals, ...),
  instead of compounding the error.

:func:`iterate` runs the whole loop on a plant (the simulator playing the lab,
:class:`~._plants.SimulatorPlant`): play every take the plan lists, record
them, step, repeat. The lab's own loop is the same :func:`loop_step`, one
workflow run per iteration, with the takes measured by the analysis.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol

from ..errors import FlycastError
from ..sim import JointTrajectory
from ._history import Design, Iteration, LoopContext
from ._take import Take

Acceptance = Literal["never_worse", "all"]
#: Verdict of an iteration: "nominal" (iteration 0), "accepted", "refused", or
#: "unmeasured" (no repeat measured yet).
Status = Literal["nominal", "accepted", "refused", "unmeasured"]


class Update(Protocol):
    """An update rule (:mod:`._updates`): how the next file is designed from the history."""

    name: str
    probes: tuple[str, ...]

    def design(self, history: Sequence[Iteration], base: int) -> Design: ...

    def blend(
        self, history: Sequence[Iteration], base: int, last: int, fraction: float
    ) -> Design: ...


@dataclass(frozen=True)
class Verdict:
    """What the engine concluded about one iteration.

    Attributes
    ----------
    k : int
    status : str
        One of "nominal", "accepted", "refused", "unmeasured".
    mean_m, sd_m : float
        Mean and sample sd of the repeats' peak-to-peak [m] (NaN when unmeasured / one take).
    n : int
        Repeats measured.
    reduction_pct : float
        1 - mean / iteration 0's mean [%].
    points_above_best : float
        How far above the best iteration before it, in points of iteration 0 [%].
    why : str
    """

    k: int
    status: Status
    mean_m: float
    sd_m: float
    n: int
    reduction_pct: float
    points_above_best: float
    why: str = ""

    def to_dict(self) -> dict[str, Any]:
        def num(v: float) -> float | None:
            return float(v) if math.isfinite(v) else None

        return {
            "iteration": self.k,
            "status": self.status,
            "mean_m": num(self.mean_m),
            "sd_m": num(self.sd_m),
            "n": self.n,
            "reduction_pct": num(self.reduction_pct),
            "points_above_best": num(self.points_above_best),
            "why": self.why,
        }


def judge_values(
    values: Sequence[tuple[int, Sequence[float]]],
    worse_by_points: float,
    acceptance: Acceptance = "never_worse",
) -> list[Verdict]:
    """Each iteration's verdict from its repeats' peak-to-peaks ``(k, [p2p ...])`` [m].

    The first entry is iteration 0 (the nominal); an iteration is refused when
    its mean exceeds the best accepted one before it by more than
    ``worse_by_points`` points of iteration 0's mean (``acceptance="all"``
    accepts every one).
    """
    out: list[Verdict] = []
    p0 = math.nan
    best = math.nan
    for i, (k, vals) in enumerate(values):
        v = [float(x) for x in vals if math.isfinite(float(x))]
        n = len(v)
        mean = sum(v) / n if n else math.nan
        sd = math.sqrt(sum((x - mean) ** 2 for x in v) / (n - 1)) if n > 1 else math.nan
        if i == 0:
            p0 = best = mean
            out.append(Verdict(k, "nominal", mean, sd, n, 0.0, 0.0))
            continue
        ok0 = math.isfinite(p0) and p0 > 0 and math.isfinite(mean)
        red = 100.0 * (1.0 - mean / p0) if ok0 else math.nan
        above = 100.0 * (mean - best) / p0 if ok0 else math.nan
        if n == 0:
            out.append(Verdict(k, "unmeasured", mean, sd, n, red, above, "no repeat measured"))
            continue
        if acceptance == "never_worse" and above > worse_by_points:
            why = (
                f"measures {above:.1f} points above the best so far ({best:.4g} m), more than "
                f"loop.worse_by_points = {worse_by_points:g}"
            )
            out.append(Verdict(k, "refused", mean, sd, n, red, above, why))
            continue
        out.append(Verdict(k, "accepted", mean, sd, n, red, above))
        best = min(best, mean) if math.isfinite(best) else mean
    return out


def judge(
    history: Sequence[Iteration], worse_by_points: float, acceptance: Acceptance = "never_worse"
) -> list[Verdict]:
    """Each iteration's verdict (module docstring; :func:`judge_values` on the repeats)."""
    values = [(it.k, [tk.peak_to_peak_m for tk in it.repeats]) for it in history]
    return judge_values(values, worse_by_points, acceptance)


def best_iteration(verdicts: Sequence[Verdict]) -> int:
    """The accepted (or nominal) iteration with the least mean peak-to-peak."""
    ok = [v for v in verdicts if v.status in ("nominal", "accepted") and math.isfinite(v.mean_m)]
    if not ok:
        return 0
    return min(ok, key=lambda v: (v.mean_m, v.k)).k


def loop_step(
    history: Sequence[Iteration],
    update: Update,
    ctx: LoopContext,
    *,
    acceptance: Acceptance = "never_worse",
) -> Design:
    """The next file after ``history`` (module docstring); its record says how it was made.

    Raises
    ------
    LoopError
        The update cannot design (a refused calibration, a missing take, ...).
    """
    s = ctx.settings
    verdicts = judge(history, s.worse_by_points, acceptance)
    base = best_iteration(verdicts) if acceptance == "never_worse" else len(history) - 1
    last = verdicts[-1]
    refused = 0
    for v in reversed(verdicts):
        if v.status != "refused":
            break
        refused += 1
    if refused:
        fraction = s.step_back**refused
        design = update.blend(history, base, last.k, fraction)
        kind = "step_back"
        why = (
            f"iteration {last.k} {last.why}: this file is iteration {base} plus "
            f"{fraction:g} of iteration {last.k}'s step"
        )
    else:
        design = update.design(history, base)
        fraction = 1.0
        kind = "design"
        why = f"designed from iteration {base}" + (
            " (the best so far)" if acceptance == "never_worse" else ""
        )
    record = {
        "update": update.name,
        "iteration": len(history),
        "kind": kind,
        "base_iteration": base,
        "step_fraction": fraction,
        "why": why,
        "verdicts": [v.to_dict() for v in verdicts],
        **design.record,
    }
    return Design(design.trajectory, record, design.details)


# ------------------------------------------------------------ the whole loop
#: One take to play: (trajectory, take name, purpose).
TakeRequest = tuple[JointTrajectory, str, str]


class Plant(Protocol):
    """Plays robot files and returns what was measured (the simulator playing the lab).

    A plant that can play several takes at once (the simulator: one batch of
    casts) also has ``play_many([(trajectory, name, purpose), ...])``, returning
    for each take its :class:`Take` or the :class:`~flycast_analysis.errors.FlycastError`
    that measuring it raised; :func:`play_iteration` and :func:`iterate_many`
    then play all the takes they need in one call.
    """

    def play(self, trajectory: JointTrajectory, *, name: str, purpose: str) -> Take: ...


@dataclass
class LoopResult:
    """Every iteration of a loop run on a plant, and why it stopped.

    Attributes
    ----------
    history : list of Iteration
        Iterations 0 ... n, each with its takes and record.
    next_design : Design or None
        The file the loop would play next (None if it stopped on an error).
    stopped : str or None
        Why the loop ended before ``n_max`` (an update that could not design).
    """

    history: list[Iteration] = field(default_factory=list)
    next_design: Design | None = None
    stopped: str | None = None

    def verdicts(
        self, worse_by_points: float, acceptance: Acceptance = "never_worse"
    ) -> list[Verdict]:
        return judge(self.history, worse_by_points, acceptance)

    @property
    def takes(self) -> int:
        """Takes played in all."""
        return sum(len(it.takes) for it in self.history)


def iteration_requests(
    k: int, trajectory: JointTrajectory, update: Update, ctx: LoopContext
) -> list[TakeRequest]:
    """Iteration k's takes as the plan lists them (repeats, then the update's probes)."""
    from ._plan import iteration_takes

    requests = []
    for row in iteration_takes(ctx.cast, k, ctx.settings.repeats, update.probes):
        traj = trajectory
        if row.purpose != "repeat":
            from ._probes import probe_scale, time_scaled

            traj = time_scaled(
                trajectory, probe_scale(row.purpose, ctx.settings.twin.band), ctx.dt_s
            )
        requests.append((traj, row.take, row.purpose))
    return requests


def _play_groups(
    plant: Plant, groups: Sequence[Sequence[TakeRequest]]
) -> list[list[Take | FlycastError]]:
    """Each group's takes (or their errors): all in one call where the plant plays many at once.

    One take at a time, a group stops at its first take that cannot be measured.
    """
    play_many = getattr(plant, "play_many", None)
    if play_many is not None:
        flat = list(play_many([req for group in groups for req in group]))
        out, at = [], 0
        for group in groups:
            out.append(flat[at : at + len(group)])
            at += len(group)
        return out
    played = []
    for group in groups:
        takes: list[Take | FlycastError] = []
        for tr, name, purpose in group:
            try:
                takes.append(plant.play(tr, name=name, purpose=purpose))
            except FlycastError as exc:
                takes.append(exc)
                break
        played.append(takes)
    return played


def _iteration(
    k: int,
    trajectory: JointTrajectory,
    played: Sequence[Take | FlycastError],
    design: Design | None,
) -> Iteration:
    """Iteration k from its played takes; the first take that failed raises its error."""
    for tk in played:
        if isinstance(tk, FlycastError):
            raise tk
    record = design.record if design is not None else {}
    details = design.details if design is not None else None
    return Iteration(k, trajectory, tuple(played), record, details)  # type: ignore[arg-type]


def play_iteration(
    plant: Plant,
    k: int,
    trajectory: JointTrajectory,
    update: Update,
    ctx: LoopContext,
    design: Design | None = None,
) -> Iteration:
    """Play iteration k's takes (the plan: repeats, then the update's probes) on the plant."""
    played = _play_groups(plant, [iteration_requests(k, trajectory, update, ctx)])[0]
    return _iteration(k, trajectory, played, design)


@dataclass(frozen=True)
class LoopRun:
    """One loop of :func:`iterate_many`: what :func:`iterate` takes besides the plant.

    Attributes
    ----------
    update : Update
    ctx : LoopContext
    start : JointTrajectory
        Iteration 0's file.
    acceptance : str
        "never_worse" or "all" (:func:`loop_step`).
    first : Iteration, optional
        Iteration 0, already played.
    on_step : callable, optional
        Called with each iteration once it is measured.
    """

    update: Update
    ctx: LoopContext
    start: JointTrajectory
    acceptance: Acceptance = "never_worse"
    first: Iteration | None = None
    on_step: Callable[[Iteration], None] | None = None


def iterate(
    plant: Plant,
    update: Update,
    ctx: LoopContext,
    start: JointTrajectory,
    n_max: int,
    *,
    acceptance: Acceptance = "never_worse",
    first: Iteration | None = None,
    on_failure: Literal["raise", "stop"] = "stop",
    on_step: Callable[[Iteration], None] | None = None,
) -> LoopResult:
    """Run the loop on ``plant`` for iterations 0 ... ``n_max`` (module docstring).

    Iteration 0 plays ``start`` (or is ``first``, already played); each later
    iteration plays the file :func:`loop_step` designed from the ones before.
    An update that cannot design, or a take that cannot be measured, stops the
    loop (``stopped`` says why, the history so far is kept) or, with
    ``on_failure="raise"``, raises the error with the iteration in its message.
    """
    run = LoopRun(update, ctx, start, acceptance, first, on_step)
    return iterate_many(plant, [run], n_max, on_failure=on_failure)[0]


def iterate_many(
    plant: Plant,
    runs: Sequence[LoopRun],
    n_max: int,
    *,
    on_failure: Literal["raise", "stop"] = "stop",
    design_after_last: bool = True,
) -> list[LoopResult]:
    """Run several loops in step on one plant: :func:`iterate` for each, the takes played together.

    Each loop is exactly the loop :func:`iterate` runs (its own update,
    context, acceptance and stop); iteration k's takes of every loop still
    running are played in one call (on the simulator, one batch of casts), so
    a study of many loops (a sweep's cells, a study's casts) simulates many
    casts at once instead of one after another. ``on_failure="raise"`` raises
    the first loop's error.

    ``design_after_last`` False ends each loop at iteration n_max's
    measurement: no file is designed from it (``next_design`` stays None),
    and a plant that can measure without identifying the model
    (``without_identification()``) does so for that iteration, whose model
    nothing would use. For a study that reads only the last peak-to-peak (the
    sweep), this leaves its numbers as they are and its failures those of
    iterations up to n_max.
    """
    outs = [LoopResult() for _ in runs]
    trajs: list[JointTrajectory] = [run.start for run in runs]
    designs: list[Design | None] = [None] * len(runs)
    active = list(range(len(runs)))
    last_plant = plant
    if not design_after_last and hasattr(plant, "without_identification"):
        last_plant = plant.without_identification()
    for k in range(int(n_max) + 1):
        ends = k == n_max and not design_after_last
        to_play = [i for i in active if not (k == 0 and runs[i].first is not None)]
        groups = [iteration_requests(k, trajs[i], runs[i].update, runs[i].ctx) for i in to_play]
        played = dict(
            zip(to_play, _play_groups(last_plant if ends else plant, groups), strict=True)
        )
        running = []
        for i in active:
            run, out = runs[i], outs[i]
            try:
                if k == 0 and run.first is not None:
                    it = run.first
                else:
                    it = _iteration(k, trajs[i], played[i], designs[i])
                out.history.append(it)
                if run.on_step is not None:
                    run.on_step(it)
                if ends:
                    continue
                nxt = loop_step(out.history, run.update, run.ctx, acceptance=run.acceptance)
            except FlycastError as exc:
                designing = len(out.history) > k  # played; the next file failed
                msg = (
                    f"designing iteration {k + 1}: {exc}" if designing else f"iteration {k}: {exc}"
                )
                if on_failure == "raise":
                    raise type(exc)(msg) from None
                out.stopped = msg
                continue
            if k == n_max:
                out.next_design = nxt
            trajs[i], designs[i] = nxt.trajectory, nxt
            running.append(i)
        active = running
    return outs
