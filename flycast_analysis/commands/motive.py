"""``flycast inspect TRIAL.csv [--json]``: what a Motive CSV export holds.

Prints the format version, take name, export rate, units, frames, duration,
each asset (type, name, ID, frames present, % missing, longest gap in frames),
the jumps in the Frame column and the reader's warnings. ``--json`` prints the
same as one JSON object. A file the reader refuses gives exit code 1 and one
line naming the file (and line/column), via :mod:`flycast_analysis.cli`.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np
import pandas as pd

from ..io import MotiveMeta, read_motive_csv


def register(sub: Any) -> None:
    """Add ``inspect`` to the ``flycast`` subparsers ``sub``."""
    p = sub.add_parser(
        "inspect",
        help="summarise a Motive CSV export (assets, frames, rate, units, gaps)",
        description=(
            "What a Motive CSV export holds: format version, take name, rate, units, frames, "
            "each asset's presence and gaps, and the reader's warnings."
        ),
    )
    p.add_argument("trial", metavar="TRIAL.csv", help="Motive CSV export")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.set_defaults(func=run_inspect)


def asset_presence(data: pd.DataFrame, meta: MotiveMeta) -> list[dict[str, Any]]:
    """Per asset: frames present, % missing, longest run of missing rows.

    A frame counts as present when every Position value of the asset (or, for
    an asset without Position, any of its values) is finite.
    """
    out = []
    n = len(data)
    for asset in meta.assets:
        cols = data.xs((asset.type, asset.name), axis=1, level=("type", "name"), drop_level=False)
        pos = [c for c in cols.columns if c[2] == "Position"]
        values = cols[pos].to_numpy() if pos else cols.to_numpy()
        present = np.isfinite(values).all(axis=1) if pos else np.isfinite(values).any(axis=1)
        out.append(
            {
                "type": asset.type,
                "name": asset.name,
                "id": asset.id,
                "parent": asset.parent,
                "fields": list(asset.fields),
                "frames_present": int(present.sum()),
                "missing_pct": round(100.0 * (1 - present.mean()), 2) if n else 0.0,
                "longest_gap_frames": _longest_false_run(present),
            }
        )
    return out


def _longest_false_run(mask: np.ndarray) -> int:
    missing = np.concatenate(([0], (~mask).astype(np.int8), [0]))
    edges = np.flatnonzero(np.diff(missing))
    return int((edges[1::2] - edges[::2]).max()) if edges.size else 0


def run_inspect(args: argparse.Namespace) -> int:
    """Run ``flycast inspect``; returns the exit code."""
    data, meta = read_motive_csv(args.trial)
    assets = asset_presence(data, meta)
    summary = meta.to_dict()
    summary["assets"] = assets
    if args.json:
        print(json.dumps(summary, ensure_ascii=False, indent=1))
        return 0
    lines = [
        f"file:            {meta.path}",
        f"format version:  {meta.format_version}",
        f"take name:       {meta.take_name}",
        f"export rate:     {meta.export_rate_hz:g} Hz (capture {meta.capture_rate_hz:g} Hz)",
        f"length units:    {meta.length_units} (data converted to metres)",
        f"rotation type:   {meta.rotation_type}",
        f"capture start:   {meta.capture_start_time.strip()}"
        + (f" ({meta.capture_start.isoformat()})" if meta.capture_start else ""),
        f"frames:          {meta.n_frames}"
        + (f" (Frame {meta.frames[0]} to {meta.frames[-1]})" if meta.n_frames else ""),
        f"duration:        {meta.duration_s:.3f} s",
        f"assets:          {len(assets)}",
    ]
    if assets:
        width = max(len(a["name"]) for a in assets)
        lines.append(f"  {'type':<18} {'name':<{width}}  present  missing%  longest gap  id")
        for a in assets:
            lines.append(
                f"  {a['type']:<18} {a['name']:<{width}}  {a['frames_present']:>7}  "
                f"{a['missing_pct']:>8.2f}  {a['longest_gap_frames']:>11}  {a['id']}"
            )
    gaps = ", ".join(f"{a}->{b}" for a, b in meta.frame_gaps) or "none"
    lines.append(f"frame gaps:      {gaps}")
    lines.append(f"warnings:        {len(meta.warnings)}")
    lines += [f"  - {w}" for w in meta.warnings]
    print("\n".join(lines))
    return 0
