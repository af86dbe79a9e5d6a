"""What the summary report says: sections of text, tables and figures, built once.

The HTML and the PDF writers render the same :class:`ReportContent`, so the
two files have the same content. Numbers come from the result tables (the
Table 3 analog agrees with ``results/tables/*.csv`` by construction) and the
per-trial analysis JSONs; nothing is recomputed here except the nominal
trajectory drawn beside each shaped one.
"""

from __future__ import annotations

import csv
import datetime as _dt
import hashlib
import json
import math
import platform
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from .. import __version__
from ..config import config_hash
from ..tables import CONDITIONS, load_analyses, read_trials_sheet, trial_metadata
from . import figures as F


@dataclass(frozen=True)
class Text:
    """A paragraph."""

    text: str


@dataclass(frozen=True)
class Table:
    """A table of strings (already formatted) with a title and an optional note."""

    title: str
    columns: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    note: str = ""


@dataclass(frozen=True)
class FigureItem:
    """A figure with a title; ``png`` set for an image a study wrote itself."""

    title: str
    figure: Figure | None = None
    png: bytes | None = None
    caption: str = ""


Block = Text | Table | FigureItem


@dataclass
class Section:
    """A titled list of blocks."""

    title: str
    blocks: list[Block] = field(default_factory=list)


@dataclass
class ReportContent:
    """Everything the report shows, in order."""

    title: str
    sections: list[Section]


def _read_csv(path: str | Path | None) -> list[dict[str, str]]:
    if path is None or not Path(path).is_file():
        return []
    with open(path, encoding="utf-8", newline="") as fh:
        return list(csv.DictReader(fh))


def _mm(text: str) -> str:
    try:
        v = float(text)
    except ValueError:
        return ""
    return f"{v * 1e3:.2f}" if math.isfinite(v) else ""


def _fmt(v: Any, digits: int = 4) -> str:
    if isinstance(v, bool) or v is None:
        return "" if v is None else str(v)
    if isinstance(v, int | float):
        return f"{v:.{digits}g}" if math.isfinite(v) else ""
    return str(v)


def sha256_file(path: str | Path) -> str:
    """SHA-256 of a file [hex], read in blocks."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def table3(
    peak_rows: Sequence[Mapping[str, str]], summary_rows: Sequence[Mapping[str, str]]
) -> list[Table]:
    """The Table 3 analog: per cast, each trial before/after [mm], the means, the reduction."""
    out = []
    for cast in sorted({r["cast"] for r in peak_rows}):
        by = {
            c: [r for r in peak_rows if r["cast"] == cast and r["condition"] == c]
            for c in CONDITIONS
        }
        n = max(len(v) for v in by.values())
        rows = []
        for i in range(n):
            cells = [f"trial {i + 1}"]
            for c in CONDITIONS:
                r = by[c][i] if i < len(by[c]) else None
                cells.append(f"{_mm(r['peak_to_peak_m'])} ({r['trial']})" if r else "")
            rows.append(tuple(cells))
        summ = {r["condition"]: r for r in summary_rows if r["cast"] == cast}
        mean = ["mean"] + [_mm(summ[c]["mean_m"]) if c in summ else "" for c in CONDITIONS]
        sd = ["sd"] + [_mm(summ[c]["sd_m"]) if c in summ else "" for c in CONDITIONS]
        red = summ.get("after", {}).get("reduction_pct", "")
        red_text = f"{float(red):.1f} %" if red else ""
        rows += [tuple(mean), tuple(sd), ("reduction", "", red_text)]
        out.append(
            Table(
                f"Peak-to-peak amplitude of the rod tip, cast '{cast}' [mm]",
                ("", "before", "after"),
                tuple(rows),
                "reduction = 100 (1 - mean after / mean before), from the unrounded values",
            )
        )
    return out


def _records(analyses: Sequence[str | Path], sheet: str | Path | None) -> list[dict[str, Any]]:
    recs = load_analyses(sorted(Path(a) for a in analyses))
    rows = read_trials_sheet(sheet)
    for r in recs:
        meta = trial_metadata(str(r["trial"]), rows)
        r["_cast"], r["_condition"], r["_iteration"] = meta.cast, meta.condition, meta.iteration
    recs.sort(
        key=lambda r: (
            r["_cast"],
            CONDITIONS.index(r["_condition"]) if r["_condition"] in CONDITIONS else 9,
            r["_iteration"],
            r["trial"],
        )
    )
    return recs


def _cast_section(recs: Sequence[Mapping[str, Any]], tracks: Sequence[str | Path]) -> Section:
    sec = Section("Rod and tip motion per cast (Figs. 12-13 analog)")
    by_trial = {Path(p).stem: Path(p) for p in tracks}
    casts = sorted({str(r["_cast"]) for r in recs if r.get("status") != "rejected"})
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
            sec.blocks.append(
                FigureItem(
                    f"Cast '{cast}'",
                    F.cast_figure(cast, views),
                    caption="The first accepted trial of each condition. Rod configurations at "
                    "the cast start and at the two ends of the peak-to-peak amplitude (the "
                    "diameter of the tip positions in the window after the arm stop).",
                )
            )
    if not sec.blocks:
        sec.blocks.append(Text("No accepted trial has a track to draw."))
    return sec


def _modal_section(recs: Sequence[Mapping[str, Any]]) -> Section:
    sec = Section("Second-order model per trial: ω_n and ζ")
    ok = [r for r in recs if r.get("status") != "rejected"]
    if not ok:
        sec.blocks.append(Text("No accepted trial."))
        return sec
    sec.blocks.append(
        FigureItem("ω_n and ζ per trial", F.modal_figure(ok, [str(r["trial"]) for r in ok]))
    )
    rows = []
    for r in ok:
        wn, wn_se, z, z_se = F.modal_values(r)
        rows.append(
            (
                str(r["trial"]),
                str(r["_cast"]),
                str(r["_condition"]),
                _fmt(wn),
                _fmt(wn_se, 2),
                _fmt(z),
                _fmt(z_se, 2),
                _fmt(r.get("f_d_hz")),
                _fmt(r.get("L2_m")),
                _fmt(r.get("rsp_time_s")),
                str(len(r.get("warnings") or [])),
            )
        )
    sec.blocks.append(
        Table(
            "Identified parameters",
            (
                "trial",
                "cast",
                "condition",
                "ω_n [rad/s]",
                "± se",
                "ζ [-]",
                "± se",
                "f_d [Hz]",
                "L2 [m]",
                "t_RSP [s]",
                "warnings",
            ),
            tuple(rows),
            "se: standard error of the fit (stderr of the analysis JSON).",
        )
    )
    warn_rows = [(str(r["trial"]), str(w)) for r in ok for w in (r.get("warnings") or [])]
    if warn_rows:
        sec.blocks.append(Table("Data-quality warnings", ("trial", "warning"), tuple(warn_rows)))
    return sec


def _trajectory_section(trajectories: Sequence[str | Path], cfg: Mapping[str, Any]) -> Section:
    from ..sim.casts import cast_from_config

    sec = Section("Shaped trajectories")
    if not trajectories:
        sec.blocks.append(
            Text(
                "No trajectory was shaped (workflow.shaping is off, "
                "or no cast has 'before' trials)."
            )
        )
    for path in sorted(Path(p) for p in trajectories):
        df = pd.read_csv(path)
        t = df["t_s"].to_numpy(np.float64)
        cast = path.stem.rsplit("_iter", 1)[0]
        nominal = nominal_rate = None
        if cast in (cfg.get("casts") or {}):
            q, qd, _ = cast_from_config(cfg, cast).evaluate(t)
            nominal, nominal_rate = q[:, 2], qd[:, 2]
        sec.blocks.append(
            FigureItem(
                path.name,
                F.trajectory_figure(
                    path.stem,
                    t,
                    df["theta_w_rad"].to_numpy(np.float64),
                    df["omega_w_rad_s"].to_numpy(np.float64),
                    nominal,
                    nominal_rate,
                ),
                caption=f"{path}: the wrist joint; 'before' is the nominal cast preset '{cast}'.",
            )
        )
        side = path.with_suffix(".json")
        if side.is_file():
            rows = _flatten(json.loads(side.read_text(encoding="utf-8")))
            if rows:
                sec.blocks.append(Table(f"{side.name}", ("key", "value"), tuple(rows[:40])))
    return sec


def _flatten(obj: Any, prefix: str = "") -> list[tuple[str, str]]:
    """Scalars and short numeric lists of a JSON object as (dotted key, text) rows."""
    rows: list[tuple[str, str]] = []
    if isinstance(obj, Mapping):
        for k in sorted(obj):
            rows += _flatten(obj[k], f"{prefix}.{k}" if prefix else str(k))
    elif isinstance(obj, list):
        if len(obj) <= 8 and all(not isinstance(v, Mapping | list) for v in obj):
            rows.append((prefix, ", ".join(_fmt(v) for v in obj)))
        else:
            rows.append((prefix, f"[{len(obj)} entries]"))
    else:
        rows.append((prefix, _fmt(obj)))
    return rows


def _record_tables(name: str, obj: Any) -> list[Table]:
    """Lists of records (dicts with the same keys) in a study JSON, as tables."""
    out = []
    if isinstance(obj, Mapping):
        for k in sorted(obj):
            v = obj[k]
            if (
                isinstance(v, list)
                and v
                and len(v) <= 60
                and all(isinstance(e, Mapping) for e in v)
            ):
                cols = tuple(str(c) for c in v[0])
                if all(tuple(str(c) for c in e) == cols for e in v) and len(cols) <= 12:
                    rows = tuple(
                        tuple(
                            _fmt(e[c]) if not isinstance(e[c], list | Mapping) else "…"
                            for c in v[0]
                        )
                        for e in v
                    )
                    out.append(Table(f"{name}: {k}", cols, rows))
    return out


def _studies_section(studies_dir: str | Path | None, names: Sequence[str]) -> Section:
    sec = Section("Simulation studies (Table 2 and Figs. 6-10 analogs)")
    if not names:
        sec.blocks.append(
            Text("The simulation studies are switched off (workflow.studies: false).")
        )
        return sec
    missing: list[str] = []
    failed: list[tuple[str, str]] = []
    root = Path(studies_dir) if studies_dir else None
    for name in names:
        js = root / f"{name}.json" if root else None
        pngs = sorted((root / name).glob("*.png")) if root and (root / name).is_dir() else []
        if js is None or not js.is_file():
            missing.append(name)
            continue
        obj = json.loads(js.read_text(encoding="utf-8"))
        if isinstance(obj, Mapping) and obj.get("status") == "failed":
            failed.append((name, str(obj.get("error", ""))))
            continue
        tables = _record_tables(name, obj)
        sec.blocks.extend(tables)
        scalars = [r for r in _flatten(obj) if not r[1].startswith("[")]
        if scalars:
            sec.blocks.append(
                Table(
                    f"{name}: values",
                    ("key", "value"),
                    tuple(scalars[:60]),
                    "" if len(scalars) <= 60 else f"first 60 of {len(scalars)}",
                )
            )
        for png in pngs:
            sec.blocks.append(FigureItem(f"{name}: {png.name}", png=png.read_bytes()))
        if not pngs:
            sec.blocks.append(Text(f"Study '{name}' wrote no PNG figure."))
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
    overview = Section(
        "Overview",
        [
            Text(
                f"{len(recs)} trials: {len(peak_rows)} accepted, {len(rej_rows)} rejected. "
                + (
                    "The trials are synthetic (the bundled simulator with perturbed rod "
                    "parameters and marker noise), because the raw folder holds no take."
                    if synthetic
                    else "The trials are the Motive takes of the raw folder."
                )
            )
        ],
    )
    t3 = Section("Residual vibration before and after shaping (Table 3 analog)")
    t3.blocks.extend(table3(peak_rows, summ_rows) or [Text("No accepted trial.")])
    # Warnings of the tables (a cast whose trials disagree on the markers, a tip
    # chosen by heuristic, data-quality notes), so that no flagged mean goes unseen.
    flagged = [(r["cast"], r["condition"], r["warning"]) for r in summ_rows if r.get("warning")] + [
        (r["trial"], "trial", r["warnings"]) for r in peak_rows if r.get("warnings")
    ]
    if flagged:
        t3.blocks.append(
            Table("Warnings on these results", ("cast or trial", "row", "warning"), tuple(flagged))
        )
    rej = Section("Rejected trials")
    rej.blocks.append(
        Table(
            "Trials the analysis refused",
            ("trial", "error"),
            tuple((r["trial"], r["error"]) for r in rej_rows),
        )
        if rej_rows
        else Text("No trial was rejected.")
    )
    prov = Section("Provenance")
    prov.blocks.append(
        Table(
            "Run",
            ("item", "value"),
            (
                ("flycast-analysis version", __version__),
                ("config file", str(config_file or "(package defaults)")),
                ("config hash", config_hash(cfg)),
                ("snakemake version", snakemake_version or "(not run by snakemake)"),
                ("python", platform.python_version()),
                # A provenance timestamp: only in the report, never in the tables.
                ("generated (UTC)", _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M:%S")),
            ),
        )
    )
    prov.blocks.append(
        Table(
            "Input takes (SHA-256)",
            ("file", "sha256"),
            tuple(
                (str(p), sha256_file(p) if Path(p).is_file() else "(not a regular file)")
                for p in sorted(map(str, inputs))
            ),
        )
    )
    return ReportContent(
        "flycast-analysis: summary report",
        [
            overview,
            t3,
            _cast_section(recs, tracks),
            _modal_section(recs),
            _trajectory_section(trajectories, cfg),
            _studies_section(studies_dir, studies),
            rej,
            prov,
        ],
    )
