"""The result tables: one row per take, one per cast and iteration, the rejections, the plan.

:func:`build_tables` turns the takes' analysis JSONs (``flycast analyze``; a
take the analysis refused has ``status: rejected``) and the loop's files into
four deterministic tables:

* ``peak_to_peak.csv``: one row per accepted take, with its cast, iteration
  and purpose (the probes are rows here, kept apart from the repeats);
* ``peak_to_peak_summary.csv``: one row per cast and iteration over the takes
  of that iteration's file (repeats only): n, mean, sd, the reduction against
  iteration 0, and the loop's verdict (nominal, accepted, refused);
* ``rejected.csv``: every take or raw entry left out, with the reason (the
  analysis refused it, the plan could not place it, or the loop found that its
  handle does not follow its file);
* ``next_trials.csv``: the takes to record next (:func:`next_takes`).

Rows are sorted and floats written with a fixed format (:func:`format_value`),
so the same inputs give byte-identical files.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from ..io import write_text_atomic
from ..iteration import PLAN_COLUMNS, iteration_takes, judge_values, read_sidecar, trajectory_path
from ..run import RunPlan, TakeMeta, take_metadata

PEAK_TO_PEAK_COLUMNS: tuple[str, ...] = (
    "trial",
    "cast",
    "iteration",
    "purpose",
    "condition",
    "peak_to_peak_m",
    "f_d_hz",
    "zeta",
    "rsp_time_s",
    "tip_marker",
    "warnings",
)
SUMMARY_COLUMNS: tuple[str, ...] = (
    "cast",
    "iteration",
    "n",
    "mean_m",
    "sd_m",
    "reduction_pct",
    "status",
    "trajectory",
    "warning",
)
REJECTED_COLUMNS: tuple[str, ...] = ("trial", "error")


def load_analyses(paths: Iterable[str | Path]) -> list[dict[str, Any]]:
    """Read per-take analysis JSONs; the take's name defaults to the file stem.

    Raises
    ------
    ConfigError
        A file is not a JSON object (the message names the file).
    """
    out = []
    for path in paths:
        p = Path(path)
        try:
            rec = json.loads(p.read_text(encoding="utf-8"))
        except json.JSONDecodeError as exc:
            raise ConfigError(f"{p}: line {exc.lineno}: not valid JSON") from None
        if not isinstance(rec, dict):
            raise ConfigError(f"{p}: an analysis must be a JSON object")
        rec.setdefault("trial", p.stem)
        out.append(rec)
    return out


def is_rejected(record: Mapping[str, Any]) -> bool:
    """True if an analysis record is a rejection (``status: rejected``)."""
    return record.get("status") == "rejected"


def _num(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return math.nan
    return float(value)


def excluded_takes(loop_files: Iterable[str | Path]) -> dict[str, str]:
    """Takes a step of the loop left out, with the reason (from the files' sidecars)."""
    out: dict[str, str] = {}
    for f in loop_files:
        side = read_sidecar(f)
        for name, why in ((side.get("loop") or {}).get("takes_excluded") or {}).items():
            out.setdefault(str(name), str(why))
    return out


def build_tables(
    records: Sequence[Mapping[str, Any]],
    metas: Mapping[str, TakeMeta],
    *,
    worse_by_points: float,
    excluded: Mapping[str, str] | None = None,
) -> tuple[list[dict[str, Any]], list[dict[str, Any]], list[dict[str, Any]]]:
    """The peak-to-peak, summary and rejected tables as lists of row dicts.

    Parameters
    ----------
    records : sequence of mapping
        Analysis records (``trial``, ``peak_to_peak_m`` [m], ``f_d_hz`` [Hz],
        ``zeta`` [-], ``rsp_time_s`` [s]; or ``status: rejected`` and ``error``).
    metas : mapping
        Take name to :class:`~flycast_analysis.run.TakeMeta`.
    worse_by_points : float
        ``loop.worse_by_points`` [%]: the verdicts of
        :func:`~flycast_analysis.iteration.judge_values`.
    excluded : mapping, optional
        Takes the loop left out (name -> reason): rejected rows, not in the means.

    Notes
    -----
    A summary row covers the repeats of one cast and iteration: n, the mean
    and the sample standard deviation (ddof = 1; empty for n < 2) of the
    peak-to-peak [m], and ``reduction_pct`` = 100 (1 - mean / mean of
    iteration 0), from the unrounded per-take values.
    """
    excluded = dict(excluded or {})
    accepted: list[tuple[TakeMeta, Mapping[str, Any]]] = []
    rejected: list[dict[str, Any]] = []
    for rec in records:
        trial = str(rec["trial"])
        meta = metas.get(trial)
        if meta is None:
            continue
        if is_rejected(rec):
            rejected.append({"trial": trial, "error": str(rec.get("error", "")).strip()})
        elif trial in excluded:
            rejected.append({"trial": trial, "error": excluded[trial]})
        else:
            accepted.append((meta, rec))
    accepted.sort(
        key=lambda mr: (mr[0].cast, mr[0].iteration, mr[0].purpose != "repeat", mr[0].trial)
    )
    peak = [
        {
            "trial": m.trial,
            "cast": m.cast,
            "iteration": m.iteration,
            "purpose": m.purpose,
            "condition": m.condition,
            "peak_to_peak_m": _num(r.get("peak_to_peak_m")),
            "f_d_hz": _num(r.get("f_d_hz")),
            "zeta": _num(r.get("zeta")),
            "rsp_time_s": _num(r.get("rsp_time_s")),
            "tip_marker": str(r.get("tip_marker") or ""),
            "warnings": "; ".join(str(w) for w in (r.get("warnings") or [])),
        }
        for m, r in accepted
    ]
    cast_warning = _marker_warnings(accepted)
    groups: dict[str, dict[int, list[float]]] = {}
    for m, r in accepted:
        if m.purpose == "repeat":
            p2p = _num(r.get("peak_to_peak_m"))
            if math.isfinite(p2p):
                groups.setdefault(m.cast, {}).setdefault(m.iteration, []).append(p2p)
    summary: list[dict[str, Any]] = []
    for cast in sorted(groups):
        by_k = groups[cast]
        ks = sorted(by_k)
        verdicts = {v.k: v for v in judge_values([(k, by_k[k]) for k in ks], worse_by_points)}
        for k in ks:
            v = verdicts[k]
            summary.append(
                {
                    "cast": cast,
                    "iteration": k,
                    "n": v.n,
                    "mean_m": v.mean_m,
                    "sd_m": v.sd_m,
                    "reduction_pct": v.reduction_pct if k else math.nan,
                    "status": v.status,
                    "trajectory": trajectory_path(cast, k),
                    "warning": cast_warning.get(cast, ""),
                }
            )
    rejected.sort(key=lambda r: r["trial"])
    return peak, summary, rejected


def _marker_warnings(accepted: Sequence[tuple[TakeMeta, Mapping[str, Any]]]) -> dict[str, str]:
    """Per cast, a warning when its takes disagree on the markers or one used a heuristic tip.

    Takes of one cast measured with different tip (or handle) markers do not
    measure the same thing, so their mean is flagged rather than trusted.
    """
    by_cast: dict[str, dict[tuple[str, str], list[str]]] = {}
    heuristic: dict[str, list[str]] = {}
    for m, r in accepted:
        key = (str(r.get("tip_marker") or "?"), str(r.get("handle") or "?"))
        by_cast.setdefault(m.cast, {}).setdefault(key, []).append(m.trial)
        if any("chosen by heuristic" in str(w) for w in (r.get("warnings") or [])):
            heuristic.setdefault(m.cast, []).append(m.trial)
    out: dict[str, str] = {}
    for cast, sets in by_cast.items():
        parts = []
        if len(sets) > 1:
            parts.append(
                "takes disagree on the markers: "
                + "; ".join(
                    f"tip {tip}, handle {handle} ({', '.join(sorted(trials))})"
                    for (tip, handle), trials in sorted(sets.items())
                )
            )
        if cast in heuristic:
            parts.append(f"tip chosen by heuristic in {', '.join(sorted(heuristic[cast]))}")
        if parts:
            out[cast] = " | ".join(parts)
    return out


def next_takes(
    plan: RunPlan,
    accepted: Iterable[str],
) -> list[dict[str, Any]]:
    """The takes to record next, per cast (the rows of ``next_trials.csv``).

    A cast's loop stands at its next iteration K (the first whose takes are not
    all recorded): the rows are the takes K still needs. When the file of an
    iteration k <= K was refused for want of takes of iteration k - 1 (a take
    the analysis or the loop refused), the rows are the replacements for those.
    """
    ok = set(accepted)
    rows: list[dict[str, Any]] = []
    for cast in plan.shape_casts():
        loop = plan.casts[cast]
        for k in range(loop.next_iteration + 1):
            side = read_sidecar(trajectory_path(cast, k))
            if side.get("status") == "refused":
                if k >= 1:
                    have = loop.takes.get(k - 1, [])
                    todo = iteration_takes(
                        cast, k - 1, plan.repeats, plan.probes, have=have, accepted=ok & set(have)
                    )
                    rows += [r.to_row() for r in todo]
                break
            if k == loop.next_iteration:
                have = loop.takes.get(k, [])
                todo = iteration_takes(
                    cast, k, plan.repeats, plan.probes, have=have, accepted=ok & set(have)
                )
                rows += [r.to_row() for r in todo]
    return rows


def format_value(value: Any) -> str:
    """One cell: '' for None/NaN, ``%.9g`` for floats, ``str`` otherwise."""
    if value is None:
        return ""
    if isinstance(value, float):
        if not math.isfinite(value):
            return "" if math.isnan(value) else ("inf" if value > 0 else "-inf")
        return f"{value:.9g}"
    return str(value)


def to_csv_text(rows: Sequence[Mapping[str, Any]], columns: Sequence[str]) -> str:
    """Rows as CSV text with a header, ``\\n`` line ends and :func:`format_value` cells."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(columns)
    for row in rows:
        writer.writerow([format_value(row.get(c)) for c in columns])
    return buf.getvalue()


def write_tables(
    analyses: Iterable[str | Path],
    *,
    cfg: Mapping[str, Any],
    loop_files: Sequence[str | Path],
    peak_to_peak: str | Path,
    summary: str | Path,
    rejected: str | Path,
    plan_out: str | Path,
    refused: Sequence[tuple[str, str]] = (),
) -> tuple[int, int, int]:
    """Build and write the four tables atomically; return (accepted, rejected, next takes).

    ``refused`` lists inputs the run plan left out (``(entry, reason)``: a raw
    entry that is not a take, a take of an iteration the loop has not reached).
    """
    plan = RunPlan(cfg)
    records = load_analyses(sorted(Path(a) for a in analyses))
    metas = {
        str(r["trial"]): plan.meta.get(str(r["trial"]))
        or take_metadata(str(r["trial"]), plan.sheet, plan.sheet_file)
        for r in records
    }
    excluded = excluded_takes(loop_files)
    peak, summ, rej = build_tables(
        records, metas, worse_by_points=float(cfg["loop"]["worse_by_points"]), excluded=excluded
    )
    rej = sorted(rej + [{"trial": e, "error": r} for e, r in refused], key=lambda r: r["trial"])
    accepted = [
        str(r["trial"]) for r in records if not is_rejected(r) and str(r["trial"]) not in excluded
    ]
    todo = next_takes(plan, accepted)
    write_text_atomic(peak_to_peak, to_csv_text(peak, PEAK_TO_PEAK_COLUMNS))
    write_text_atomic(summary, to_csv_text(summ, SUMMARY_COLUMNS))
    write_text_atomic(rejected, to_csv_text(rej, REJECTED_COLUMNS))
    write_text_atomic(plan_out, to_csv_text(todo, PLAN_COLUMNS))
    return len(peak), len(rej), len(todo)
