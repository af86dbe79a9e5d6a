"""``flycast export-motive``: a simulation as a synthetic Motive CSV export.

``flycast export-motive sim.parquet --out trial.csv [--config FILE]
[--format-version 1.23|1.25] [--units m|mm] [--seed N] [--noise-mm X]
[--rate-hz X] [--yaw-deg X] [--interpolation cubic|linear] [--gaps "Rod:Tip@0.9-0.95,..."]
[--stations J0,J1,0.5,tip] [--[no-]arm-markers] [--[no-]rigid-body-handle]
[--take-name TEXT] [--json]`` reads a ``flycast simulate`` Parquet file and
writes the take with :func:`flycast_analysis.io.export_motive_csv`.
Every option left out takes its value from the ``export`` config section.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

from ..config import load_config


def register(sub: Any) -> None:
    """Add ``export-motive`` to the ``flycast`` subparsers ``sub``."""
    p = sub.add_parser(
        "export-motive",
        help="write a simulation as a synthetic Motive CSV export",
        description="Sample a simulated cast at the capture rate and write it in Motive's CSV "
        "layout: labeled rod and arm markers, Y-up world, seeded noise, optional gaps.",
    )
    p.add_argument("sim", metavar="sim.parquet", help="output of flycast simulate")
    p.add_argument(
        "-o", "--output", dest="out", required=True, metavar="take.csv", help="CSV file to write"
    )
    p.add_argument("--config", metavar="FILE", help="YAML config over the built-in defaults")
    p.add_argument("--format-version", choices=("1.23", "1.25"), help="Motive CSV format")
    p.add_argument("--units", choices=("m", "mm"), help="length unit of the file")
    p.add_argument("--seed", type=int, metavar="N", help="noise seed")
    p.add_argument("--noise-mm", type=float, metavar="X", help="noise sd per coordinate [mm]")
    p.add_argument("--rate-hz", type=float, metavar="X", help="frame rate [Hz]")
    p.add_argument("--yaw-deg", type=float, metavar="X", help="casting plane yaw about +Y [deg]")
    p.add_argument(
        "--gaps", metavar="LIST", help='occlusions "NAME@T0-T1,..." [s], e.g. "Rod:Tip@0.9-0.95"'
    )
    p.add_argument("--stations", metavar="LIST", help="rod markers, e.g. J0,J1,J2,J3,J4,tip,0.5")
    p.add_argument(
        "--arm-markers", action=argparse.BooleanOptionalAction, default=None,
        help="add Arm:Shoulder and Arm:Elbow",
    )  # fmt: skip
    p.add_argument(
        "--rigid-body-handle", action=argparse.BooleanOptionalAction, default=None,
        help='add a "Handle" rigid body',
    )  # fmt: skip
    p.add_argument(
        "--interpolation", choices=("cubic", "linear"), help="resampling of the simulation steps"
    )
    p.add_argument("--take-name", metavar="TEXT", help="Take Name (default: Motive's default)")
    p.add_argument("--json", action="store_true", help="print what was written as JSON")
    p.set_defaults(func=run_export_motive)


def run_export_motive(args: argparse.Namespace) -> int:
    """Run ``flycast export-motive``; returns the exit code."""
    from ..io import export_kwargs, export_motive_csv
    from ..sim import read_sim_parquet

    cfg = load_config(args.config)
    kw = export_kwargs(cfg["export"], vars(args))
    sim, meta = read_sim_parquet(args.sim)
    info = export_motive_csv(sim, args.out, meta=meta, **kw)
    if args.json:
        print(json.dumps(info.to_dict(), sort_keys=True))
    else:
        print(
            f"wrote {info.path}: {info.n_frames} frames at {info.rate_hz:g} Hz, "
            f"{len(info.markers)} markers, format {info.format_version}, {info.units}"
        )
    return 0
