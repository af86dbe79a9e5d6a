"""The report's section on the loop's files: how each iteration's robot file was designed.

Per cast, one row per iteration's file (the update, its base, the correction,
the details the sidecar records), the twin's calibration and how well it
predicts the takes, and every file with its probes; all read from the files'
sidecars, nothing recomputed.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..iteration import PROBES
from . import _figures as F
from ._first_page import playback_summary
from ._loop_state import cast_order, loop_file
from ._model import (
    Block,
    Heading,
    Links,
    Section,
    Table,
    Text,
    figure_block,
    file_link,
    fixed,
    fmt,
)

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


def trajectory_section(trajectories: Sequence[str | Path]) -> Section:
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
