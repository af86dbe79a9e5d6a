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
class Plant(Protocol):
    """Plays robot files and returns what was measured (the simulator playing the lab)."""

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


def play_iteration(
    plant: Plant,
    k: int,
    trajectory: JointTrajectory,
    update: Update,
    ctx: LoopContext,
    design: Design | None = None,
) -> Iteration:
    """Play iteration k's takes (the plan: repeats, then the update's probes) on the plant."""
    from ._plan import iteration_takes

    takes = []
    for row in iteration_takes(ctx.cast, k, ctx.settings.repeats, update.probes):
        traj = trajectory
        if row.purpose != "repeat":
            from ._probes import probe_scale, time_scaled

            traj = time_scaled(
                trajectory, probe_scale(row.purpose, ctx.settings.twin.band), ctx.dt_s
            )
        takes.append(plant.play(traj, name=row.take, purpose=row.purpose))
    record = design.record if design is not None else {}
    details = design.details if design is not None else None
    return Iteration(k, trajectory, tuple(takes), record, details)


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
    out = LoopResult()
    traj: JointTrajectory = start
    design: Design | None = None
    for k in range(int(n_max) + 1):
        try:
            it = (
                first
                if (k == 0 and first is not None)
                else play_iteration(plant, k, traj, update, ctx, design)
            )
            out.history.append(it)
            if on_step is not None:
                on_step(it)
            nxt = loop_step(out.history, update, ctx, acceptance=acceptance)
        except FlycastError as exc:
            played = len(out.history) > k  # the failure is in designing the next file
            msg = f"designing iteration {k + 1}: {exc}" if played else f"iteration {k}: {exc}"
            if on_failure == "raise":
                raise type(exc)(msg) from None
            out.stopped = msg
            return out
        if k == n_max:
            out.next_design = nxt
        traj, design = nxt.trajectory, nxt
    return out
