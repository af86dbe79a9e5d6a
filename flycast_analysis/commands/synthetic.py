"""``flycast pipeline make-takes``: the synthetic lab's takes, several in one process.

Each take plays a robot file on the simulator with a seeded perturbation of the
rod (a rig's take-to-take variation) and seeded marker noise, and is written as
a Motive CSV export with a JSON sidecar (what it played, its seed and factors).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from ..config import load_config
from ..errors import ConfigError
from ..io import atomic_path


def register(sub: Any) -> None:
    """Add ``make-takes`` (to the pipeline's subparsers)."""
    p = sub.add_parser(
        "make-takes",
        help="simulate synthetic takes (perturbed rod, noisy markers) as Motive CSVs",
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


def _make_trial(args: argparse.Namespace) -> int:
    from ..iteration import TrialSpec, make_trials

    cfg = load_config(args.config)
    specs = []
    for name, trajectory, seed in args.take:
        try:
            seed_value = int(seed)
        except ValueError:
            raise ConfigError(f"--take {name}: the seed must be an integer, got {seed!r}") from None
        specs.append(TrialSpec(name, seed_value, Path(args.out_dir) / f"{name}.csv", trajectory))
    # the takes' casts in one batch of the simulator
    make_trials(
        cfg,
        specs,
        perturbation_frac=args.perturbation_frac,
        noise_mm=args.noise_mm,
        format_version=args.format_version,
        units=args.units,
    )
    for spec in specs:
        print(f"wrote {Path(args.out_dir) / spec.take}.csv (plays {spec.trajectory})")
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
