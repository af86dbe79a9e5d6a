"""The first page: where the lab's loop stands, per cast, and what to record next.

It opens with one sentence per cast: the best iteration so far, its
peak-to-peak against the commanded cast's, and the robot file to play next.
Then, all from the result tables and the loop's files (so the page agrees
with ``results/tables/*.csv`` by construction, :mod:`._loop_state`):

* a figure of the peak-to-peak against iteration per cast (each repeat take a
  point, the mean per iteration, refused iterations crossed, the paper's
  prototype as reference lines);
* a table per cast and iteration (n, mean ± sd, reduction, verdict, file);
* the lab's files: the best so far and the one to play next, with why;
* the takes to record next, the rows of ``next_trials.csv``;
* the paper's prototype results (Table 3 and section 6.2);
* the casts whose takes disagree on the markers, and a count of the takes
  rejected and flagged (their reasons are in the takes section).

Every mean ± sd is written to the digits its spread supports
(:func:`~._model.round_to_uncertainty`).
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ._loop_state import CastState, IterationState, cast_order
from ._model import Block, Table, Text, round_to_uncertainty, value_pm

#: Columns of rejected.csv / peak_to_peak.csv that carry a data-quality note when present.
FLAG_COLUMNS: tuple[str, ...] = ("warning", "warnings", "flag", "flags")

__all__ = [
    "FLAG_COLUMNS",
    "PAPER_TABLE3",
    "PaperCast",
    "answer",
    "cast_order",
    "files_table",
    "first_page_blocks",
    "flagged_rows",
    "iteration_table",
    "next_takes_table",
    "paper_references",
    "paper_table",
    "playback_summary",
    "verdict_text",
]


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


#: Hakamata et al. (2026): Table 3 (forward, three trials each: 1.10, 1.12, 1.27 m
#: before, mean 1.16 m; 0.190, 0.178, 0.169 m after, mean 0.179 m) and the text of
#: section 6.2 (back, one trial each). The back cast's 93.2 % is what the paper
#: prints; its raw values 1.22 -> 0.0768 m give 93.7 %.
PAPER_TABLE3: dict[str, PaperCast] = {
    "forward": PaperCast((1.10, 1.12, 1.27), (0.190, 0.178, 0.169), "≈ 85 %", "Table 3"),
    "back": PaperCast((1.22,), (0.0768,), "93.2 %", "section 6.2"),
}


def paper_references() -> dict[str, tuple[float, float, str]]:
    """Per cast: the paper's mean before and after shaping [m] and where they are printed."""
    return {
        c: (statistics.fmean(p.before_m), statistics.fmean(p.after_m), p.source)
        for c, p in PAPER_TABLE3.items()
    }


def _mean_sd(values: Sequence[float]) -> str:
    m = statistics.fmean(values)
    sd = statistics.stdev(values) if len(values) > 1 else math.nan
    return f"{value_pm(m, sd)} (n = {len(values)})"


def paper_table() -> Table:
    """The paper's prototype: before, after and the reduction per cast."""
    rows = tuple(
        (
            cast,
            f"paper, {p.source}",
            _mean_sd(p.before_m),
            _mean_sd(p.after_m),
            f"{100 * p.reduction():.1f} % (printed {p.printed_reduction})",
        )
        for cast, p in PAPER_TABLE3.items()
    )
    return Table(
        "The paper's prototype, for comparison",
        ("cast", "source", "before [m]", "after [m]", "reduction"),
        rows,
        "Hakamata et al. (2026): the prototype's Table 3 (forward, 3 trials of one shaped file) "
        "and section 6.2 (back, 1 trial); mean ± sd, reductions recomputed from the raw values. "
        "Its rod (a 97 g fly rod) is not the bundled simulator's, so the levels differ; the "
        "reduction is what compares.",
        key="paper",
    )


def _mean(it: IterationState) -> str:
    """The mean [m] to the digits the repeats' spread supports."""
    return round_to_uncertainty(it.mean_m, it.sd_m)[0]


def verdict_text(it: IterationState, st: CastState) -> str:
    """What the loop concluded about one iteration, in words."""
    if it.status == "design refused":
        text = f"step refused: {it.why}"
    elif it.status == "to play":
        text = "designed, to play next" if it.k == st.next_iteration else "designed, not played"
    elif it.status == "nominal":
        text = "commanded cast"
    elif it.status == "refused":
        text = f"refused: {it.why}" if it.why else "refused: worse than the best so far"
    else:
        text = str(it.status)
    if it.measured and it.k == st.best:
        text += ", best so far"
    if it.measured and it.k == st.next_iteration:
        text += "; takes still to record (listed below)"
    return text


def iteration_table(states: Sequence[CastState]) -> Table:
    """One row per cast and iteration: n, mean ± sd, reduction, verdict, file."""
    rows = []
    for st in states:
        for it in st.iterations:
            if it.measured:
                cell = value_pm(it.mean_m, it.sd_m)
                red = (
                    f"{it.reduction_pct:.1f} %"
                    if math.isfinite(it.reduction_pct)
                    else ("reference" if it.k == 0 else "not measured")
                )
            else:
                cell, red = "no take yet", "not measured"
            rows.append(
                (
                    st.cast,
                    str(it.k),
                    str(it.n),
                    cell,
                    red,
                    verdict_text(it, st),
                    Path(it.trajectory).name or "not recorded",
                )
            )
    return Table(
        "Peak-to-peak per cast and iteration",
        ("cast", "iteration", "n", "peak-to-peak [m]", "reduction", "verdict", "file"),
        tuple(rows),
        "Peak-to-peak: the largest distance between two tip positions in the casting plane over "
        "W = analysis.window_s from the arm stop; mean ± sd over the repeats of the iteration's "
        "file (the probes are not in it), the sd rounded to 1-2 significant digits and the mean "
        "to the same place; reduction = 1 − mean / mean of iteration 0 from the unrounded values "
        "(results/tables/peak_to_peak_summary.csv). Verdict: the loop's, against the best so far "
        "(loop.worse_by_points). Files in results/trajectories/.",
        key="iterations",
    )


def _best_text(st: CastState) -> str:
    best = st.iteration(st.best)
    if best is None:
        return "none measured yet"
    return (
        f"{Path(best.trajectory).name} (iteration {best.k}, {value_pm(best.mean_m, best.sd_m)} m)"
    )


def _why_next(st: CastState) -> str:
    if st.refused_step is not None:
        return (
            f"the step to iteration {st.refused_step.k} was refused ({st.refused_step.why}); "
            "record the takes listed below"
        )
    nxt = st.iteration(st.next_iteration)
    loop = (nxt.sidecar.get("loop") if nxt else None) or {}
    if loop.get("why"):
        return str(loop["why"]) + (" (a step back)" if loop.get("kind") == "step_back" else "")
    if st.next_iteration == 0:
        return "the commanded cast: the loop starts from its takes"
    return "the plan's next file" if st.next_file else "no designed file recorded"


def files_table(states: Sequence[CastState]) -> Table:
    """Per cast: the lab's best file so far and the file to play next, with why."""
    rows = tuple(
        (
            st.cast,
            _best_text(st),
            st.next_file or "nothing left to record",
            _why_next(st),
        )
        for st in states
    )
    return Table(
        "The lab's files: the best so far and the one to play next",
        ("cast", "best so far", "play next", "why"),
        rows,
        "Best so far: the accepted (or commanded) iteration with the least mean peak-to-peak, "
        "the loop's own rule. Play next: the file of results/tables/next_trials.csv (its "
        "probes are beside it, *_probe_slow.csv and *_probe_fast.csv).",
        key="files",
    )


def next_takes_table(plan_rows: Sequence[Mapping[str, str]]) -> Table | Text:
    """The takes to record next: the rows of ``next_trials.csv``, in its order."""
    if not plan_rows:
        return Text(
            "No take to record: every planned take is recorded (or the run shapes no file, "
            "workflow.shaping: false)."
        )
    cols = ("take", "cast", "iteration", "trajectory", "purpose")
    return Table(
        f"The takes to record next ({len(plan_rows)})",
        ("take (save as)", "cast", "iteration", "robot file to play", "purpose"),
        tuple(tuple(str(r.get(c, "")) for c in cols) for r in plan_rows),
        "The rows of results/tables/next_trials.csv: save each take under its name in the raw "
        "folder (data/raw/NAME.csv) and run the workflow again. repeat: the iteration's file; "
        "probe_slow / probe_fast: the same file played slower / faster, for the twin's update.",
        key="next-takes",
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
    rejected_rows: Sequence[Mapping[str, str]],
    peak_rows: Sequence[Mapping[str, str]],
    summary_rows: Sequence[Mapping[str, str]] = (),
    *,
    warnings: bool = True,
) -> list[tuple[str, str, str]]:
    """(take, status, reason) for every rejected take and, with ``warnings``, every flagged one.

    A cast whose summary rows carry a warning (its takes disagree on the
    markers, or a tip was chosen by heuristic) is listed too, as ``"cast
    NAME"``, so that no flagged mean goes unseen.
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
        extra = _flag_text({k: v for k, v in r.items() if k != "error"})
        out.append((r["trial"], "rejected", f"{reason}; {extra}" if extra else reason))
    if warnings:
        for r in peak_rows:
            text = _flag_text(r)
            if text:
                out.append((r["trial"], "flagged", text))
    return out


def answer(states: Sequence[CastState], n_ok: int, n_rejected: int, synthetic: bool) -> str:
    """The first sentence(s): per cast the best iteration and the file to play next."""
    parts = []
    for st in states:
        nominal, best = st.nominal, st.iteration(st.best)
        nxt = f"play next: {st.next_file}" if st.next_file else "nothing left to record"
        if st.refused_step is not None:
            nxt = (
                f"the step to iteration {st.refused_step.k} was refused ({st.refused_step.why}); "
                f"play next: {st.next_file or 'nothing'} (the takes it still needs are listed "
                "below)"
            )
        if nominal is None or best is None:
            parts.append(f"{st.cast}: no take measured yet, {nxt}")
        elif best.k == 0:
            parts.append(
                f"{st.cast}: best so far the commanded cast (iteration 0), {_mean(nominal)} m, "
                f"{nxt}"
            )
        else:
            parts.append(
                f"{st.cast}: best iteration {best.k}, {_mean(nominal)} → {_mean(best)} m "
                f"({best.reduction_pct:.1f} % less), {nxt}"
            )
    head = "; ".join(parts) + "." if parts else "No cast has a loop: nothing was measured."
    paper = (
        " The paper's prototype, one shaped file: "
        + "; ".join(
            f"{c} {statistics.fmean(p.before_m):.3g} → {statistics.fmean(p.after_m):.3g} m "
            f"({100 * p.reduction():.1f} % less, {p.source})"
            for c, p in PAPER_TABLE3.items()
        )
        + "."
    )
    src = (
        " The takes are synthetic (the bundled rod simulator playing the lab, with perturbed "
        "rod parameters and 0.1 mm marker noise), because the raw folder holds no take."
        if synthetic
        else " The takes are those of the raw folder."
    )
    return head + paper + src + f" {n_ok} takes accepted, {n_rejected} rejected."


def playback_summary(meta: Mapping[str, Any]) -> str:
    """The sidecar's simulated playback of the written file in one line, or ``""``.

    Reads the ``simulated`` block that ``flycast shape --simulate`` writes (the
    file as written, played back on the configured rod and measured as the
    studies measure): nominal and file peak-to-peak [m], the reduction, the
    file's terminal reading, and the studies' number for the same iteration
    with their reading, so the report says which is which. A file designed
    from measured takes has no such block: its effect is its own takes.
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


def first_page_blocks(
    *,
    states: Sequence[CastState],
    peak_rows: Sequence[Mapping[str, str]],
    summary_rows: Sequence[Mapping[str, str]],
    rejected_rows: Sequence[Mapping[str, str]],
    plan_rows: Sequence[Mapping[str, str]] | None,
    synthetic: bool,
) -> list[Block]:
    """The blocks of the first page (see the module docstring)."""
    from ._figures import loop_figure
    from ._model import figure_block

    blocks: list[Block] = [
        Text(answer(states, len(peak_rows), len(rejected_rows), synthetic), "lead")
    ]
    if states:
        refused = any(i.status == "refused" for s in states for i in s.iterations)
        step_refused = any(s.refused_step is not None for s in states)
        blocks.append(
            figure_block(
                "The loop: peak-to-peak against iteration",
                loop_figure(states, paper_references()),
                "Each dot is one repeat take of the iteration's file (the probes are not "
                "shown), each bar the mean; the star is the best iteration so far, the dashed "
                "green line the file to play next"
                + (", a cross an iteration the loop refused" if refused else "")
                + (", the dotted red line a step the loop refused" if step_refused else "")
                + ". The dotted lines are the paper's prototype before and after shaping (Table "
                "3's means for the forward cast, section 6.2 for the back cast); its rod is not "
                "the simulator's, so compare the drop, not the level. Logarithmic axis.",
                "One panel per cast: peak-to-peak in metres on a logarithmic axis against the "
                "loop's iteration, one dot per take, the mean per iteration, the best starred.",
                name="loop",
            )
        )
        blocks.append(iteration_table(states))
        blocks.append(files_table(states))
    if plan_rows is not None:
        blocks.append(next_takes_table(plan_rows))
    blocks.append(paper_table())
    casts_flagged = flagged_rows((), (), summary_rows, warnings=False)
    if casts_flagged:
        blocks.append(
            Table(
                "Casts whose means are flagged",
                ("cast", "status", "reason"),
                tuple(casts_flagged),
                "The cast's takes disagree on the markers, or a tip was chosen by heuristic: "
                "its means mix takes that may not measure the same thing.",
                key="flagged-casts",
            )
        )
    n_warn = sum(1 for r in peak_rows if _flag_text(r))
    blocks.append(
        Text(
            f"{len(peak_rows)} takes accepted, {len(rejected_rows)} rejected"
            + (
                " (" + ", ".join(str(r["trial"]) for r in rejected_rows) + ")"
                if 0 < len(rejected_rows) <= 5
                else ""
            )
            + f"; {n_warn} accepted "
            + ("take carries" if n_warn == 1 else "takes carry")
            + " a data-quality warning of the analysis. The reasons are listed in the takes "
            "section; a rejected take the loop needs is in the takes to record next.",
            "note",
        )
    )
    return blocks
