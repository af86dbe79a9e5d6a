"""``flycast simulate`` and ``flycast modes``: run the bundled rod simulator.

``flycast simulate [--config FILE] [--cast NAME | --trajectory FILE.csv]
[--dt-s X] [--duration-s X] -o sim.parquet`` simulates one cast (a named
Gaussian preset of the ``casts`` config section, or a sampled trajectory CSV)
and writes the result table as Parquet (columns: :mod:`flycast_analysis.sim`).

``flycast modes [--config FILE] [--handle-angle-deg A] [--json]`` prints the
natural frequencies [Hz] and damping ratios of the rod clamped at a handle
angle A [deg] (default 0: horizontal), linearised about its static
equilibrium under gravity, ordered by frequency.
"""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

from ..config import load_config
from ..errors import ConfigError


def register(sub: Any) -> None:
    """Add ``simulate`` and ``modes`` to the ``flycast`` subparsers ``sub``."""
    p = sub.add_parser(
        "simulate",
        help="simulate one cast and write the rod motion as Parquet",
        description="Simulate the rod carried by the arm along one cast; write a Parquet table.",
    )
    p.add_argument("--config", metavar="FILE", help="YAML config over the built-in defaults")
    src = p.add_mutually_exclusive_group()
    src.add_argument(
        "--cast", metavar="NAME", help="named cast of the config (default: simulation.cast)"
    )
    src.add_argument(
        "--trajectory",
        metavar="FILE.csv",
        help="sampled arm trajectory CSV (t_s, theta_*_rad, omega_*_rad_s, alpha_*_rad_s2)",
    )
    p.add_argument(
        "--dt-s", type=float, metavar="X", help="RK4 step [s] (default: simulation.dt_s)"
    )
    p.add_argument(
        "--duration-s",
        type=float,
        metavar="X",
        help="simulated time [s] (default: simulation.duration_s)",
    )
    p.add_argument(
        "-o",
        "--output",
        dest="out",
        required=True,
        metavar="sim.parquet",
        help="output Parquet file",
    )
    p.set_defaults(func=run_simulate)

    m = sub.add_parser(
        "modes",
        help="linear modes of the rod clamped at the handle",
        description="Natural frequencies and damping ratios of the clamped rod under gravity.",
    )
    m.add_argument("--config", metavar="FILE", help="YAML config over the built-in defaults")
    m.add_argument(
        "--handle-angle-deg",
        type=float,
        default=0.0,
        metavar="A",
        help="handle angle from the horizontal [deg] (default 0)",
    )
    m.add_argument("--json", action="store_true", help='print {"modes": [...]} as JSON')
    m.set_defaults(func=run_modes)


def _finite_positive(value: float | None, flag: str) -> float | None:
    if value is not None and not (math.isfinite(value) and value > 0):
        raise ConfigError(f"{flag} must be > 0, got {value!r}")
    return value


def run_simulate(args: argparse.Namespace) -> int:
    """Run ``flycast simulate``; returns the exit code."""
    from ..run import check_config
    from ..sim import (
        ArmParams,
        RodParams,
        SampledTrajectory,
        SimulationSettings,
        cast_from_config,
        simulate_cast,
    )

    cfg = load_config(args.config)
    # the whole config's check, as check-config runs it: a bad value in any section is
    # one line naming its key (simulation.dt_s: 1e-300 would otherwise reach numpy)
    check_config(cfg, source=args.config)
    rod = RodParams.from_config(cfg["rod"])
    arm = ArmParams.from_config(cfg["arm"])
    settings = SimulationSettings.from_config(cfg["simulation"])
    dt = _finite_positive(args.dt_s, "--dt-s") or settings.dt_s
    duration = _finite_positive(args.duration_s, "--duration-s") or settings.duration_s
    if duration < dt:
        raise ConfigError(f"--duration-s ({duration!r}) must be >= the step dt_s ({dt!r})")
    if args.trajectory:
        traj: Any = SampledTrajectory.from_csv(args.trajectory)
    else:
        traj = cast_from_config(cfg, args.cast or settings.cast)
    result = simulate_cast(rod, arm, traj, dt_s=dt, duration_s=duration)
    result.to_parquet(args.out, {"config": str(args.config) if args.config else None})
    print(
        f"wrote {args.out}: cast {traj.name!r}, {result.t.size} samples at dt = {dt:g} s, "
        f"tip x {result.tip_x.min():.3f}..{result.tip_x.max():.3f} m, "
        f"y {result.tip_y.min():.3f}..{result.tip_y.max():.3f} m"
    )
    return 0


def run_modes(args: argparse.Namespace) -> int:
    """Run ``flycast modes``; returns the exit code."""
    from ..sim import RodParams, linear_modes

    if not math.isfinite(args.handle_angle_deg):
        raise ConfigError(f"--handle-angle-deg must be finite, got {args.handle_angle_deg!r}")
    cfg = load_config(args.config)
    rod = RodParams.from_config(cfg["rod"])
    modes = sorted(linear_modes(rod, math.radians(args.handle_angle_deg)), key=lambda m: m.f_n_hz)
    rows = [
        {"f_n_hz": float(m.f_n_hz), "zeta": float(m.zeta), "omega_n_rad_s": float(m.omega_n_rad_s)}
        for m in modes
    ]
    if args.json:
        print(json.dumps({"modes": rows}, indent=2))
        return 0
    print(f"modes of the clamped rod at a handle angle of {args.handle_angle_deg:g} deg")
    print(f"{'mode':>4}  {'f_n [Hz]':>10}  {'zeta [-]':>10}  {'omega_n [rad/s]':>15}")
    for i, r in enumerate(rows, start=1):
        print(f"{i:>4}  {r['f_n_hz']:>10.4f}  {r['zeta']:>10.5f}  {r['omega_n_rad_s']:>15.4f}")
    return 0
