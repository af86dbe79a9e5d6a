"""``flycast analyze-batch``: many takes in one process, one JSON (and track) per trial.

The start of a ``flycast analyze`` process (Python, numpy, pyarrow for the
track, scipy.optimize for the free-decay fit: about 0.3-0.6 s of CPU time)
costs some 20-30 times the analysis of a 2 s take (10-35 ms), so a session of
hundreds of takes is analysed faster in batches. Each
trial's result is exactly what ``flycast analyze`` (and, when it refuses the
take, ``flycast reject``) writes for it: the same JSON and track Parquet, each
written atomically; a take that fails gets its "rejected" record with the
error line ``flycast analyze`` would print, and the batch goes on (one bad
take never spoils the others). Per-trial marker names come from the trials
sheet, as in the workflow's ``analyze`` rule.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path
from typing import Any

from ..config import load_config
from ..errors import DataQualityWarning, FlycastError, is_machine_error


def register(sub: Any) -> None:
    """Add the ``analyze-batch`` subparser to ``sub``."""
    p = sub.add_parser(
        "analyze-batch",
        help="analyse many takes in one process (one JSON and track per take)",
        description=(
            "Analyse each TRIAL.csv as `flycast analyze` does (trial name: the file stem) and "
            "write OUT_DIR/TRIAL.json and TRACK_DIR/TRIAL.parquet; a take that fails gets the "
            "'rejected' record of `flycast reject` and the others go on. Exit code 0 unless "
            "an output cannot be written."
        ),
    )
    p.add_argument("takes", nargs="+", metavar="TRIAL.csv", help="Motive CSV exports")
    p.add_argument("--out-dir", required=True, metavar="DIR", help="folder of the result JSONs")
    p.add_argument("--track-dir", required=True, metavar="DIR", help="folder of the tracks")
    p.add_argument("--config", metavar="FILE", help="YAML config over the built-in defaults")
    p.add_argument("--sheet", metavar="TRIALS.tsv", help="per-trial tip and handle markers")
    p.set_defaults(func=run)


def _error_line(exc: BaseException) -> str:
    """The line ``flycast analyze`` prints for ``exc`` (see :func:`flycast_analysis.cli.main`)."""
    if isinstance(exc, OSError) and not isinstance(exc, FlycastError):
        where = exc.filename if exc.filename is not None else ""
        return f"flycast analyze: error: {where}: {exc.strerror or exc}"
    if isinstance(exc, FlycastError):
        return f"flycast analyze: error: {exc}"
    return f"flycast analyze: error: {type(exc).__name__}: {exc}"


def run(args: argparse.Namespace) -> int:
    """Run ``flycast analyze-batch``; returns the exit code."""
    import json
    from dataclasses import replace

    from ..analysis import AnalysisSettings, analyze_file, write_track_parquet
    from ..io import read_trials_sheet, split_markers, write_text_atomic
    from .analyze import summary_line as _summary
    from .synthetic import write_empty_track

    base = AnalysisSettings.from_config(load_config(args.config))
    sheet = read_trials_sheet(args.sheet) if args.sheet else {}
    out_dir, track_dir = Path(args.out_dir), Path(args.track_dir)
    n_bad = 0
    for take in args.takes:
        trial = Path(take).stem
        json_out, track_out = out_dir / f"{trial}.json", track_dir / f"{trial}.parquet"
        kwargs: dict[str, Any] = {}
        row = sheet.get(trial, {})
        if row.get("tip_marker"):
            kwargs["tip_marker"] = row["tip_marker"]
        if row.get("handle_markers"):
            kwargs["handle_markers"] = list(split_markers(row["handle_markers"]))
            kwargs["handle_rigid_body"] = None
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", DataQualityWarning)  # they are in the JSON
                res = analyze_file(take, trial=trial, settings=replace(base, **kwargs))
        except (FlycastError, OSError, ValueError, ArithmeticError) as exc:
            if is_machine_error(exc):
                raise  # disk full, I/O error: fail the job (exit 74), never reject the take
            # a bad take: its "rejected" record, as `flycast analyze || flycast reject`
            n_bad += 1
            error = _error_line(exc)
            print(f"{take}: {error}", file=sys.stderr)
            record = {"trial": trial, "status": "rejected", "error": error}
            write_text_atomic(json_out, json.dumps(record, indent=2, sort_keys=True) + "\n")
            write_empty_track(track_out, trial)
            continue
        for note in res.warnings:
            print(f"flycast analyze: warning: {take}: {note}", file=sys.stderr)
        if res.track is not None:
            write_track_parquet(res.track, res.track_info, track_out)
        write_text_atomic(json_out, res.to_json())
        print(f"wrote {json_out}: {_summary(res)}")
    print(f"flycast analyze-batch: {len(args.takes) - n_bad} analysed, {n_bad} rejected")
    return 0
