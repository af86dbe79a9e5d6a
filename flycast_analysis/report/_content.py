"""What the summary report says, built once: the sections of :class:`ReportContent`.

The order is the reading order of both files: the first page (where each
cast's loop stands, the best file so far and the takes to record next,
beside the paper's Table 3), the takes (one row per take, the model per
iteration, Figs. 12-13 analogs with the measurement windows, ω_n and ζ), the
loop's files (how each iteration's file was designed: the update, its base,
the twin's calibration and how well it predicts the takes), the simulation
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

from ..iteration import PROBES
from . import _figures as F
from ._first_page import first_page_blocks, flagged_rows, playback_summary
from ._loop_state import CastState, cast_order, loop_file, loop_states, number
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
    file_link,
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


# ------------------------------------------------------------ the loop's files
_KIND = {"commanded": "commanded cast", "design": "design", "step_back": "step back"}


def _kind_text(loop: Mapping[str, Any], side: Mapping[str, Any]) -> str:
    if side.get("status") == "refused":
        return "refused"
    kind = str(loop.get("kind") or "not recorded")
    text = _KIND.get(kind, kind)
    frac = loop.get("step_fraction")
    if kind == "step_back" and isinstance(frac, int | float):
        text += f" ({frac:g} of the step)"
    return text


def _base_text(loop: Mapping[str, Any], side: Mapping[str, Any]) -> str:
    if side.get("status") == "refused":
        return "none (no file)"
    src = loop.get("source") or {}
    if loop.get("kind") == "commanded":
        if src.get("kind") == "preset":
            return f"the cast preset '{src.get('cast', side.get('cast', ''))}'"
        return f"the lab's file {src.get('file') or src.get('path') or 'not recorded'}"
    base = loop.get("base_iteration")
    return f"iteration {base}" if isinstance(base, int) else "not recorded"


def _correction_text(loop: Mapping[str, Any], side: Mapping[str, Any]) -> str:
    if side.get("status") == "refused":
        return "none (no file)"
    deg = loop.get("peak_correction_deg")
    if isinstance(deg, int | float) and math.isfinite(deg):
        rate = loop.get("peak_correction_rate_deg_s")
        tail = f", {rate:.0f}°/s" if isinstance(rate, int | float) else ""
        return f"{deg:.1f}°{tail}"
    step = (loop.get("step") or {}).get("correction") or {}
    acc = step.get("u_corr_peak_rad_s2")
    if isinstance(acc, int | float):
        return f"{acc:.1f} rad/s² (wrist acceleration)"
    return (
        "no correction (the commanded cast)" if loop.get("kind") == "commanded" else "not recorded"
    )


def _details_text(loop: Mapping[str, Any]) -> str:
    """What the update itself records, in one line (the twin has its own tables)."""
    ident = loop.get("identified") or {}
    if ident:
        return (
            f"model from {len(ident.get('takes') or [])} takes: ω_n "
            f"{fixed(ident.get('omega_n_rad_s'), 2)} rad/s, ζ {fmt(ident.get('zeta'), 3)}, "
            f"t_RSP {fixed(ident.get('rsp_time_s'), 3)} s"
        )
    ilc = loop.get("ilc")
    if isinstance(ilc, Mapping):
        return (
            f"ILC on the mode f_n {fixed(ilc.get('mode_f_n_hz'), 3)} Hz, ζ "
            f"{fmt(ilc.get('mode_zeta'), 3)}, gain κ {fmt(ilc.get('kappa'), 3)}"
        )
    if isinstance(ilc, str):
        return ilc
    if loop.get("twin"):
        return "the twin (tables below)"
    if loop.get("blend_of"):
        return f"a blend of iterations {', '.join(str(b) for b in loop['blend_of'])}"
    return "no details recorded"


#: The takes' purposes in the order the tables list them.
_PURPOSE_ORDER = {p: i for i, p in enumerate(("repeat", *PROBES))}

#: Details cells that say nothing beyond the other tables (the column is then left out).
_NO_DETAILS = frozenset({"no details recorded", "the twin (tables below)"})


def _loop_table(cast: str, files: Sequence[tuple[int, Path, dict[str, Any]]]) -> Table:
    rows: list[tuple[str, ...]] = []
    for k, path, side in files:
        loop = side.get("loop") or {}
        why = str(side.get("refused") or loop.get("why") or "")
        rows.append(
            (
                str(k),
                path.name,
                str(loop.get("update") or side.get("update") or "not recorded"),
                _kind_text(loop, side),
                _base_text(loop, side),
                _correction_text(loop, side),
                _details_text(loop),
                why or ("the loop's start" if k == 0 else "not recorded"),
            )
        )
    cols = ["iteration", "file", "update", "kind", "from", "peak correction", "details", "why"]
    if all(r[6] in _NO_DETAILS for r in rows):  # the twin's are in its own tables
        rows = [(*r[:6], *r[7:]) for r in rows]
        cols.remove("details")
    return Table(
        f"Cast '{cast}': how each file was made",
        tuple(cols),
        tuple(rows),
        "From each file's sidecar (its loop block). kind: design (the update applied to the "
        "best iteration so far) or step back (after an iteration the loop refused: the best "
        "file plus a fraction of the refused step). Peak correction: the largest change of the "
        "wrist angle from the commanded cast, and of its rate.",
        key=f"loop-{cast}",
    )


def _cal_cells(cal: Mapping[str, Any], twin: Mapping[str, Any]) -> tuple[str, ...]:
    """The calibration's cells: scales, residual before → after, tracks, modes, interval."""
    return (
        ", ".join(f"{float(x):.3f}" for x in cal.get("stiffness_scale") or []) or "not recorded",
        fixed(cal.get("damping_scale"), 3),
        f"{fixed(cal.get('rms_start_m'), 4)} → {fixed(cal.get('rms_m'), 4)}",
        f"{fmt(cal.get('n_tracks'))} ({fmt(cal.get('evaluations'))} evaluations)",
        f"{fixed(twin.get('twin_first_mode_hz'), 3)} ({fixed(twin.get('model_first_mode_hz'), 3)})",
        f"{fixed(twin.get('t_s'), 3)}, {fixed(twin.get('T_s'), 3)}",
    )


def _twin_tables(cast: str, files: Sequence[tuple[int, Path, dict[str, Any]]]) -> list[Block]:
    """The twin's calibration per file, and how well the twin predicted each file's base takes."""
    cal_rows: list[tuple[str, ...]] = []
    design_rows: list[tuple[str, ...]] = []
    for k, _, side in files:
        twin = (side.get("loop") or {}).get("twin")
        if not isinstance(twin, Mapping):
            continue
        cells = _cal_cells(twin.get("calibration") or {}, twin)
        if cal_rows and cal_rows[-1][1:] == cells:
            # a later file restores the same twin: one row for the run of iterations
            first = cal_rows[-1][0].split("-")[0].split()[-1]
            cal_rows[-1] = (f"{first}-{k}", *cells)
        else:
            cal_rows.append((str(k), *cells))
        design = (side.get("loop") or {}).get("design") or {}
        offsets = design.get("offsets") or {}
        pred = "; ".join(
            f"{purpose.replace('_', ' ')}: {fixed(o.get('measured_rms_m'), 4)} / "
            f"{fixed(o.get('twin_rms_m'), 4)}"
            for purpose, o in sorted(offsets.items(), key=lambda kv: _PURPOSE_ORDER.get(kv[0], 9))
            if isinstance(o, Mapping)
        )
        design_rows.append(
            (
                str(k),
                fixed(design.get("cost_m"), 4),
                f"{fmt(design.get('evaluations'))}",
                "full step"
                if design.get("cut_to") in (1, 1.0)
                else f"cut to {fmt(design.get('cut_to'), 3)}",
                str(design.get("binding_bound") or "no bound binding"),
                pred or "none (the first design: no takes of a shaped file yet)",
            )
        )
    if not cal_rows:
        return []
    return [
        Table(
            f"Cast '{cast}': the twin of the rod, what its calibration fitted and how well",
            (
                "iteration",
                "stiffness × (per joint)",
                "damping ×",
                "residual rms [m] (model → twin)",
                "tracks",
                "first mode [Hz] twin (model)",
                "t_s, T [s]",
            ),
            tuple(cal_rows),
            "The twin is the rod model with each joint's stiffness and every damper scaled, "
            "fitted to the tip tracks of iteration 0's takes (repeats and probes); residual rms: "
            "the tip's deviation from the takes before (the uncalibrated model) and after the "
            "fit. Later files restore the same twin. t_s, T: the correction starts at the RSP "
            "and lasts T.",
            key=f"twin-{cast}",
        ),
        Table(
            f"Cast '{cast}': the twin's design of each file",
            (
                "iteration",
                "design residual rms [m]",
                "evaluations",
                "step",
                "binding bound",
                "base takes: measured / twin tip rms [m]",
            ),
            tuple(design_rows),
            "Design residual: the rms of the twin's predicted tip deviation over W that the "
            "design minimised (with the measured offsets). Base takes: the rms tip deviation the "
            "base iteration's takes measured against the twin's prediction for them, per purpose; "
            "close numbers mean the twin predicts the lab's rod.",
            key=f"design-{cast}",
        ),
    ]


def _read_side(path: Path) -> dict[str, Any]:
    side = path.with_suffix(".json")
    return json.loads(side.read_text(encoding="utf-8")) if side.is_file() else {}


def _files_table(cast: str, paths: Sequence[Path]) -> Table:
    """One row per iteration: its file, its extent, its probes and the checks of all."""
    groups: dict[int, list[Path]] = {}
    for p in paths:
        parsed = loop_file(p)
        if parsed is not None:
            groups.setdefault(parsed[1], []).append(p)
    rows = []
    for k in sorted(groups):
        files = sorted(groups[k], key=_file_order)
        sides = [_read_side(p) for p in files]
        main, side = files[0], sides[0]
        tr = side.get("trajectory") or {}
        if side.get("status") == "refused":
            rows.append((str(k), main.name, "no file (step refused)", "no probes", "not made"))
            continue
        n_rows, rate = tr.get("n_rows"), tr.get("controller_rate_hz")
        extent = (
            f"{n_rows} rows at {fmt(rate)} Hz to {fixed(tr.get('t_end_s'), 3)} s"
            if n_rows
            else "not recorded"
        )
        probes = ", ".join(
            f"{(loop_file(p) or ('', 0, 'probe'))[2].removeprefix('probe_')} × "
            f"{fmt(sd.get('time_scale'), 3)}"
            for p, sd in zip(files[1:], sides[1:], strict=True)
        )
        checks = {str((sd.get("trajectory") or {}).get("checks", "not recorded")) for sd in sides}
        play = playback_summary(side)
        rows.append(
            (
                str(k),
                main.name,
                extent,
                probes or "no probes",
                "; ".join(sorted(checks)) + (f"; simulated playback {play}" if play else ""),
            )
        )
    return Table(
        f"Cast '{cast}': the robot files",
        ("iteration", "file", "samples", "probes (time ×)", "checks (all files)"),
        tuple(rows),
        "In results/trajectories/; the probes beside each file (NAME_probe_slow.csv, "
        "NAME_probe_fast.csv) are it played slower and faster, for the twin's update. checks: "
        "time monotonic at the controller rate, continuity, joint limits (limits section); a "
        "file that fails one is never written. Each sidecar holds its CSV's SHA-256: the file "
        "the robot plays must have it.",
        key=f"files-{cast}",
    )


def _file_order(path: Path) -> tuple[int, int, str]:
    """Iteration, then the main file before its probes (slow, then fast)."""
    parsed = loop_file(path)
    if parsed is None:
        return (0, 9, path.name)
    order = ("repeat", *PROBES)
    return (parsed[1], order.index(parsed[2]) if parsed[2] in order else 9, parsed[2])


def _trajectory_section(trajectories: Sequence[str | Path]) -> Section:
    from ..errors import FlycastError
    from ..io import read_trajectory_csv

    sec = Section(
        "The loop's files: how each iteration's robot file was designed", key="trajectories"
    )
    by_cast: dict[str, list[Path]] = {}
    for p in trajectories:
        parsed = loop_file(p)
        if parsed is not None:
            by_cast.setdefault(parsed[0], []).append(Path(p))
    if not by_cast:
        sec.blocks.append(
            Text("No robot file was made (workflow.shaping is off, or no cast has a take).")
        )
        return sec
    for cast in cast_order(set(by_cast)):
        paths = sorted(by_cast[cast], key=_file_order)
        mains = []
        for p in paths:
            parsed = loop_file(p)
            if parsed is not None and parsed[2] == "repeat":
                side_p = p.with_suffix(".json")
                side = json.loads(side_p.read_text(encoding="utf-8")) if side_p.is_file() else {}
                mains.append((parsed[1], p, side))
        sec.blocks.append(Heading(f"Cast '{cast}': the loop's files"))
        sec.blocks.append(_loop_table(cast, mains))
        sec.blocks.extend(_twin_tables(cast, mains))
        drawn = []
        for k, p, side in mains:
            if side.get("status") == "refused":
                continue
            try:
                t, q, qd, _, _ = read_trajectory_csv(p)
            except FlycastError:
                continue
            drawn.append((k, t, q[:, 2], qd[:, 2]))
        if drawn:
            sec.blocks.append(
                figure_block(
                    f"Cast '{cast}': the wrist in every iteration's file",
                    F.trajectory_figure(cast, drawn),
                    "The wrist angle and velocity of each iteration's robot file (the probes are "
                    "the same files played slower or faster). The files agree up to the RSP and "
                    "differ after it, where the correction re-accelerates the wrist (the rebound "
                    "of the paper's section 5.4).",
                    f"Two line plots against time: wrist angle in degrees and wrist velocity in "
                    f"degrees per second, one line per iteration of cast {cast}.",
                    name=f"trajectory-{cast}",
                )
            )
        sec.blocks.append(_files_table(cast, paths))
        sec.blocks.append(
            Links(
                f"Cast '{cast}': the files' sidecars",
                tuple(
                    file_link(p.with_suffix(".json").name, p.with_suffix(".json"))
                    for _, p, _ in mains
                ),
            )
        )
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
            _trajectory_section(trajectories),
            _studies_section(studies_dir, studies),
            prov,
        ],
    )
