"""The first page: the lab's question answered at a glance, beside the paper's Table 3.

Per cast: the peak-to-peak before and after shaping (mean ± sd over trials,
from ``results/tables/peak_to_peak_summary.csv``, so the page agrees with the
tables by construction) next to the paper's section 6.2 values; the identified
second-order model (ω_n, ζ) per cast and condition with its spread and fit
standard error; the trajectory written for the robot with its checks; the
trials rejected or flagged, with the reasons.
"""

from __future__ import annotations

import json
import math
import statistics
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ._model import Block, Table, Text, fixed, fmt
from ._tables import CONDITIONS

#: Columns of rejected.csv / peak_to_peak.csv that carry a data-quality note when present.
FLAG_COLUMNS: tuple[str, ...] = ("warning", "warnings", "flag", "flags")


@dataclass(frozen=True)
class PaperCast:
    """The paper's prototype results for one cast (section 6.2 and Table 3).

    Attributes
    ----------
    before_m, after_m : tuple of float
        Peak-to-peak per trial before and after shaping [m].
    printed_reduction : str
        The reduction as the paper prints it.
    source : str
        Where in the paper.
    """

    before_m: tuple[float, ...]
    after_m: tuple[float, ...]
    printed_reduction: str
    source: str

    def reduction(self) -> float:
        """1 - mean after / mean before, from the raw values [-]."""
        return 1.0 - statistics.fmean(self.after_m) / statistics.fmean(self.before_m)


#: Hakamata et al. (2026): Table 3 (forward, three trials each) and the text of
#: section 6.2 (back, one trial each). The back cast's 93.2 % is what the paper
#: prints; its raw values 1.22 -> 0.0768 m give 93.7 %.
PAPER_TABLE3: dict[str, PaperCast] = {
    "forward": PaperCast((1.10, 1.12, 1.27), (0.190, 0.178, 0.169), "≈ 85 %", "Table 3"),
    "back": PaperCast((1.22,), (0.0768,), "93.2 %", "section 6.2"),
}


def _f(text: str | None) -> float:
    try:
        return float(text) if text not in (None, "") else math.nan
    except ValueError:
        return math.nan


def mean_sd_cell(mean: float, sd: float, n: int, decimals: int = 3) -> str:
    """``2.629 ± 0.011 (n = 3)`` [m]; the sd is left out for one trial."""
    if n == 0 or not math.isfinite(mean):
        return "no trial"
    if n == 1 or not math.isfinite(sd):
        return f"{mean:.{decimals}f} (n = {n})"
    return f"{mean:.{decimals}f} ± {sd:.{decimals}f} (n = {n})"


def _paper_cell(values: Sequence[float]) -> str:
    m = statistics.fmean(values)
    if len(values) == 1:
        return f"{m:.3g} (n = 1)"
    return f"{m:.3g} ± {statistics.stdev(values):.2g} (n = {len(values)})"


def cast_order(casts: Sequence[str] | set[str]) -> list[str]:
    """The paper's casts first (forward, back), then any other in alphabetical order."""
    known = [c for c in PAPER_TABLE3 if c in casts]
    return known + sorted(c for c in casts if c not in PAPER_TABLE3)


def at_a_glance_table(
    summary_rows: Sequence[Mapping[str, str]], iterations: Mapping[str, str] | None = None
) -> Table:
    """Per cast: before, after and reduction, this run's row above the paper's.

    The cells of this run's rows are ``mean ± sd (n = N)`` in metres with 3
    decimals and the reduction with one decimal, straight from
    ``peak_to_peak_summary.csv``; :func:`parse_mean_sd_cell` reads them back.
    """
    rows = []
    for cast in cast_order({r["cast"] for r in summary_rows}):
        by = {r["condition"]: r for r in summary_rows if r["cast"] == cast}
        cells = [cast, f"this run{(iterations or {}).get(cast, '')}"]
        for cond in CONDITIONS:
            r = by.get(cond)
            cells.append(
                mean_sd_cell(_f(r["mean_m"]), _f(r["sd_m"]), int(r["n"])) if r else "no trial"
            )
        red = _f(by.get("after", {}).get("reduction_pct"))
        cells.append(f"{red:.1f} %" if math.isfinite(red) else "not measured")
        rows.append(tuple(cells))
        paper = PAPER_TABLE3.get(cast)
        if paper is not None:
            rows.append(
                (
                    cast,
                    f"paper, {paper.source}",
                    _paper_cell(paper.before_m),
                    _paper_cell(paper.after_m),
                    f"{100 * paper.reduction():.1f} % (printed {paper.printed_reduction})",
                )
            )
    return Table(
        "Peak-to-peak of the rod tip's residual vibration, before → after shaping",
        ("cast", "source", "before [m]", "after [m]", "reduction"),
        tuple(rows),
        "Peak-to-peak: the largest distance between two tip positions in the casting plane over "
        "W = analysis.window_s from the arm stop; mean ± sd over trials; reduction = "
        "1 − mean after / mean before from the unrounded values (results/tables/"
        "peak_to_peak_summary.csv). Paper: the prototype's Table 3 (forward, 3 trials) and "
        "section 6.2 (back, 1 trial); its reductions recomputed from its raw values.",
        key="at-a-glance",
    )


def parse_mean_sd_cell(cell: str) -> tuple[float, float | None, int]:
    """Inverse of :func:`mean_sd_cell`: (mean, sd or None, n)."""
    head, _, tail = cell.partition(" (n = ")
    n = int(tail.rstrip(")"))
    mean_text, _, sd_text = head.partition(" ± ")
    return float(mean_text), (float(sd_text) if sd_text else None), n


def _modal(rec: Mapping[str, Any]) -> tuple[float, float, float, float]:
    from ._figures import modal_values

    return modal_values(rec)


def model_table(records: Sequence[Mapping[str, Any]]) -> Table | None:
    """ω_n and ζ per cast and condition: mean ± sd over trials, and the mean fit se."""
    ok = [r for r in records if r.get("status") != "rejected"]
    rows = []
    for cast in cast_order({str(r["_cast"]) for r in ok}):
        for cond in CONDITIONS:
            vals = [_modal(r) for r in ok if r["_cast"] == cast and r["_condition"] == cond]
            vals = [v for v in vals if math.isfinite(v[0]) and math.isfinite(v[2])]
            if not vals:
                continue
            cells = [cast, cond, str(len(vals))]
            for k, digits in ((0, 2), (2, 4)):
                xs = [v[k] for v in vals]
                ses = [v[k + 1] for v in vals if math.isfinite(v[k + 1])]
                sd = statistics.stdev(xs) if len(xs) > 1 else math.nan
                cell = f"{statistics.fmean(xs):.{digits}f}"
                if math.isfinite(sd):
                    cell += f" ± {sd:.{digits}f}"
                cells.append(cell)
                cells.append(f"{statistics.fmean(ses):.1e}" if ses else "not reported")
            rows.append(tuple(cells))
    if not rows:
        return None
    return Table(
        "Identified second-order model of the tip after the RSP",
        ("cast", "condition", "n", "ω_n [rad/s]", "fit se ω_n", "ζ [-]", "fit se ζ"),
        tuple(rows),
        "mean ± sd over trials; fit se: the mean standard error of one trial's fit "
        "(Jacobian of the least squares). The 'before' model is the one the next trajectory "
        "was shaped with (its sidecar takes the mean of each parameter across trials).",
        key="model",
    )


def trajectory_rows(trajectories: Sequence[str | Path]) -> list[tuple[str, ...]]:
    """One row per written trajectory, from its sidecar: file, iteration, checks, model."""
    rows: list[tuple[str, ...]] = []
    by_cast = sorted(Path(p) for p in trajectories)
    order = cast_order({p.stem.rsplit("_iter", 1)[0] for p in by_cast})
    by_cast.sort(key=lambda p: (order.index(p.stem.rsplit("_iter", 1)[0]), p.name))
    for path in by_cast:
        side = path.with_suffix(".json")
        meta: dict[str, Any] = {}
        if side.is_file():
            meta = json.loads(side.read_text(encoding="utf-8"))
        tr = meta.get("trajectory") or {}
        src = meta.get("source") or {}
        step = meta.get("step") or {}
        checks = str(tr.get("checks", "not recorded"))
        n_rows, rate = tr.get("n_rows"), tr.get("controller_rate_hz")
        extent = (
            f"{n_rows} rows at {fmt(rate)} Hz, 0 to {fixed(tr.get('t_end_s'), 3)} s"
            if n_rows
            else "not recorded"
        )
        play = playback_summary(meta)
        rows.append(
            (
                path.stem.rsplit("_iter", 1)[0],
                path.name,
                str(meta.get("iteration", "not recorded")),
                f"{src.get('n_trials', len(src.get('trials') or []))} 'before' trials",
                f"T = {fixed(step.get('T_s'), 3)} s after t_s = {fixed(step.get('t_s'), 3)} s",
                extent,
                checks,
                play or NOT_SIMULATED,
            )
        )
    return rows


#: The playback cell of a file shaped from measured trials (no ``simulated`` block).
NOT_SIMULATED = 'not simulated (shaped from trials: its effect is the "after" trials)'


def playback_summary(meta: Mapping[str, Any]) -> str:
    """The sidecar's simulated playback of the written file in one line, or ``""``.

    Reads the ``simulated`` block that ``flycast shape --simulate`` writes (the
    file as written, played back on the configured rod and measured as the
    studies measure): nominal and file peak-to-peak [m], the reduction, the
    file's terminal reading, and the studies' number for the same iteration
    with their reading, so the report says which is which (issue 9). A file
    shaped from measured trials has no such block: its effect is the "after"
    trials.
    """
    sim = meta.get("simulated")
    if not isinstance(sim, Mapping):
        return ""
    nominal = _first_number(sim, ("nominal_peak_to_peak_m",))
    shaped = _first_number(sim, ("file_peak_to_peak_m",))
    if nominal is None or shaped is None:
        return "simulated playback failed (no peak-to-peak)"
    text = f"{nominal:.3f} → {shaped:.3f} m ({100 * (1 - shaped / nominal):.1f} % less)"
    if sim.get("file_terminal"):
        text += f", terminal {sim['file_terminal']!s}, ends at rest"
    study = _first_number(sim, ("studies_peak_to_peak_m",))
    if study is not None:
        text += (
            f"; the studies' reading ({sim.get('studies_terminal')!s} terminal, "
            f"iteration {sim.get('studies_iteration')!s}): {study:.3f} m"
        )
    if sim.get("file_window_clipped"):
        text += "; window clipped by the record"
    return text


def _first_number(obj: Mapping[str, Any], keys: Sequence[str]) -> float | None:
    for k in keys:
        v = obj.get(k)
        if isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v):
            return float(v)
    return None


def trajectory_table(trajectories: Sequence[str | Path]) -> Table | Text:
    """The trajectories written for the robot, with their checks and the simulated playback."""
    rows = trajectory_rows(trajectories)
    if not rows:
        return Text(
            "No trajectory was written (workflow.shaping is off, or no cast has 'before' trials)."
        )
    return Table(
        "Trajectory written for the robot",
        (
            "cast",
            "file",
            "iteration",
            "shaped from",
            "correction interval",
            "samples",
            "checks",
            "simulated playback",
        ),
        tuple(rows),
        "checks: time monotonic at the controller rate, continuity, joint limits (limits "
        "section); a trajectory that fails one is never written. Simulated playback: the rod "
        "model driven by the written file, when the sidecar records it.",
        key="trajectories",
    )


def _flag_text(row: Mapping[str, Any]) -> str:
    parts = []
    for c in FLAG_COLUMNS:
        v = row.get(c)
        if isinstance(v, list):
            parts += [str(x) for x in v if str(x).strip()]
        elif v not in (None, "") and str(v).strip():
            parts.append(str(v))
    return "; ".join(parts)


def flagged_rows(
    records: Sequence[Mapping[str, Any]],
    rejected_rows: Sequence[Mapping[str, str]],
    peak_rows: Sequence[Mapping[str, str]],
    summary_rows: Sequence[Mapping[str, str]] = (),
) -> list[tuple[str, str, str]]:
    """(trial, status, reason) for every rejected trial and every accepted one with a warning.

    A cast whose summary row carries a warning (its trials disagree on the
    markers, or a tip was chosen by heuristic) is listed too, as
    ``"cast NAME"``, so that no flagged mean goes unseen.
    """
    out: list[tuple[str, str, str]] = []
    seen: set[str] = set()
    for r in summary_rows:
        w = str(r.get("warning") or "").strip()
        if w and r["cast"] not in seen:
            seen.add(r["cast"])
            out.append((f"cast {r['cast']}", "flagged", w))
    for r in rejected_rows:
        reason = str(r.get("error") or "no message")
        extra = _flag_text(r)
        out.append((r["trial"], "rejected", f"{reason}; {extra}" if extra else reason))
    table_flags = {r["trial"]: _flag_text(r) for r in peak_rows}
    for rec in records:
        if rec.get("status") == "rejected":
            continue
        reasons = [str(w) for w in rec.get("warnings") or []]
        extra = table_flags.get(str(rec["trial"]), "")
        if extra and extra not in reasons:
            reasons.append(extra)
        if reasons:
            out.append((str(rec["trial"]), "flagged", "; ".join(reasons)))
    return out


def first_page_blocks(
    *,
    records: Sequence[Mapping[str, Any]],
    peak_rows: Sequence[Mapping[str, str]],
    summary_rows: Sequence[Mapping[str, str]],
    rejected_rows: Sequence[Mapping[str, str]],
    trajectories: Sequence[str | Path],
    synthetic: bool,
) -> list[Block]:
    """The blocks of the first page (see the module docstring)."""
    blocks: list[Block] = [Text(_answer(summary_rows, peak_rows, rejected_rows, synthetic), "lead")]
    if summary_rows:
        blocks.append(at_a_glance_table(summary_rows, _after_iterations(peak_rows)))
    model = model_table(records)
    if model is not None:
        blocks.append(model)
    blocks.append(trajectory_table(trajectories))
    flags = flagged_rows(records, rejected_rows, peak_rows, summary_rows)
    if flags:
        blocks.append(
            Table(
                "Trials rejected or flagged",
                ("trial", "status", "reason"),
                tuple(flags),
                "rejected: left out of every table (results/tables/rejected.csv); flagged: kept, "
                "with a data-quality warning of the analysis.",
                key="flagged",
            )
        )
    else:
        blocks.append(Text(f"No trial was rejected or flagged ({len(peak_rows)} accepted)."))
    return blocks


def _after_iterations(peak_rows: Sequence[Mapping[str, str]]) -> dict[str, str]:
    """Per cast, ``", shaping iteration 1"`` from the 'after' trials' iterations."""
    out = {}
    for cast in {r["cast"] for r in peak_rows}:
        its = sorted(
            {r["iteration"] for r in peak_rows if r["cast"] == cast and r["condition"] == "after"}
        )
        if its:
            out[cast] = f", shaping iteration {', '.join(its)}"
    return out


def _answer(
    summary_rows: Sequence[Mapping[str, str]],
    peak_rows: Sequence[Mapping[str, str]],
    rejected_rows: Sequence[Mapping[str, str]],
    synthetic: bool,
) -> str:
    parts = []
    for cast in cast_order({r["cast"] for r in summary_rows}):
        by = {r["condition"]: r for r in summary_rows if r["cast"] == cast}
        if "before" in by and "after" in by:
            b, a = _f(by["before"]["mean_m"]), _f(by["after"]["mean_m"])
            red = _f(by["after"]["reduction_pct"])
            it = sorted(
                {
                    r["iteration"]
                    for r in peak_rows
                    if r["cast"] == cast and r["condition"] == "after"
                }
            )
            iters = f" after shaping iteration {', '.join(it)}" if it else ""
            parts.append(f"{cast} {b:.3f} → {a:.3f} m ({red:.1f} % less{iters})")
        elif "before" in by:
            parts.append(
                f"{cast} {_f(by['before']['mean_m']):.3f} m before shaping (no 'after' trial yet)"
            )
    head = (
        "Shaping the wrist trajectory reduced the rod tip's residual vibration: "
        + "; ".join(parts)
        + "."
        if parts
        else "No accepted trial: nothing to compare."
    )
    paper = (
        " The paper's prototype: "
        + "; ".join(
            f"{c} {statistics.fmean(p.before_m):.3g} → {statistics.fmean(p.after_m):.3g} m "
            f"({100 * p.reduction():.1f} % less, printed {p.printed_reduction})"
            for c, p in PAPER_TABLE3.items()
        )
        + "."
    )
    n_ok, n_rej = len(peak_rows), len(rejected_rows)
    src = (
        " The trials are synthetic (the bundled rod simulator with perturbed rod parameters and "
        "0.1 mm marker noise), because the raw folder holds no take."
        if synthetic
        else " The trials are the Motive takes of the raw folder."
    )
    return head + paper + src + f" {n_ok} trials accepted, {n_rej} rejected."
