"""What the summary report says, built once: the sections of :class:`ReportContent`.

The order is the reading order of both files: the first page (the lab's
question answered beside the paper's Table 3), the trials (per-trial table,
Figs. 12-13 analogs, ω_n and ζ), the shaped trajectories, the simulation
studies (each through its registered view, :mod:`.study_views`), and the
Methods/Provenance appendix (the resolved config printed once, inputs with
checksums). Numbers come from the result tables (the first page agrees with
``results/tables/*.csv`` by construction), the per-trial analysis JSONs, the
trajectory sidecars and the study JSONs; nothing is recomputed here except
the nominal trajectory drawn beside each shaped one.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from . import _figures as F
from ._first_page import FLAG_COLUMNS, cast_order, first_page_blocks, playback_summary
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
)
from ._provenance import provenance_section
from ._study_views import study_blocks
from ._tables import CONDITIONS, load_analyses, read_trials_sheet, trial_metadata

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


def _records(analyses: Sequence[str | Path], sheet: str | Path | None) -> list[dict[str, Any]]:
    recs = load_analyses(sorted(Path(a) for a in analyses))
    rows = read_trials_sheet(sheet)
    for r in recs:
        meta = trial_metadata(str(r["trial"]), rows)
        r["_cast"], r["_condition"], r["_iteration"] = meta.cast, meta.condition, meta.iteration
    order = cast_order({str(r["_cast"]) for r in recs})
    recs.sort(
        key=lambda r: (
            order.index(str(r["_cast"])),
            CONDITIONS.index(r["_condition"]) if r["_condition"] in CONDITIONS else 9,
            r["_iteration"],
            r["trial"],
        )
    )
    return recs


def _trial_table(
    recs: Sequence[Mapping[str, Any]], peak_rows: Sequence[Mapping[str, str]]
) -> Table:
    """One row per accepted trial: peak-to-peak, ω_n ± se, ζ ± se, t_RSP (+ any flag columns)."""
    by_trial = {r["trial"]: r for r in peak_rows}
    flag_cols = [c for c in FLAG_COLUMNS if any(c in r for r in peak_rows)]
    rows = []
    for r in recs:
        if r.get("status") == "rejected":
            continue
        wn, wn_se, z, z_se = F.modal_values(r)
        row = by_trial.get(str(r["trial"]), {})
        p2p = row.get("peak_to_peak_m") or r.get("peak_to_peak_m")
        cells = [
            str(r["trial"]),
            str(r["_cast"]),
            str(r["_condition"]),
            fixed(float(p2p), 3) if p2p not in (None, "") else "not measured",
            f"{fixed(wn, 2)} ± {fixed(wn_se, 2)}",
            f"{fixed(z, 4)} ± {fixed(z_se, 4)}",
            fixed(r.get("rsp_time_s"), 3),
        ]
        for c in flag_cols:
            cells.append(str(row.get(c) or "no warning"))
        rows.append(tuple(cells))
    return Table(
        "Every accepted trial",
        (
            "trial",
            "cast",
            "condition",
            "peak-to-peak [m]",
            "ω_n ± se [rad/s]",
            "ζ ± se [-]",
            "t_RSP [s]",
            *flag_cols,
        ),
        tuple(rows),
        "se: standard error of the trial's fit. The per-trial rows of "
        "results/tables/peak_to_peak.csv, with ω_n from the analysis JSONs.",
        key="trials",
    )


def _cast_figures(recs: Sequence[Mapping[str, Any]], tracks: Sequence[str | Path]) -> list[Block]:
    by_trial = {Path(p).stem: Path(p) for p in tracks}
    casts = cast_order({str(r["_cast"]) for r in recs if r.get("status") != "rejected"})
    out: list[Block] = []
    for cast in casts:
        views: dict[str, tuple[str, F.TrackView, float | None]] = {}
        for cond in CONDITIONS:
            for r in recs:
                if r["_cast"] != cast or r["_condition"] != cond or r.get("status") == "rejected":
                    continue
                path = by_trial.get(str(r["trial"]))
                if path is None or not path.is_file():
                    continue
                view = F.track_view(pd.read_parquet(path))
                if view is not None:
                    t_stop = r.get("arm_stop_time_s")
                    views[cond] = (
                        str(r["trial"]),
                        view,
                        t_stop if isinstance(t_stop, float) else None,
                    )
                    break
        if views:
            shown = ", ".join(f"{c}: {v[0]}" for c, v in views.items())
            out.append(
                figure_block(
                    f"Cast '{cast}': rod and tip before and after shaping (Figs. 12-13 analog)",
                    F.cast_figure(cast, views),
                    f"Rod configurations at the start and at the two ends of the peak-to-peak, "
                    f"the tip path and the tip's x(t), y(t) of the first accepted trial of each "
                    f"condition ({shown}); the two ends of the peak-to-peak are marked, as the "
                    "paper's green points in Figs. 12-13.",
                    f"Four panels for cast {cast}: rod configurations, tip path, tip x and y "
                    "against time, before shaping in orange and after in blue.",
                    name=f"cast-{cast}",
                )
            )
    if not out:
        out.append(Text("No accepted trial has a track to draw."))
    return out


def _modal_comparison(ok: Sequence[Mapping[str, Any]]) -> str:
    """One sentence: mean ω_n and ζ before and after shaping, over all casts."""
    means = {}
    for cond in CONDITIONS:
        vals = [F.modal_values(r) for r in ok if r["_condition"] == cond]
        wn = [v[0] for v in vals if math.isfinite(v[0])]
        z = [v[2] for v in vals if math.isfinite(v[2])]
        if wn and z:
            means[cond] = (sum(wn) / len(wn), sum(z) / len(z))
    if len(means) < 2:
        return ""
    (wb, zb), (wa, za) = means["before"], means["after"]
    why = (
        "; the larger apparent ζ after shaping is the correction taking energy out of the "
        "swing after the RSP, not a change of the rod"
        if za > zb
        else ""
    )
    return (
        f"Mean over trials: ω_n {wb:.2f} → {wa:.2f} rad/s, ζ {zb:.3f} → {za:.3f} "
        f"(before → after){why}."
    )


def _trials_section(
    recs: Sequence[Mapping[str, Any]],
    tracks: Sequence[str | Path],
    peak_rows: Sequence[Mapping[str, str]],
) -> Section:
    sec = Section("Trials: before and after shaping", key="trials")
    ok = [r for r in recs if r.get("status") != "rejected"]
    if not ok:
        sec.blocks.append(Text("No accepted trial."))
        return sec
    sec.blocks.append(_trial_table(recs, peak_rows))
    sec.blocks.extend(_cast_figures(recs, tracks))
    sec.blocks.append(
        figure_block(
            "ω_n and ζ per trial",
            F.modal_figure(ok, [str(r["trial"]) for r in ok]),
            "The identified natural frequency and damping ratio of each accepted trial with "
            "±1 standard error. " + _modal_comparison(ok),
            "Two dot plots with error bars: natural frequency in rad/s and damping ratio per "
            "trial, before in orange and after in blue.",
            name="modal",
        )
    )
    return sec


def _sidecar_rows(meta: Mapping[str, Any]) -> tuple[tuple[str, str], ...]:
    """The numbers a reader needs from a trajectory sidecar (the full file is linked)."""
    ident = meta.get("identified") or {}
    sh = meta.get("shaping") or {}
    step = meta.get("step") or {}
    corr = step.get("correction") or {}
    tr = meta.get("trajectory") or {}
    src = meta.get("source") or {}
    rows = [
        ("iteration", fmt(meta.get("iteration"))),
        (
            "shaped from",
            f"{src.get('n_trials', len(src.get('trials') or []))} trials "
            f"({src.get('combined_by', 'combined')})",
        ),
        (
            "model (ω_n, ζ, L2)",
            f"{fixed(ident.get('omega_n_rad_s'), 3)} rad/s, {fixed(ident.get('zeta'), 4)}, "
            f"{fixed(ident.get('L2_m'), 3)} m",
        ),
        (
            "state at the RSP (δ0, dδ/dt at 0)",
            f"{fixed(ident.get('delta0'), 4)} rad, {fixed(ident.get('delta_dot0'), 3)} rad/s "
            f"at t_s = {fixed(step.get('t_s'), 3)} s",
        ),
        (
            "shaping (γ_in, β, m, terminal)",
            f"{fmt(sh.get('gamma_in'))}, {fmt(sh.get('beta'))}, {fmt(sh.get('m'))}, "
            f"{sh.get('terminal', 'not recorded')}",
        ),
        (
            "interval T",
            f"{fixed(step.get('T_s'), 3)} s"
            + (f" ({sh['interval_reading']})" if sh.get("interval_reading") else ""),
        ),
        (
            "correction",
            f"peak {fixed(corr.get('u_corr_peak_rad_s2'), 1)} rad/s², "
            f"cost {fmt(corr.get('cost'))}, "
            f"KKT condition {fmt(corr.get('kkt_condition'), 2)}, constraint residual "
            f"{fmt(corr.get('constraint_residual'), 2)}",
        ),
        (
            "file",
            f"{tr.get('file', 'not recorded')}: {fmt(tr.get('n_rows'))} rows at "
            f"{fmt(tr.get('controller_rate_hz'))} Hz to {fixed(tr.get('t_end_s'), 3)} s; "
            f"checks {tr.get('checks', 'not recorded')}",
        ),
        ("CSV SHA-256", str(tr.get("csv_sha256", "not recorded"))),
    ]
    play = playback_summary(meta)
    if play:
        rows.append(("simulated playback of the file", play))
    return tuple(rows)


def _trajectory_caption(
    cast: str,
    t: np.ndarray,
    shaped: np.ndarray,
    nominal: np.ndarray | None,
    t_s: Any,
) -> str:
    """What the trajectory figure shows, and where shaped and nominal differ [deg]."""
    head = f"The wrist angle and velocity of the written file against the nominal cast '{cast}'."
    if nominal is None or not isinstance(t_s, float) or not math.isfinite(t_s):
        return head + " The nominal cast is not a preset of the config: shaped trajectory only."
    diff = np.degrees(np.abs(shaped - nominal))
    pre = float(diff[t < t_s].max()) if (t < t_s).any() else 0.0
    post = float(diff[t >= t_s].max()) if (t >= t_s).any() else 0.0
    return (
        head + f" They differ by at most {pre:.2g}° before the RSP (t_s = {t_s:.3f} s) and "
        f"by up to {post:.1f}° after it, where the correction re-accelerates the wrist "
        "(the rebound of the paper's section 5.4)."
    )


def _trajectory_section(trajectories: Sequence[str | Path], cfg: Mapping[str, Any]) -> Section:
    from ..sim import cast_from_config

    sec = Section("Shaped trajectories written for the robot", key="trajectories")
    if not trajectories:
        sec.blocks.append(
            Text(
                "No trajectory was shaped (workflow.shaping is off, "
                "or no cast has 'before' trials)."
            )
        )
    order = cast_order({Path(p).stem.rsplit("_iter", 1)[0] for p in trajectories})
    paths = sorted(
        (Path(p) for p in trajectories),
        key=lambda p: (order.index(p.stem.rsplit("_iter", 1)[0]), p.name),
    )
    for path in paths:
        df = pd.read_csv(path)
        t = df["t_s"].to_numpy(np.float64)
        cast = path.stem.rsplit("_iter", 1)[0]
        nominal = nominal_rate = None
        if cast in (cfg.get("casts") or {}):
            q, qd, _ = cast_from_config(cfg, cast).evaluate(t)
            nominal, nominal_rate = q[:, 2], qd[:, 2]
        sec.blocks.append(Heading(f"{path.name} (cast '{cast}')"))
        side = path.with_suffix(".json")
        meta = json.loads(side.read_text(encoding="utf-8")) if side.is_file() else {}
        t_s = (meta.get("step") or {}).get("t_s")
        sec.blocks.append(
            figure_block(
                f"Wrist trajectory {path.stem}: nominal and shaped",
                F.trajectory_figure(
                    path.stem,
                    t,
                    df["theta_w_rad"].to_numpy(np.float64),
                    df["omega_w_rad_s"].to_numpy(np.float64),
                    nominal,
                    nominal_rate,
                ),
                _trajectory_caption(cast, t, df["theta_w_rad"].to_numpy(np.float64), nominal, t_s),
                f"Two line plots against time: wrist angle in degrees and wrist velocity in "
                f"degrees per second, nominal in orange and shaped in blue, for cast {cast}.",
                name=f"trajectory-{path.stem}",
            )
        )
        if meta:
            sec.blocks.append(
                Table(
                    f"Sidecar {side.name}, summarised",
                    ("item", "value"),
                    _sidecar_rows(meta),
                    key=f"sidecar-{path.stem}",
                )
            )
        sec.blocks.append(
            Links("Full files", (("trajectory CSV", str(path)), ("sidecar JSON", str(side))))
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
    sheet: str | Path | None = None,
    snakemake_version: str | None = None,
) -> ReportContent:
    """Gather every section of the summary report (see the module docstring)."""
    peak_rows, summ_rows, rej_rows = (
        _read_csv(peak_to_peak),
        _read_csv(summary),
        _read_csv(rejected),
    )
    recs = _records(analyses, sheet)
    synthetic = any("results/synthetic" in Path(p).as_posix() for p in inputs)
    first = Section(
        "At a glance: residual vibration before and after shaping",
        first_page_blocks(
            records=recs,
            peak_rows=peak_rows,
            summary_rows=summ_rows,
            rejected_rows=rej_rows,
            trajectories=trajectories,
            synthetic=synthetic,
        ),
        key="at-a-glance",
    )
    prov = provenance_section(
        cfg=cfg,
        config_file=config_file,
        inputs=inputs,
        snakemake_version=snakemake_version,
        tables=[p for p in (peak_to_peak, summary, rejected) if p],
        sha256=sha256_file,
    )
    return ReportContent(
        "flycast-analysis: summary report",
        "Residual vibration of a fly rod's tip before and after trajectory shaping; a "
        "reproduction of Hakamata, Endo and Sugahara, Robotics 2026, 15, 42.",
        [
            first,
            _trials_section(recs, tracks, peak_rows),
            _trajectory_section(trajectories, cfg),
            _studies_section(studies_dir, studies),
            prov,
        ],
    )
