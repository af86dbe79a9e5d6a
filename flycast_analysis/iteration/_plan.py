"""The plan of takes: their names, the file each plays, and what to record next.

A take is named after what it is, so that a lab saves it under the name the
plan gives and needs no sheet row:

* ``{cast}_iter{k}_{n}``: repeat n of iteration k's file
  ``results/trajectories/{cast}_iter{k}.csv`` (k = 0: the commanded cast);
* ``{cast}_iter{k}_probe_slow`` / ``{cast}_iter{k}_probe_fast``: that file
  played 1 + b / 1 - b times as fast (``{cast}_iter{k}_probe_slow.csv``, ...);
  a replacement after a refused take adds ``_2``, ``_3``, ...;
* ``{cast}_before_{name}``: a take of the commanded cast (iteration 0), the
  name a lab starts with; ``{cast}_after_{name}``: a take of iteration 1.

Any other label after ``{cast}_iter{k}_`` is a repeat of iteration k.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from ._probes import PROBES

#: The folder of the loop's robot files (project-relative).
TRAJECTORY_DIR = "results/trajectories"
_ITER_RE = re.compile(r"^(?P<cast>[A-Za-z0-9-]+)_iter(?P<k>\d{1,4})_(?P<label>[A-Za-z0-9_-]+)$")
_LEGACY_RE = re.compile(
    r"^(?P<cast>[A-Za-z0-9-]+)_(?P<cond>before|after)_(?P<label>[A-Za-z0-9_-]+)$"
)
#: The columns of ``results/tables/next_trials.csv``.
PLAN_COLUMNS: tuple[str, ...] = ("take", "cast", "iteration", "trajectory", "purpose")


@dataclass(frozen=True)
class TakeName:
    """What a take's name says: its cast, its iteration and its purpose."""

    cast: str
    iteration: int
    purpose: str


def parse_take_name(name: str) -> TakeName | None:
    """The cast, iteration and purpose a take's name gives, or None (not a plan name)."""
    m = _ITER_RE.match(name)
    if m:
        label = m["label"]
        purpose = next(
            (p for p in PROBES if label == p or re.fullmatch(rf"{p}_\d+", label)), "repeat"
        )
        return TakeName(m["cast"], int(m["k"]), purpose)
    m = _LEGACY_RE.match(name)
    if m:
        return TakeName(m["cast"], 0 if m["cond"] == "before" else 1, "repeat")
    return None


def trajectory_path(cast: str, k: int, purpose: str = "repeat") -> str:
    """The project-relative robot file a take of ``purpose`` in iteration ``k`` plays."""
    suffix = "" if purpose == "repeat" else f"_{purpose}"
    return f"{TRAJECTORY_DIR}/{cast}_iter{k}{suffix}.csv"


@dataclass(frozen=True)
class PlannedTake:
    """One row of ``next_trials.csv``: a take to record, and the file to play for it."""

    take: str
    cast: str
    iteration: int
    trajectory: str
    purpose: str

    def to_row(self) -> dict[str, str | int]:
        return {
            "take": self.take,
            "cast": self.cast,
            "iteration": self.iteration,
            "trajectory": self.trajectory,
            "purpose": self.purpose,
        }


def iteration_takes(
    cast: str,
    k: int,
    repeats: int,
    probes: Sequence[str],
    *,
    have: Iterable[str] = (),
    accepted: Iterable[str] | None = None,
) -> list[PlannedTake]:
    """The takes iteration ``k`` still needs: ``repeats`` accepted repeats and one of each probe.

    ``have`` are the names already recorded (never planned again); ``accepted``
    those of them the analysis accepted (default: all of ``have``). A refused
    take is replaced by the next free name.
    """
    have = set(have)
    ok = set(have if accepted is None else accepted)
    parsed = {n: parse_take_name(n) for n in have}
    mine = {n: p for n, p in parsed.items() if p and p.cast == cast and p.iteration == k}
    rows: list[PlannedTake] = []
    n_ok = sum(1 for n, p in mine.items() if p.purpose == "repeat" and n in ok)
    i = 1
    while n_ok < repeats:
        name = f"{cast}_iter{k}_{i}"
        if name not in have:
            rows.append(PlannedTake(name, cast, k, trajectory_path(cast, k), "repeat"))
            n_ok += 1
        i += 1
    for probe in probes:
        if any(p.purpose == probe and n in ok for n, p in mine.items()):
            continue
        j, name = 1, f"{cast}_iter{k}_{probe}"
        while name in have:
            j += 1
            name = f"{cast}_iter{k}_{probe}_{j}"
        rows.append(PlannedTake(name, cast, k, trajectory_path(cast, k, probe), probe))
    return rows
