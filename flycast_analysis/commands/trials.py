"""Workflow helpers: ``flycast make-trial`` (a synthetic trial) and ``flycast reject``.

``flycast reject`` records a trial that ``flycast analyze`` refused: the
workflow runs ``flycast analyze ... > LOG 2>&1 || flycast reject --log LOG
...``, so one bad take never stops the run, and the tables and the report
list it with the error line of its log. A log that ends with a machine error
(disk full, I/O error: :data:`flycast_analysis.errors.MACHINE_ERROR_MARK`) is
not recorded: ``flycast reject`` then exits 74 and the job fails.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from ..config import load_config
from ..errors import EXIT_MACHINE_ERROR, MACHINE_ERROR_MARK, ConfigError
from ..io import atomic_path, write_text_atomic


def register(sub: Any) -> None:
    """Add ``make-trial`` and ``reject``."""
    p = sub.add_parser(
        "make-trial",
        help="simulate one synthetic take (perturbed rod, noisy markers) as a Motive CSV",
        description="Play a robot file on the simulator with seeded rod-parameter perturbations "
        "and write the take as a Motive CSV export plus a JSON sidecar (same path, .json).",
    )
    p.add_argument("--config", help="YAML config over the package defaults")
    p.add_argument(
        "--take",
        nargs=3,
        action="append",
        required=True,
        metavar=("NAME", "TRAJ.csv", "SEED"),
        help="a take: its name (as the plan names it), the robot file it plays, the seed of its "
        "rod perturbation and marker noise; repeat for several takes in one process",
    )
    p.add_argument(
        "--perturbation-frac",
        type=float,
        default=0.02,
        help="half-width of the relative k, c, m perturbation [-] (default 0.02)",
    )
    p.add_argument("--noise-mm", type=float, default=0.1, help="marker noise sd [mm]")
    p.add_argument("--format-version", default="1.25", choices=("1.25", "1.23"))
    p.add_argument("--units", default="mm", choices=("mm", "m"))
    p.add_argument("--out-dir", required=True, help="the folder of the takes (NAME.csv, NAME.json)")
    p.set_defaults(func=_make_trial)

    r = sub.add_parser(
        "reject",
        help="write the result JSON of a trial (or study) that failed",
        description="Write {trial, status: rejected, error} (or {study, status: failed, "
        "error}) where error is the last non-empty line of the step's log; also an empty "
        "track Parquet or an empty figure folder if asked.",
    )
    who = r.add_mutually_exclusive_group(required=True)
    who.add_argument("--trial", help="the trial flycast analyze refused")
    who.add_argument("--study", help="the study flycast study could not run")
    r.add_argument("--log", required=True, help="the log of the failed step")
    r.add_argument("--out", required=True, help="the JSON to write")
    r.add_argument("--track-out", help="write an empty track Parquet here (a rejected trial)")
    r.add_argument("--out-dir", help="create this (empty) folder (a failed study's figures)")
    r.set_defaults(func=_reject)


def _make_trial(args: argparse.Namespace) -> int:
    from ..iteration import make_trial

    cfg = load_config(args.config)
    for name, trajectory, seed in args.take:
        try:
            seed_value = int(seed)
        except ValueError:
            raise ConfigError(f"--take {name}: the seed must be an integer, got {seed!r}") from None
        make_trial(
            cfg,
            take=name,
            seed=seed_value,
            out_path=Path(args.out_dir) / f"{name}.csv",
            trajectory=trajectory,
            perturbation_frac=args.perturbation_frac,
            noise_mm=args.noise_mm,
            format_version=args.format_version,
            units=args.units,
        )
        print(f"wrote {Path(args.out_dir) / name}.csv (plays {trajectory})")
    return 0


def last_error_line(log_text: str) -> str:
    """The last non-empty line of a log (the CLI's one-line error), or a stand-in."""
    lines = [ln.strip() for ln in log_text.splitlines() if ln.strip()]
    return lines[-1] if lines else "analysis failed with no message"


def _reject(args: argparse.Namespace) -> int:
    try:
        text = Path(args.log).read_text(encoding="utf-8", errors="replace")
    except FileNotFoundError:
        text = ""
    error = last_error_line(text)
    if MACHINE_ERROR_MARK in error:
        # the step failed for the machine (disk full, I/O error): not a property of
        # the trial or study, so nothing is recorded and the job fails (and reruns)
        print(f"flycast reject: not recorded: {args.log}: {error}", file=sys.stderr)
        return EXIT_MACHINE_ERROR
    if args.trial is not None:
        record = {"trial": args.trial, "status": "rejected", "error": error}
    else:
        record = {"study": args.study, "status": "failed", "error": error}
    if args.out_dir:
        Path(args.out_dir).mkdir(parents=True, exist_ok=True)
    write_text_atomic(args.out, json.dumps(record, indent=2, sort_keys=True) + "\n")
    if args.track_out:
        write_empty_track(args.track_out, args.trial)
    return 0


def write_empty_track(path: str | Path, trial: str) -> None:
    """A zero-row Parquet with ``flycast`` metadata ``{"status": "rejected"}``."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.table({"t": pa.array([], type=pa.float64())})
    meta = {b"flycast": json.dumps({"trial": trial, "status": "rejected"}).encode()}
    table = table.replace_schema_metadata(meta)
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)
