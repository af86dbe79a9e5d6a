"""What the summary report says, built once: the sections of :class:`ReportContent`.

The order is the reading order of both files: the first page (where each
cast's loop stands, the best file so far and the takes to record next,
beside the paper's Table 3), the takes (one row per take, the model per
iteration, Figs. 12-13 analogs with the measurement windows, ω_n and ζ), the
loop's files (how each iteration's file was designed: the update, its base,
the twin's calibration and how well it predicts the takes; :mod:`._loop_files`), the simulation
studies (each through its registered view, :mod:`._study_views`), and the
Methods/Provenance appendix (the resolved config printed once, inputs with
checksums, the result tables embedded). Numbers come from the result tables
(the first page agrees with ``results/tables/*.csv`` by construction), the
per-take analysis JSONs, the loop files' sidecars and the study JSONs;
nothing is recomputed here.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import statistics
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from . import _figures as F
from ._first_page import first_page_blocks, flagged_rows
from ._loop_files import trajectory_section
from ._loop_state import CastState, cast_order, loop_states, number
from ._model import (
    Block,
    FigureItem,
    Heading,
    Links,
    ReportContent,
    Section,
    Table,
    Text,
    figure_block,
    fixed,
    fmt,
    value_pm,
)
from ._provenance import provenance_section
from ._study_views import study_blocks
from ._tables import load_analyses

__all__ = [
    "Block",
    "FigureItem",
    "Heading",
    "Links",
    "ReportContent",
    "Section",
    "Table",
    "Text",
    "build_content",
    "sha256_file",
]


def _read_csv(path: str | Path | None) -> list[dict[str, str]]:
    if path is None or not Path(path).is_file():
        return []
    with open(path, encoding="utf-8", newline="") as fh:
        return list(csv.DictReader(fh))


def sha256_file(path: str | Path) -> str:
    """SHA-256 of a file [hex], read in blocks."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _records(
    analyses: Sequence[str | Path], peak_rows: Sequence[Mapping[str, str]]
) -> list[dict[str, Any]]:
    """The analysis JSON of every accepted take, with the table's cast, iteration and purpose.

    The rows of ``peak_to_peak.csv`` say which takes count and what they are,
    so the takes section shows exactly the takes of the tables; the JSONs add
    the model (ω_n, ζ and their standard errors) and the arm stop.
    """
    by_trial = {str(r["trial"]): r for r in load_analyses(sorted(Path(a) for a in analyses))}
    out = []
    for row in peak_rows:
        rec = dict(by_trial.get(row["trial"], {"trial": row["trial"]}))
        k = int(row["iteration"])
        rec.update(
            _cast=row["cast"],
            _iteration=k,
            _purpose=row.get("purpose", "repeat"),
            _condition="before" if k == 0 else "after",
            _p2p=number(row.get("peak_to_peak_m")),
        )
        out.append(rec)
    order = cast_order({str(r["_cast"]) for r in out})
    out.sort(
        key=lambda r: (
            order.index(str(r["_cast"])),
            r["_iteration"],
            r["_purpose"] != "repeat",
            r["trial"],
        )
    )
    return out


def _identified(rec: Mapping[str, Any]) -> bool:
    wn, _, z, _ = F.modal_values(rec)
    return math.isfinite(wn) and math.isfinite(z)


def _take_table(recs: Sequence[Mapping[str, Any]]) -> Table:
    """One row per accepted take: peak-to-peak, ω_n ± se, ζ ± se, t_RSP."""
    rows = []
    for r in recs:
        wn, wn_se, z, z_se = F.modal_values(r)
        p2p = r["_p2p"]
        model = (
            (value_pm(wn, wn_se), value_pm(z, z_se))
            if _identified(r)
            else ("not identified", "not identified")
        )
        rows.append(
            (
                str(r["trial"]),
                str(r["_cast"]),
                str(r["_iteration"]),
                str(r["_purpose"]).replace("_", " "),
                f"{p2p:.4f}" if math.isfinite(p2p) else "not measured",
                *model,
                fixed(r.get("rsp_time_s"), 3),
            )
        )
    return Table(
        "Every accepted take",
        (
            "take",
            "cast",
            "iteration",
            "purpose",
            "peak-to-peak [m]",
            "ω_n ± se [rad/s]",
            "ζ ± se [-]",
            "t_RSP [s]",
        ),
        tuple(rows),
        "The rows of results/tables/peak_to_peak.csv with ω_n and ζ from the analysis JSONs. "
        "Peak-to-peak to 0.1 mm (the motion capture's accuracy); se: the standard error of the "
        "take's fit, the value rounded to the digits it supports; not identified: the model "
        "did not fit (a shaped take often leaves too little swing; the reason is listed below).",
        key="trials",
    )


def model_table(recs: Sequence[Mapping[str, Any]]) -> Table | None:
    """ω_n and ζ per cast and iteration over the repeats: mean ± sd, and the mean fit se."""
    rows = []
    for cast in cast_order({str(r["_cast"]) for r in recs}):
        for k in sorted({int(r["_iteration"]) for r in recs if r["_cast"] == cast}):
            sel = [
                F.modal_values(r)
                for r in recs
                if r["_cast"] == cast and r["_iteration"] == k and r["_purpose"] == "repeat"
            ]
            vals = [v for v in sel if math.isfinite(v[0]) and math.isfinite(v[2])]
            if not sel:
                continue
            cells = [cast, str(k), f"{len(vals)} of {len(sel)}"]
            for j in (0, 2):
                xs = [v[j] for v in vals]
                ses = [v[j + 1] for v in vals if math.isfinite(v[j + 1])]
                if not xs:
                    cells += ["not identified", "not reported"]
                    continue
                sd = statistics.stdev(xs) if len(xs) > 1 else math.nan
                cells.append(value_pm(statistics.fmean(xs), sd))
                cells.append(fmt(statistics.fmean(ses), 2) if ses else "not reported")
            rows.append(tuple(cells))
    if not rows:
        return None
    return Table(
        "Identified second-order model of the tip after the RSP, per iteration",
        ("cast", "iteration", "identified", "ω_n [rad/s]", "fit se ω_n", "ζ [-]", "fit se ζ"),
        tuple(rows),
        "Over the repeats of each iteration whose model was identified: mean ± sd (rounded to "
        "the sd); fit se: the mean standard error of one take's fit (Jacobian of the least "
        "squares). A shaped file leaves little swing after the arm stop, so its apparent ζ "
        "is the correction taking energy out of the swing, not a change of the rod.",
        key="model",
    )


def _first_take(
    recs: Sequence[Mapping[str, Any]], cast: str, k: int, by_trial: Mapping[str, Path]
) -> tuple[str, F.TrackView, float | None] | None:
    for r in recs:
        if r["_cast"] != cast or r["_iteration"] != k or r["_purpose"] != "repeat":
            continue
        path = by_trial.get(str(r["trial"]))
        if path is None or not path.is_file():
            continue
        view = F.track_view(pd.read_parquet(path))
        if view is not None:
            t_stop = r.get("arm_stop_time_s")
            stop = float(t_stop) if isinstance(t_stop, int | float) else None
            return str(r["trial"]), view, stop
    return None


def _cast_figures(
    recs: Sequence[Mapping[str, Any]],
    tracks: Sequence[str | Path],
    states: Sequence[CastState],
    window_s: float,
) -> list[Block]:
    """Per cast: the first repeat of iteration 0 against the best (else the last) iteration."""
    by_trial = {Path(p).stem: Path(p) for p in tracks}
    out: list[Block] = []
    for st in states:
        measured = [it.k for it in st.iterations if it.measured]
        if not measured:
            continue
        other = st.best if st.best else max(measured)
        picks = [(0, "iteration 0 (commanded)")]
        if other:
            picks.append((other, f"iteration {other}" + (" (best)" if other == st.best else "")))
        views = []
        for k, label in picks:
            got = _first_take(recs, st.cast, k, by_trial)
            if got is not None:
                views.append((label, *got))
        if not views:
            continue
        shown = ", ".join(f"{v[0]}: {v[1]}" for v in views)
        out.append(
            figure_block(
                f"Cast '{st.cast}': rod and tip, commanded against shaped (Figs. 12-13 analog)",
                F.cast_figure(st.cast, views, window_s),
                f"Rod configurations at the start and at the two ends of the peak-to-peak, the "
                f"tip path and the tip's x(t), y(t) of the first repeat take of each ({shown}); "
                f"the two ends of the peak-to-peak are marked, as the paper's green points in "
                f"Figs. 12-13. The shaded spans are the measurement windows, W = {window_s:g} s "
                "from each take's arm stop: a shaped file's correction ends later, so its swing "
                "before its window is the correction at work, not residual vibration.",
                f"Four panels for cast {st.cast}: rod configurations, tip path, tip x and y in "
                "metres against time with the measurement windows shaded, the commanded cast in "
                "orange and the shaped file in blue.",
                width_frac=0.92,
                name=f"cast-{st.cast}",
            )
        )
    if not out:
        out.append(Text("No accepted take has a track to draw."))
    return out


def _modal_comparison(recs: Sequence[Mapping[str, Any]]) -> str:
    """One sentence: mean ω_n and ζ of iteration 0 against the shaped files, over all casts."""
    means = {}
    for cond in ("before", "after"):
        vals = [F.modal_values(r) for r in recs if r["_condition"] == cond and _identified(r)]
        if vals:
            means[cond] = (
                statistics.fmean(v[0] for v in vals),
                statistics.fmean(v[2] for v in vals),
            )
    if len(means) < 2:
        return ""
    (wb, zb), (wa, za) = means["before"], means["after"]
    return (
        f"Mean over the identified takes: ω_n {wb:.2f} → {wa:.2f} rad/s, ζ {zb:.3f} → "
        f"{za:.3f} (iteration 0 → the shaped files)."
    )


def _trials_section(
    recs: Sequence[Mapping[str, Any]],
    tracks: Sequence[str | Path],
    states: Sequence[CastState],
    rejected_rows: Sequence[Mapping[str, str]],
    peak_rows: Sequence[Mapping[str, str]],
    summary_rows: Sequence[Mapping[str, str]],
    window_s: float,
) -> Section:
    sec = Section("Takes: every take measured, per iteration", key="trials")
    if not recs:
        sec.blocks.append(Text("No accepted take."))
    else:
        model = model_table(recs)
        if model is not None:
            sec.blocks.append(model)
        sec.blocks.append(_take_table(recs))
        sec.blocks.extend(_cast_figures(recs, tracks, states, window_s))
        ident = [r for r in recs if _identified(r)]
        if ident:
            sec.blocks.append(
                figure_block(
                    "ω_n and ζ per take",
                    F.modal_figure(ident, [str(r["trial"]) for r in ident]),
                    "The identified natural frequency and damping ratio of each take whose model "
                    "was identified, with ±1 standard error. " + _modal_comparison(recs),
                    "Two dot plots with error bars: natural frequency in rad/s and damping ratio "
                    "per take, iteration 0 in orange and the shaped files in blue.",
                    name="modal",
                )
            )
    flags = flagged_rows(rejected_rows, peak_rows, summary_rows)
    unident = [
        (str(r["trial"]), "not identified", str(r.get("identification_error")))
        for r in recs
        if r.get("identification_error")
    ]
    flags += unident
    if flags:
        sec.blocks.append(
            Table(
                "Takes rejected, flagged or without a model",
                ("take", "status", "reason"),
                tuple(flags),
                "rejected: left out of every table (results/tables/rejected.csv); flagged: kept, "
                "with a data-quality warning of the analysis; not identified: kept for the "
                "peak-to-peak, without ω_n and ζ.",
                key="flagged",
            )
        )
    else:
        sec.blocks.append(Text(f"No take was rejected or flagged ({len(recs)} accepted)."))
    return sec


def _studies_section(studies_dir: str | Path | None, names: Sequence[str]) -> Section:
    sec = Section("Simulation studies (section 5: Table 2, Figs. 6-10)", key="studies")
    if not names:
        sec.blocks.append(
            Text("The simulation studies are switched off (workflow.studies: false).")
        )
        return sec
    missing: list[str] = []
    failed: list[tuple[str, str]] = []
    root = Path(studies_dir) if studies_dir else None
    from ._study_views import STUDY_VIEWS

    # The registry's order first (the paper's order), then any other study.
    order = [n for n in STUDY_VIEWS if n in names] + [n for n in names if n not in STUDY_VIEWS]
    for name in order:
        js = root / f"{name}.json" if root else None
        if root is None or js is None or not js.is_file():
            missing.append(name)
            continue
        obj = json.loads(js.read_text(encoding="utf-8"))
        if isinstance(obj, Mapping) and obj.get("status") == "failed":
            failed.append((name, str(obj.get("error") or "failed with no message")))
            continue
        pngs = sorted((root / name).glob("*.png")) if (root / name).is_dir() else []
        sec.blocks.extend(study_blocks(name, obj if isinstance(obj, Mapping) else {}, pngs))
    if failed:
        sec.blocks.append(Table("Studies that failed", ("study", "error"), tuple(failed)))
    if missing:
        sec.blocks.append(Text("Missing study results: " + ", ".join(missing)))
    return sec


def build_content(
    *,
    cfg: Mapping[str, Any],
    config_file: str | None,
    analyses: Sequence[str | Path],
    tracks: Sequence[str | Path],
    trajectories: Sequence[str | Path],
    studies_dir: str | Path | None,
    studies: Sequence[str],
    inputs: Sequence[str | Path],
    peak_to_peak: str | Path,
    summary: str | Path,
    rejected: str | Path,
    plan: str | Path | None = None,
    sheet: str | Path | None = None,
    snakemake_version: str | None = None,
) -> ReportContent:
    """Gather every section of the summary report (see the module docstring).

    Parameters
    ----------
    cfg : mapping
        The resolved config (``analysis.window_s`` [s] for the windows drawn).
    analyses, tracks : sequence of path
        The takes' analysis JSONs and tracks.
    trajectories : sequence of path
        The loop's robot files (main files and probes, sidecars beside them).
    peak_to_peak, summary, rejected, plan : path
        The result tables; ``plan`` is ``next_trials.csv`` (None: the report says
        which file to play from the loop's files alone, without the takes list).
    sheet : path, optional
        The trials sheet, listed with the inputs (the tables already carry each
        take's cast, iteration and purpose).
    """
    peak_rows, summ_rows, rej_rows = (
        _read_csv(peak_to_peak),
        _read_csv(summary),
        _read_csv(rejected),
    )
    plan_rows = _read_csv(plan) if plan is not None else None
    recs = _records(analyses, peak_rows)
    states = loop_states(summ_rows, peak_rows, plan_rows, trajectories)
    window_s = float((cfg.get("analysis") or {}).get("window_s") or 1.2)
    synthetic = any("results/synthetic" in Path(p).as_posix() for p in inputs)
    first = Section(
        "At a glance: where each cast's loop stands",
        first_page_blocks(
            states=states,
            peak_rows=peak_rows,
            summary_rows=summ_rows,
            rejected_rows=rej_rows,
            plan_rows=plan_rows,
            synthetic=synthetic,
        ),
        key="at-a-glance",
    )
    tables = [p for p in (peak_to_peak, summary, rejected, plan) if p]
    prov = provenance_section(
        cfg=cfg,
        config_file=config_file,
        inputs=[*inputs, *([sheet] if sheet and Path(sheet).is_file() else [])],
        snakemake_version=snakemake_version,
        tables=tables,
        sha256=sha256_file,
    )
    return ReportContent(
        "flycast-analysis: summary report",
        "The lab's loop of robot files for a fly rod's cast: the residual vibration of the "
        "rod tip per iteration, the best file so far and the takes to record next; after "
        "Hakamata, Endo and Sugahara, Robotics 2026, 15, 42.",
        [
            first,
            _trials_section(recs, tracks, states, rej_rows, peak_rows, summ_rows, window_s),
            trajectory_section(trajectories),
            _studies_section(studies_dir, studies),
            prov,
        ],
    )
