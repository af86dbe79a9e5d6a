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
from ._model import Links, Section, Table, Text, fmt

#: The definitions a reader needs to read the numbers (the README has the long form).
METHODS_TEXT: tuple[str, ...] = (
    "Peak-to-peak [m]: the largest distance between two rod-tip positions in the casting plane "
    "(the diameter of the point set) over W = analysis.window_s from the arm stop, the first "
    "time after the RSP from which the handle's angular speed stays below "
    "analysis.arm_stop_threshold_rad_s. RSP: the first zero crossing of the bend after the "
    "cast's maximum loading bend.",
    "Second-order model (section 4.2): the tip's lag deflection over analysis.fit_window_s "
    "after the RSP fitted by nonlinear least squares (analysis.method), giving ω_n, ζ, L2 and "
    "the state at the RSP, each with a standard error from the Jacobian. Shaping (section 4): "
    "a Bernstein-basis correction of the wrist acceleration from the KKT system that zeroes "
    "the model's terminal state (shaping section below); trajectories for the robot add a zero "
    "terminal wrist velocity (shaping.robot_terminal).",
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
                f"Input takes ({len(ins)}), SHA-256",
                ("file", "sha256"),
                tuple((p, sha256(p)) for p in ins),
                "Raw takes are opened read-only; a synthetic take is made by flycast make-trial.",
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
    existing = [str(p) for p in tables if Path(p).is_file()]
    if existing:
        sec.blocks.append(Links("Result tables", tuple((Path(p).name, p) for p in existing)))
    return sec
