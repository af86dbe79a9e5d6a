"""The synthetic lab: the bundled simulator recording the takes when the lab has none yet.

A synthetic take is one robot file played on the simulator and exported as a
Motive CSV, with the
trial-to-trial variation of a real rig: the rod's joint stiffnesses,
dampings and link masses are each perturbed by a seeded relative amount
(uniform in [-frac, +frac]; a link's inertia follows its mass, so the link's
radius of gyration is unchanged), and the marker noise uses the same seed.
A JSON sidecar beside the CSV records what was commanded (cast, trajectory
file, seed, perturbation factors), for provenance. :func:`make_trials` makes
several takes at once, their casts simulated as one batch.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._validate import require_positive
from ..errors import ConfigError
from ..io import write_text_atomic
from ..sim import RodParams


@dataclass(frozen=True)
class Perturbation:
    """Relative factors applied to the rod of one synthetic trial.

    Attributes
    ----------
    stiffness, damping : tuple of float
        Factor on k_i and c_i of each joint [-].
    mass : tuple of float
        Factor on m_i and I_i of each link [-].
    """

    stiffness: tuple[float, ...]
    damping: tuple[float, ...]
    mass: tuple[float, ...]

    def to_dict(self) -> dict[str, Any]:
        """JSON-able plain types."""
        return {
            "stiffness": list(self.stiffness),
            "damping": list(self.damping),
            "mass": list(self.mass),
        }


def trial_seed(base_seed: int, take: str) -> int:
    """A seed per synthetic take, stable across runs and platforms.

    Derived from a SHA-256 of ``base_seed/take`` (not Python's ``hash``, which
    is salted per process), reduced to 31 bits.
    """
    text = f"{int(base_seed)}/{take}".encode()
    return int.from_bytes(hashlib.sha256(text).digest()[:4], "big") & 0x7FFFFFFF


def perturb_rod(rod: RodParams, frac: float, seed: int) -> tuple[RodParams, Perturbation]:
    """A copy of ``rod`` with k, c and m (with I) scaled by seeded factors in [1 - frac, 1 + frac].

    Parameters
    ----------
    rod : RodParams
        Nominal rod.
    frac : float
        Half-width of the relative perturbation [-], 0 <= frac < 1.
    seed : int
        Seed of ``numpy.random.default_rng``.

    Raises
    ------
    ConfigError
        ``frac`` outside [0, 1).
    """
    if not (0.0 <= frac < 1.0):
        raise ConfigError(f"rod perturbation fraction must be in [0, 1), got {frac!r}")
    rng = np.random.default_rng(seed)

    def factors(n: int) -> NDArray[np.float64]:
        return 1.0 + frac * rng.uniform(-1.0, 1.0, size=n)

    fk = factors(rod.stiffness.size)
    fc = factors(rod.damping.size)
    fm = factors(rod.mass.size)
    out = RodParams(
        rod.length,
        rod.com_from_base,
        rod.stiffness * fk,
        rod.damping * fc,
        rod.mass * fm,
        rod.inertia * fm,
        rod.gravity,
    )
    pert = Perturbation(
        tuple(float(v) for v in fk), tuple(float(v) for v in fc), tuple(float(v) for v in fm)
    )
    return out, pert


def _export_kwargs(export: Mapping[str, Any]) -> dict[str, Any]:
    """The ``export`` config keys that export_motive_csv takes, besides the workflow's own."""
    from ..io import parse_gaps, parse_stations

    kw: dict[str, Any] = {}
    if "rate_hz" in export:
        kw["rate_hz"] = require_positive(export["rate_hz"], "export.rate_hz")
    if "yaw_deg" in export:
        kw["yaw_deg"] = float(export["yaw_deg"])
    if export.get("origin_m") is not None:
        kw["origin_m"] = [float(v) for v in export["origin_m"]]
    if export.get("stations") is not None:
        kw["stations"] = parse_stations(export["stations"])
    if "arm_markers" in export:
        kw["arm_markers"] = bool(export["arm_markers"])
    if "rigid_body_handle" in export:
        kw["rigid_body_handle"] = bool(export["rigid_body_handle"])
    if export.get("gaps"):
        kw["gaps"] = parse_gaps(export["gaps"])
    return kw


@dataclass(frozen=True)
class TrialSpec:
    """One synthetic take of :func:`make_trials`.

    Attributes
    ----------
    take : str
        The take's name (as the plan names it: its cast, iteration and purpose).
    seed : int
        Seed of the rod perturbation and of the marker noise.
    out_path : str or Path
        The CSV to write; the sidecar is the same path with ``.json``.
    trajectory : str or Path, optional
        The robot file the take plays; default: the cast preset the take's name gives.
    """

    take: str
    seed: int
    out_path: str | Path
    trajectory: str | Path | None = None


def make_trial(
    cfg: Mapping[str, Any],
    *,
    take: str,
    seed: int,
    out_path: str | Path,
    trajectory: str | Path | None = None,
    perturbation_frac: float = 0.02,
    noise_mm: float = 0.1,
    format_version: str = "1.25",
    units: str = "mm",
) -> dict[str, Any]:
    """Simulate one take with a perturbed rod and write it as a Motive CSV plus a JSON sidecar.

    Parameters
    ----------
    cfg : mapping
        Merged package config (``rod``, ``arm``, ``casts``, ``simulation``,
        ``export`` sections).
    take : str
        The take's name (as the plan names it: its cast, iteration and
        purpose); a label here.
    seed : int
        Seed of the rod perturbation and of the marker noise.
    out_path : str or Path
        The CSV to write; the sidecar is the same path with ``.json``.
    trajectory : str or Path, optional
        The robot file the take plays (``flycast shape`` output); default: the
        cast preset the take's name gives.
    perturbation_frac : float
        Half-width of the relative rod-parameter perturbation [-].
    noise_mm : float
        Marker noise standard deviation [mm].
    format_version, units : str
        Motive format version ("1.25" or "1.23") and length unit ("mm", "m").

    Returns
    -------
    dict
        The sidecar contents.

    Raises
    ------
    ConfigError
        Unknown cast, or no trajectory for a take that is not the commanded cast's.
    """
    return make_trials(
        cfg,
        [TrialSpec(take, seed, out_path, trajectory)],
        perturbation_frac=perturbation_frac,
        noise_mm=noise_mm,
        format_version=format_version,
        units=units,
    )[0]


def make_trials(
    cfg: Mapping[str, Any],
    specs: Sequence[TrialSpec],
    *,
    perturbation_frac: float = 0.02,
    noise_mm: float = 0.1,
    format_version: str = "1.25",
    units: str = "mm",
) -> list[dict[str, Any]]:
    """:func:`make_trial` for several takes, their casts simulated as one batch.

    Each take is the one :func:`make_trial` writes (its own perturbed rod,
    trajectory and marker noise; the casts equal the single-cast simulation
    to the simulator's rounding, far below the files' printed precision).
    Every take is checked (its trajectory read or its cast known) before
    anything is simulated; the takes are written in order.

    Raises
    ------
    ConfigError
        As :func:`make_trial`, naming the take.
    SimulationError
        A take's cast fails (non-finite state).
    """
    from ..errors import SimulationError
    from ..io import export_motive_csv
    from ..sim import ArmParams, SampledTrajectory, cast_from_config, simulate_batch
    from ._plan import parse_take_name

    noise = require_positive(noise_mm, "--noise-mm", allow_zero=True)
    trajs: list[Any] = []
    for spec in specs:
        if spec.trajectory is not None:
            trajs.append(SampledTrajectory.from_csv(spec.trajectory))
            continue
        parsed = parse_take_name(spec.take)
        if parsed is None or parsed.iteration != 0 or parsed.purpose != "repeat":
            raise ConfigError(
                f"take {spec.take!r}: --trajectory is needed (only a repeat of iteration 0 plays "
                "the cast preset its name gives)"
            )
        trajs.append(cast_from_config(cfg, parsed.cast))
    if not specs:
        return []
    nominal = RodParams.from_config(cfg["rod"])
    perturbed = [perturb_rod(nominal, perturbation_frac, spec.seed) for spec in specs]
    arm = ArmParams.from_config(cfg["arm"])
    sim_cfg = cfg["simulation"]
    dt = require_positive(sim_cfg["dt_s"], "simulation.dt_s")
    duration = require_positive(sim_cfg["duration_s"], "simulation.duration_s")
    batch = simulate_batch([rod for rod, _ in perturbed], arm, trajs, dt, duration, full=True)
    assert batch.results is not None
    sidecars = []
    for c, (spec, (_, pert)) in enumerate(zip(specs, perturbed, strict=True)):
        res = batch.results[c]
        if res is None:
            raise SimulationError(f"take {spec.take}: {batch.failure(c)}")
        out = Path(spec.out_path)
        export_motive_csv(
            res.to_frame(),
            out,
            format_version=format_version,  # type: ignore[arg-type]
            units=units,  # type: ignore[arg-type]
            noise_mm=noise,
            seed=int(spec.seed),
            meta=res.metadata,
            take_name=out.stem,
            **_export_kwargs(cfg.get("export", {}) or {}),
        )
        sidecar = {
            "take": spec.take,
            "trajectory": str(spec.trajectory) if spec.trajectory is not None else None,
            "seed": int(spec.seed),
            "perturbation_frac": float(perturbation_frac),
            "perturbation": pert.to_dict(),
            "noise_mm": noise,
            "format_version": format_version,
            "units": units,
            "dt_s": dt,
            "duration_s": duration,
        }
        write_text_atomic(
            out.with_suffix(".json"), json.dumps(sidecar, indent=2, sort_keys=True) + "\n"
        )
        sidecars.append(sidecar)
    return sidecars
