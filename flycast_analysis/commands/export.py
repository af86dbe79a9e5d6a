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
import math
from typing import Any

from ..config import load_config, require_choice
from ..errors import ConfigError


def register(sub: Any) -> None:
    """Add ``export-motive`` to the ``flycast`` subparsers ``sub``."""
    p = sub.add_parser(
        "export-motive",
        help="write a simulation as a synthetic Motive CSV export",
        description="Sample a simulated cast at the capture rate and write it in Motive's CSV "
        "layout: labeled rod and arm markers, Y-up world, seeded noise, optional gaps.",
    )
    p.add_argument("sim", metavar="sim.parquet", help="output of flycast simulate")
    p.add_argument("--out", required=True, metavar="trial.csv", help="CSV file to write")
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


def export_kwargs(section: dict[str, Any], args: argparse.Namespace | None = None) -> dict:
    """Keyword arguments of ``export_motive_csv`` from the config section and CLI flags.

    Raises
    ------
    ConfigError
        A value is out of range or a gap/station list does not parse; the
        message names the ``export.*`` key (or flag) and the bad text.
    """
    from ..io import parse_gaps, parse_stations

    def pick(flag: str, key: str) -> Any:
        value = getattr(args, flag, None) if args is not None else None
        return section[key] if value is None else value

    version = str(pick("format_version", "format_version"))
    kw: dict[str, Any] = {
        "format_version": require_choice(version, "export.format_version", ("1.23", "1.25")),
        "units": require_choice(pick("units", "units"), "export.units", ("m", "mm")),
        "rate_hz": float(pick("rate_hz", "rate_hz")),
        "noise_mm": float(pick("noise_mm", "noise_mm")),
        "seed": pick("seed", "seed"),
        "yaw_deg": float(pick("yaw_deg", "yaw_deg")),
        "interpolation": require_choice(
            pick("interpolation", "interpolation"), "export.interpolation", ("cubic", "linear")
        ),
        "arm_markers": bool(pick("arm_markers", "arm_markers")),
        "rigid_body_handle": bool(pick("rigid_body_handle", "rigid_body_handle")),
    }
    if not isinstance(kw["seed"], int) or isinstance(kw["seed"], bool) or kw["seed"] < 0:
        raise ConfigError(f"export.seed must be an integer >= 0, got {kw['seed']!r}")
    for key in ("rate_hz", "yaw_deg"):
        if not math.isfinite(kw[key]):
            raise ConfigError(f"export.{key} must be finite, got {kw[key]!r}")
    if not kw["rate_hz"] > 0:
        raise ConfigError(f"export.rate_hz must be > 0, got {kw['rate_hz']!r}")
    if not (math.isfinite(kw["noise_mm"]) and kw["noise_mm"] >= 0):
        raise ConfigError(f"export.noise_mm must be a finite number >= 0, got {kw['noise_mm']!r}")
    origin = section.get("origin_m")
    if origin is not None:
        if not (isinstance(origin, list) and len(origin) == 3):
            raise ConfigError(f"export.origin_m must be [x, y, z] [m] or null, got {origin!r}")
        kw["origin_m"] = origin
    for key, flag, parse in (
        ("stations", "--stations", parse_stations),
        ("gaps", "--gaps", parse_gaps),
    ):
        given = getattr(args, key, None) if args is not None else None
        try:
            kw[key] = parse(section[key] if given is None else given)
        except ConfigError as exc:
            raise ConfigError(f"{flag if given is not None else 'export.' + key}: {exc}") from None
    if args is not None and getattr(args, "take_name", None):
        kw["take_name"] = args.take_name
    return kw


def run_export_motive(args: argparse.Namespace) -> int:
    """Run ``flycast export-motive``; returns the exit code."""
    from ..io import export_motive_csv
    from ..sim import read_sim_parquet

    cfg = load_config(args.config)
    kw = export_kwargs(cfg["export"], args)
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
