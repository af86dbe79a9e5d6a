"""The Methods/Provenance appendix: how the numbers were made, printed once.

The resolved config (the package defaults merged with the user's file, as
every step read it) is printed here and nowhere else; the studies' JSONs
repeat it in their ``settings`` blocks, which the report does not show.
"""

from __future__ import annotations

import datetime as _dt
import platform
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from .. import __version__
from ..config import config_hash
from ._model import Links, Section, Table, Text, file_link, fmt

#: The definitions a reader needs to read the numbers (the README has the long form).
METHODS_TEXT: tuple[str, ...] = (
    "Peak-to-peak [m]: the largest distance between two rod-tip positions in the casting plane "
    "(the diameter of the point set) over W = analysis.window_s from the arm stop, the first "
    "time after the RSP from which the handle's angular speed stays below "
    "analysis.arm_stop_threshold_rad_s. RSP: the first zero crossing of the bend after the "
    "cast's maximum loading bend.",
    "Second-order model (section 4.2): the tip's lag deflection over analysis.fit_window_s "
    "after the RSP fitted by nonlinear least squares (analysis.method), giving ω_n, ζ, L2 and "
    "the state at the RSP, each with a standard error from the Jacobian; a take whose model "
    "does not fit keeps its peak-to-peak, without ω_n and ζ.",
    "The loop (flycast_analysis.iteration): iteration 0 plays the commanded cast; the file of "
    "iteration k + 1 is designed from the takes of iterations 0 ... k by the update "
    "loop.update (paper: the paper's section 4 shaping on the identified model; ilc: an "
    "iterative learning step; twin: a correction of the wrist after the RSP designed on a twin "
    "of the rod calibrated to the takes, played also slower and faster, the probes, so the "
    "design holds on a rod whose modes are off). Each iteration is judged against the best so "
    "far: one that measures more than loop.worse_by_points points of iteration 0 above it is "
    "refused, and the next file steps back to the best file plus loop.step_back of the "
    "refused step. A step the update cannot make is refused with its reason, and the takes "
    "it lacks are planned again (results/tables/next_trials.csv).",
    "Numbers: a mean ± sd is rounded so that the sd has 1-2 significant digits (the Particle "
    "Data Group's rule) and the mean has the same decimal place; a take's peak-to-peak is "
    "given to 0.1 mm, the motion capture's accuracy; lengths are in metres throughout.",
)


def _flatten(obj: Any, prefix: str = "") -> list[tuple[str, str]]:
    """Scalars and lists of a config as (dotted key, text) rows, in the config's order."""
    rows: list[tuple[str, str]] = []
    if isinstance(obj, Mapping):
        for k, v in obj.items():
            rows += _flatten(v, f"{prefix}.{k}" if prefix else str(k))
    elif isinstance(obj, list | tuple):
        if all(not isinstance(v, Mapping | list | tuple) for v in obj):
            rows.append((prefix, "[" + ", ".join(fmt(v) for v in obj) + "]"))
        else:
            for i, v in enumerate(obj):
                rows += _flatten(v, f"{prefix}[{i}]")
    elif obj is None:
        rows.append((prefix, "null (automatic)"))
    else:
        rows.append((prefix, fmt(obj, 6)))
    return rows


def settings_rows(cfg: Mapping[str, Any]) -> tuple[tuple[str, str], ...]:
    """One row per config section: ``key = value; ...`` for every key in it, in order."""
    rows = []
    for section, body in cfg.items():
        pairs = _flatten(body) if isinstance(body, Mapping) else [("", fmt(body))]
        text = "; ".join(f"{k} = {v or '[]'}" if k else (v or "[]") for k, v in pairs)
        rows.append((str(section), text or "no key set"))
    return tuple(rows)


def provenance_section(
    *,
    cfg: Mapping[str, Any],
    config_file: str | None,
    inputs: Sequence[str | Path],
    snakemake_version: str | None,
    tables: Sequence[str | Path],
    sha256: Callable[[str | Path], str],
) -> Section:
    """The appendix: methods in brief, the run, the resolved config, the inputs' checksums."""
    sec = Section("Appendix: methods and provenance", key="provenance", appendix=True)
    sec.blocks += [Text(t) for t in METHODS_TEXT]
    sec.blocks.append(
        Table(
            "Run",
            ("item", "value"),
            (
                ("flycast-analysis version", __version__),
                ("config file", str(config_file or "package defaults only")),
                ("config hash (resolved config)", config_hash(cfg)),
                ("Snakemake version", snakemake_version or "not run by Snakemake"),
                ("Python", platform.python_version()),
                # A provenance timestamp: only in the report, never in the tables.
                ("generated (UTC)", _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M:%S")),
            ),
            key="run",
        )
    )
    ins = sorted(map(str, inputs))
    if ins:
        sec.blocks.append(
            Table(
                f"Inputs ({len(ins)}), SHA-256",
                ("file", "sha256"),
                tuple((p, sha256(p)) for p in ins),
                "The takes (raw takes are opened read-only; a synthetic take is recorded by the "
                "bundled simulator playing the plan's file) and the trials sheet, if any.",
                key="inputs",
            )
        )
    else:
        sec.blocks.append(Text("No input take."))
    sec.blocks.append(
        Table(
            "Resolved configuration (every setting, as every step read it)",
            ("key", "value"),
            settings_rows(cfg),
            "Units are in the key names; flycast_analysis/config/defaults.yaml documents each key "
            "with its source.",
            key="settings",
        )
    )
    existing = [Path(p) for p in tables if Path(p).is_file()]
    if existing:
        # embedded: the HTML sent alone carries the tables its numbers come from
        sec.blocks.append(
            Links(
                "Result tables, as the workflow wrote them",
                tuple(file_link(p.name, p) for p in existing),
            )
        )
    return sec
