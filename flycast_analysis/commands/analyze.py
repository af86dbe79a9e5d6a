"""``flycast analyze``: one take -> RSP, omega_n, zeta, peak-to-peak (a line, or JSON)."""

from __future__ import annotations

import argparse
import sys
import warnings
from dataclasses import replace
from pathlib import Path
from typing import Any

from ..config import load_config
from ..errors import ConfigError, DataQualityWarning


def register(sub: Any) -> None:
    """Add the ``analyze`` subparser to ``sub``."""
    p = sub.add_parser(
        "analyze",
        help="analyse one take (RSP, second-order model, peak-to-peak)",
        description=(
            "Track the rod of a take (a Motive CSV export or a C3D file) in its casting plane, "
            "find the rod straight position, identify the second-order model and measure the "
            "residual vibration. Prints one line, or the result as JSON with --json; -o writes "
            "it to a file (atomically, only on success)."
        ),
    )
    p.add_argument(
        "trial_csv", metavar="TAKE", help="a take: Motive CSV export (.csv) or C3D (.c3d)"
    )
    p.add_argument(
        "-o",
        "--output",
        dest="json_out",
        metavar="OUT.json",
        help="write the result JSON here ('-': standard output)",
    )
    p.add_argument(
        "--json", action="store_true", help="print the result as JSON on standard output"
    )
    p.add_argument("--config", metavar="FILE", help="YAML config over the built-in defaults")
    p.add_argument("--trial", metavar="NAME", help="trial name (default: the file stem)")
    p.add_argument("--tip-marker", metavar="NAME", help="tip marker (default: automatic)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--handle-markers", metavar="A,B", help="handle butt and far-end markers")
    g.add_argument("--handle-rigid-body", metavar="NAME", help="rigid body of the handle")
    p.add_argument(
        "--method",
        choices=("free", "nls", "pencil", "paper"),
        help="identification method (default: analysis.method of the config, free)",
    )
    p.add_argument("--track-out", metavar="FILE.parquet", help="also write the 2-D track")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``flycast analyze``; returns the exit code."""
    from ..analysis import AnalysisSettings, analyze_file, write_track_parquet
    from ..io import write_text_atomic

    for flag, out in (("--output", args.json_out), ("--track-out", args.track_out)):
        # an output goes into an existing folder: a typo must not create directories
        if out and out != "-" and not Path(out).resolve().parent.is_dir():
            raise ConfigError(f"{flag} {out}: the folder {Path(out).parent} does not exist")
    settings = AnalysisSettings.from_config(load_config(args.config))
    kwargs: dict[str, Any] = {}
    if args.tip_marker:
        kwargs["tip_marker"] = args.tip_marker
    if args.handle_markers:
        names = [s.strip() for s in args.handle_markers.split(",")]
        if len(names) != 2 or not all(names):
            raise ConfigError(f"--handle-markers needs two names A,B, got {args.handle_markers!r}")
        kwargs["handle_markers"], kwargs["handle_rigid_body"] = names, None
    if args.handle_rigid_body:
        kwargs["handle_rigid_body"], kwargs["handle_markers"] = args.handle_rigid_body, None
    if args.method:
        kwargs["method"] = args.method
    with warnings.catch_warnings():
        # the notes are in the JSON; print each once as a line, not a Python warning
        warnings.simplefilter("ignore", DataQualityWarning)
        res = analyze_file(args.trial_csv, trial=args.trial, settings=replace(settings, **kwargs))
    for note in res.warnings:
        print(f"flycast analyze: warning: {args.trial_csv}: {note}", file=sys.stderr)
    text = res.to_json()
    if args.track_out and res.track is not None:
        write_track_parquet(res.track, res.track_info, args.track_out)
    if args.json or args.json_out == "-":
        sys.stdout.write(text)
    if args.json_out and args.json_out != "-":
        write_text_atomic(args.json_out, text)
    if not args.json and args.json_out != "-":
        where = f"wrote {args.json_out}: " if args.json_out else f"{args.trial_csv}: "
        print(
            where + summary_line(res)
            + (f" ({len(res.warnings)} warnings)" if res.warnings else "")
        )  # fmt: skip
    return 0


def summary_line(res: Any) -> str:
    """What ``flycast analyze`` prints of a take: RSP, model (if identified), peak-to-peak."""
    model = (
        f"f_d {res.fit.f_d_hz:.4f} Hz, zeta {res.fit.zeta:.4f}"
        if res.fit is not None
        else "model not identified"
    )
    return f"RSP {res.rsp.t_s:.4f} s, {model}, peak-to-peak {res.peak_to_peak.value_m:.4f} m"
