"""Where each cast's loop stands, as the result tables and the loop's files say.

The report reads the loop from what the workflow wrote, never from a second
copy of the engine: the per-iteration means and verdicts from
``peak_to_peak_summary.csv``, the takes from ``peak_to_peak.csv``, the takes
to record next from ``next_trials.csv``, and how each file was made from its
sidecar (``loop`` block; a step the loop refused has ``status: refused`` and
the reason). The best iteration is the engine's own rule
(:func:`flycast_analysis.iteration.best_iteration`) applied to the summary's
verdicts.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from ..iteration import Verdict, best_iteration, read_sidecar, trajectory_path

#: A loop file's stem: ``{cast}_iter{k}`` or a probe ``{cast}_iter{k}_probe_slow``.
_FILE_RE = re.compile(r"^(?P<cast>.+?)_iter(?P<k>\d+)(?:_(?P<purpose>probe_\w+))?$")

#: The summary's verdicts, as the engine's :class:`Verdict` spells them.
_JUDGED: dict[str, Literal["nominal", "accepted", "refused"]] = {
    "nominal": "nominal",
    "accepted": "accepted",
    "refused": "refused",
}

#: The casts of the paper, shown first in this order.
PAPER_CASTS: tuple[str, ...] = ("forward", "back")


def cast_order(casts: Sequence[str] | set[str]) -> list[str]:
    """The paper's casts first (forward, back), then any other in alphabetical order."""
    known = [c for c in PAPER_CASTS if c in casts]
    return known + sorted(c for c in casts if c not in PAPER_CASTS)


def loop_file(path: str | Path) -> tuple[str, int, str] | None:
    """(cast, iteration, purpose) of a loop file's name, or None (not a loop file)."""
    m = _FILE_RE.match(Path(path).stem)
    if m is None:
        return None
    return m["cast"], int(m["k"]), m["purpose"] or "repeat"


def number(text: Any) -> float:
    """A table cell as a float; NaN for an empty or unreadable cell."""
    if isinstance(text, int | float) and not isinstance(text, bool):
        return float(text)
    try:
        return float(text) if text not in (None, "") else math.nan
    except (TypeError, ValueError):
        return math.nan


@dataclass(frozen=True)
class IterationState:
    """One iteration of one cast, as the report shows it.

    Attributes
    ----------
    k : int
    status : str
        The summary's verdict (``nominal``, ``accepted``, ``refused``) for a
        measured iteration; ``to play`` for a designed file without takes yet;
        ``design refused`` for a step the loop refused (no file to play).
    n : int
        Repeats measured.
    mean_m, sd_m : float
        Mean and sample sd of the repeats' peak-to-peak [m] (NaN if none / one).
    reduction_pct : float
        Against iteration 0 [%] (NaN for iteration 0 and unmeasured ones).
    values_m : tuple of float
        The repeats' peak-to-peak [m], in take order.
    trajectory : str
        The iteration's robot file (project-relative).
    why : str
        Why a measured iteration was refused (from a later file's verdicts), or
        why a step was refused (its sidecar).
    sidecar : dict
        The file's sidecar ({} if absent).
    """

    k: int
    status: str
    n: int = 0
    mean_m: float = math.nan
    sd_m: float = math.nan
    reduction_pct: float = math.nan
    values_m: tuple[float, ...] = ()
    trajectory: str = ""
    why: str = ""
    sidecar: dict[str, Any] = field(default_factory=dict)

    @property
    def measured(self) -> bool:
        return self.n > 0 and math.isfinite(self.mean_m)


@dataclass(frozen=True)
class CastState:
    """One cast's loop: its iterations, the best so far, and what to play next.

    Attributes
    ----------
    cast : str
    iterations : tuple of IterationState
        By iteration, measured or designed.
    best : int or None
        The best measured iteration (None: nothing measured).
    next_file : str
        The robot file to play next ("" when nothing is left to record).
    next_iteration : int or None
        The iteration of ``next_file``.
    next_takes : tuple of dict
        The rows of ``next_trials.csv`` for this cast.
    refused_step : IterationState or None
        The step the loop refused (its file is not playable), if any.
    """

    cast: str
    iterations: tuple[IterationState, ...]
    best: int | None
    next_file: str
    next_iteration: int | None
    next_takes: tuple[dict[str, str], ...] = ()
    refused_step: IterationState | None = None

    def iteration(self, k: int | None) -> IterationState | None:
        return next((it for it in self.iterations if it.k == k), None)

    @property
    def nominal(self) -> IterationState | None:
        it = self.iteration(0)
        return it if it is not None and it.measured else None


def _verdict_reasons(sidecars: Mapping[int, Mapping[str, Any]]) -> dict[int, str]:
    """Why each measured iteration was refused, from the latest file's verdicts."""
    out: dict[int, str] = {}
    for k in sorted(sidecars):
        for v in (sidecars[k].get("loop") or {}).get("verdicts") or []:
            if isinstance(v, Mapping) and v.get("why"):
                out[int(v.get("iteration", -1))] = str(v["why"])
    return out


def loop_states(
    summary_rows: Sequence[Mapping[str, str]],
    peak_rows: Sequence[Mapping[str, str]],
    plan_rows: Sequence[Mapping[str, str]] | None,
    trajectories: Sequence[str | Path],
) -> list[CastState]:
    """Every cast's loop (module docstring), in the report's cast order.

    Parameters
    ----------
    summary_rows, peak_rows : sequence of mapping
        The rows of ``peak_to_peak_summary.csv`` and ``peak_to_peak.csv``.
    plan_rows : sequence of mapping or None
        The rows of ``next_trials.csv``; None when the report was given no plan
        (then the file to play next is the last designed file without takes).
    trajectories : sequence of path
        The loop's files (main files and probes; the sidecars beside them).
    """
    sidecars: dict[str, dict[int, dict[str, Any]]] = {}
    for p in trajectories:
        parsed = loop_file(p)
        if parsed is None or parsed[2] != "repeat":
            continue
        cast, k, _ = parsed
        sidecars.setdefault(cast, {})[k] = read_sidecar(p)
    values: dict[tuple[str, int], list[float]] = {}
    for r in peak_rows:
        if r.get("purpose", "repeat") == "repeat":
            v = number(r.get("peak_to_peak_m"))
            if math.isfinite(v):
                values.setdefault((r["cast"], int(r["iteration"])), []).append(v)
    casts = {r["cast"] for r in summary_rows} | set(sidecars) | {r["cast"] for r in plan_rows or ()}
    out = []
    for cast in cast_order(casts):
        sides = sidecars.get(cast, {})
        reasons = _verdict_reasons(sides)
        its: dict[int, IterationState] = {}
        for r in summary_rows:
            if r["cast"] != cast:
                continue
            k = int(r["iteration"])
            status = str(r.get("status") or "accepted")
            its[k] = IterationState(
                k,
                status,
                int(number(r.get("n")) if math.isfinite(number(r.get("n"))) else 0),
                number(r.get("mean_m")),
                number(r.get("sd_m")),
                number(r.get("reduction_pct")),
                tuple(values.get((cast, k), ())),
                str(r.get("trajectory") or trajectory_path(cast, k)),
                reasons.get(k, "") if status == "refused" else "",
                sides.get(k, {}),
            )
        refused = None
        for k, side in sorted(sides.items()):
            if side.get("status") == "refused":
                refused = IterationState(
                    k,
                    "design refused",
                    trajectory=trajectory_path(cast, k),
                    why=str(side.get("refused") or "no reason recorded"),
                    sidecar=side,
                )
                its[k] = refused
                break  # the loop stops at a refused step: later files are not made
            if k not in its:
                # the loop's own project-relative name, whatever folder the report was given
                its[k] = IterationState(
                    k, "to play", trajectory=trajectory_path(cast, k), sidecar=side
                )
        rows = tuple(r for r in plan_rows or () if r["cast"] == cast)
        verdicts = [
            Verdict(it.k, _JUDGED[it.status], it.mean_m, it.sd_m, it.n, it.reduction_pct, 0.0)
            for it in sorted(its.values(), key=lambda i: i.k)
            if it.measured and it.status in _JUDGED
        ]
        best = best_iteration(verdicts) if verdicts else None
        if plan_rows is not None:
            repeats = [r for r in rows if r.get("purpose") == "repeat"] or list(rows)
            next_file = repeats[0]["trajectory"] if repeats else ""
            next_k = int(repeats[0]["iteration"]) if repeats else None
        else:
            todo = [it for it in its.values() if it.status == "to play"]
            last = max(todo, key=lambda i: i.k) if todo else None
            next_file, next_k = (last.trajectory, last.k) if last else ("", None)
        out.append(
            CastState(
                cast,
                tuple(its[k] for k in sorted(its)),
                best,
                next_file,
                next_k,
                tuple(dict(r) for r in rows),
                refused,
            )
        )
    return out
