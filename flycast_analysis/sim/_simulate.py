"""Simulate a cast: arm trajectory -> handle motion -> rod dynamics -> a result table.

:func:`simulate_cast` is the front end of the simulator: it samples the arm
trajectory, turns it into the prescribed motion of the rod handle with
:func:`~flycast_analysis.sim.hand_kinematics`, starts the rod at rest
relative to the handle in its static equilibrium, integrates with
:func:`~flycast_analysis.sim.simulate_rod` and returns a
:class:`SimResult`, which writes the Parquet file of ``flycast simulate``
(column convention: :mod:`flycast_analysis.sim`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .. import __version__
from .._validate import require_keys, require_positive
from ..errors import ConfigError, SimulationError
from ..io import atomic_path
from ._arm import ArmParams, HandKinematics, hand_kinematics
from ._casts import JointTrajectory
from ._counter import record_casts
from ._integrate import BaseMotion, RodTrajectory, simulate_rod, simulate_rod_batch
from ._modes import static_equilibrium
from ._params import RodParams

if TYPE_CHECKING:  # the tables are made on request: a study that only simulates never loads them
    import pandas as pd

#: Key of the JSON metadata in the Arrow schema of a simulation Parquet file.
METADATA_KEY = b"flycast"


def rod_to_dict(rod: RodParams) -> dict[str, Any]:
    """JSON-able rod parameters (SI units; the keys say the unit)."""
    return {
        "length_m": rod.length.tolist(),
        "com_from_base_m": rod.com_from_base.tolist(),
        "stiffness_Nm_per_rad": rod.stiffness.tolist(),
        "damping_Nms_per_rad": rod.damping.tolist(),
        "mass_kg": rod.mass.tolist(),
        "inertia_kgm2": rod.inertia.tolist(),
        "gravity_m_s2": float(rod.gravity),
    }


def check_steps(dt_s: float, duration_s: float) -> int:
    """N = round(duration_s / dt_s) integration steps; ConfigError naming a bad argument."""
    if not (isinstance(dt_s, int | float) and math.isfinite(dt_s) and dt_s > 0):
        raise ConfigError(f"dt_s must be > 0, got {dt_s!r}")
    if not (isinstance(duration_s, int | float) and math.isfinite(duration_s) and duration_s > 0):
        raise ConfigError(f"duration_s must be > 0, got {duration_s!r}")
    n = round(duration_s / dt_s)
    if n < 1:
        raise ConfigError(f"duration_s ({duration_s!r}) must be at least one step dt_s ({dt_s!r})")
    return n


def base_motion_from_trajectory(
    arm: ArmParams,
    rod: RodParams,
    traj: JointTrajectory,
    dt_s: float,
    duration_s: float,
) -> BaseMotion:
    """The prescribed handle motion for the integrator, sampled every dt_s / 2.

    Parameters
    ----------
    arm : ArmParams
        Arm geometry and angle reading.
    rod : RodParams
        The rod; its handle (link 1) is the hand, so J0 is the wrist. (Only
        the wrist and the handle angle enter the base motion.)
    traj : JointTrajectory
        The commanded arm angles.
    dt_s : float
        Integration step [s].
    duration_s : float
        Simulated time [s]; rounded to N = round(duration_s / dt_s) steps.

    Returns
    -------
    BaseMotion
        2 N + 1 samples at t = k dt/2 (RK4 evaluates the handle at half steps)
        of the J0 position [m], velocity [m/s], acceleration [m/s²] and the
        handle angle [rad], rate [rad/s], acceleration [rad/s²].

    Raises
    ------
    ConfigError
        dt_s or duration_s is not > 0.
    """
    del rod  # the hand has no offset from the handle: nothing rod-specific here
    return _arm_motion(arm, traj, dt_s, duration_s)[0]


def _arm_motion(
    arm: ArmParams, traj: JointTrajectory, dt_s: float, duration_s: float
) -> tuple[BaseMotion, tuple[NDArray, NDArray, NDArray], HandKinematics]:
    """The base motion, and the commanded angles and arm kinematics on its half-step grid."""
    n = check_steps(dt_s, duration_s)
    t = np.arange(2 * n + 1) * (0.5 * dt_s)
    q, qd, qdd = traj.evaluate(t)
    hk = hand_kinematics(arm, q, qd, qdd)
    base = BaseMotion(
        dt_s=float(dt_s),
        x=np.ascontiguousarray(hk.wrist_pos[:, 0]),
        y=np.ascontiguousarray(hk.wrist_pos[:, 1]),
        vx=np.ascontiguousarray(hk.wrist_vel[:, 0]),
        vy=np.ascontiguousarray(hk.wrist_vel[:, 1]),
        ax=np.ascontiguousarray(hk.wrist_acc[:, 0]),
        ay=np.ascontiguousarray(hk.wrist_acc[:, 1]),
        theta=np.ascontiguousarray(hk.handle_angle),
        omega=np.ascontiguousarray(hk.handle_rate),
        alpha=np.ascontiguousarray(hk.handle_acc),
    )
    return base, (q, qd, qdd), hk


@dataclass(frozen=True)
class SimResult:
    """One simulated cast, one row per integration step (N + 1 rows, t = k dt).

    Attributes
    ----------
    t : ndarray, shape (N+1,)
        Time from the cast start [s].
    theta, omega : ndarray, shape (N+1, n)
        Absolute link angles [rad] and rates [rad/s]; column 0 is the handle.
    joint_x, joint_y : ndarray, shape (N+1, n+1)
        Joint positions J0 (wrist) ... Jn (tip) in the cast frame [m].
    elbow_x, elbow_y : ndarray, shape (N+1,)
        Elbow position [m] (the shoulder is the origin).
    q, qd, qdd : ndarray, shape (N+1, 3)
        Commanded arm angles (s, e, w) in the arm's reading [rad], rates
        [rad/s], accelerations [rad/s²].
    metadata : dict
        JSON-able provenance: rod, arm, cast, dt_s, duration_s, version.
    """

    t: NDArray[np.float64]
    theta: NDArray[np.float64]
    omega: NDArray[np.float64]
    joint_x: NDArray[np.float64]
    joint_y: NDArray[np.float64]
    elbow_x: NDArray[np.float64]
    elbow_y: NDArray[np.float64]
    q: NDArray[np.float64]
    qd: NDArray[np.float64]
    qdd: NDArray[np.float64]
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def n_links(self) -> int:
        """Number of rod links n."""
        return int(self.theta.shape[1])

    @property
    def tip_x(self) -> NDArray[np.float64]:
        """Tip (J_n) x [m]."""
        return self.joint_x[:, -1]

    @property
    def tip_y(self) -> NDArray[np.float64]:
        """Tip (J_n) y [m]."""
        return self.joint_y[:, -1]

    def to_frame(self) -> pd.DataFrame:
        """The result as a DataFrame in the convention of :mod:`flycast_analysis.sim`."""
        import pandas as pd

        n = self.n_links
        cols: dict[str, NDArray[np.float64]] = {"t": self.t}
        for i in range(n):
            cols[f"theta_{i + 1}"] = self.theta[:, i]
        for i in range(n):
            cols[f"omega_{i + 1}"] = self.omega[:, i]
        for j in range(n + 1):
            cols[f"x_J{j}"] = self.joint_x[:, j]
            cols[f"y_J{j}"] = self.joint_y[:, j]
        cols["x_elbow"] = self.elbow_x
        cols["y_elbow"] = self.elbow_y
        cols["handle_angle"] = self.theta[:, 0]
        for k, s in enumerate("sew"):
            cols[f"arm_{s}"] = self.q[:, k]
        for k, s in enumerate("sew"):
            cols[f"arm_{s}_rate"] = self.qd[:, k]
        for k, s in enumerate("sew"):
            cols[f"arm_{s}_acc"] = self.qdd[:, k]
        return pd.DataFrame({k: np.asarray(v, dtype=np.float64) for k, v in cols.items()})

    def to_parquet(self, path: str | Path, metadata: Mapping[str, Any] | None = None) -> None:
        """Write :meth:`to_frame` to ``path`` atomically, with JSON metadata.

        The JSON object (``self.metadata`` updated with ``metadata``) is stored
        under the key ``b"flycast"`` of the Arrow schema metadata; read it back
        with :func:`read_sim_parquet`.
        """
        import pyarrow as pa
        import pyarrow.parquet as pq

        meta = {**self.metadata, **(dict(metadata) if metadata else {})}
        table = pa.Table.from_pandas(self.to_frame(), preserve_index=False)
        schema_meta = dict(table.schema.metadata or {})
        schema_meta[METADATA_KEY] = json.dumps(meta, sort_keys=True, allow_nan=False).encode()
        table = table.replace_schema_metadata(schema_meta)
        with atomic_path(path) as tmp:
            pq.write_table(table, tmp)

    def to_dict(self) -> dict[str, Any]:
        """JSON-able summary (metadata, number of samples, tip path extent [m])."""
        return {
            "metadata": self.metadata,
            "n_samples": int(self.t.size),
            "tip_x_range_m": [float(self.tip_x.min()), float(self.tip_x.max())],
            "tip_y_range_m": [float(self.tip_y.min()), float(self.tip_y.max())],
        }


def read_sim_parquet(path: str | Path) -> tuple[pd.DataFrame, dict[str, Any]]:
    """Read a simulation Parquet file written by :meth:`SimResult.to_parquet`.

    Returns
    -------
    frame : DataFrame
        The columns of :mod:`flycast_analysis.sim`.
    metadata : dict
        The JSON metadata (rod, arm, cast, dt_s, duration_s, version).

    Raises
    ------
    SimulationError
        The file is not Parquet or has no ``flycast`` metadata.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    p = Path(path)
    try:
        table = pq.read_table(p)
    except pa.ArrowInvalid as exc:
        raise SimulationError(f"{p}: not a readable Parquet file: {exc}") from None
    raw = (table.schema.metadata or {}).get(METADATA_KEY)
    if raw is None:
        raise SimulationError(f"{p}: not a flycast simulation result (no 'flycast' metadata)")
    try:
        meta = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise SimulationError(f"{p}: the 'flycast' metadata is not valid JSON") from None
    return table.to_pandas(), meta


def _traj_to_dict(traj: JointTrajectory) -> dict[str, Any]:
    to_dict = getattr(traj, "to_dict", None)
    if callable(to_dict):
        return dict(to_dict())
    return {"kind": type(traj).__name__, "name": traj.name, "t_end_s": float(traj.t_end_s)}


#: Static equilibria already solved, by (rod parameters, handle angle): an
#: iterative study simulates the same rod from the same initial pose many
#: times (the shaping changes the cast after t = 0, not its start).
_EQUILIBRIA: dict[tuple[Any, ...], NDArray[np.float64]] = {}


def _equilibrium(rod: RodParams, handle_angle_rad: float) -> NDArray[np.float64]:
    """:func:`static_equilibrium`, memoised on the exact values of its inputs."""
    values = (getattr(rod, f.name) for f in fields(rod))
    key = (
        *((v.dtype.str, v.shape, v.tobytes()) if isinstance(v, np.ndarray) else v for v in values),
        float(handle_angle_rad),
    )
    hit = _EQUILIBRIA.get(key)
    if hit is None:
        hit = np.asarray(static_equilibrium(rod, handle_angle_rad), dtype=np.float64)
        if len(_EQUILIBRIA) >= 64:  # bounded: a study uses a handful of rods and poses
            _EQUILIBRIA.clear()
        _EQUILIBRIA[key] = hit
    return hit.copy()


def _initial_state(rod: RodParams, base: BaseMotion) -> tuple[NDArray, NDArray]:
    """Static equilibrium at the initial handle angle, rotating rigidly at the handle's rate."""
    theta0 = _equilibrium(rod, float(base.theta[0]))
    omega0 = np.full(rod.n_links, float(base.omega[0]))
    return theta0, omega0


def sim_metadata(
    rod: RodParams,
    arm: ArmParams,
    traj: JointTrajectory,
    dt_s: float,
    duration_s: float,
    n_steps: int,
) -> dict[str, Any]:
    """The JSON-able provenance of one simulated cast (:attr:`SimResult.metadata`)."""
    return {
        "kind": "flycast.sim",
        "version": __version__,
        "rod": rod_to_dict(rod),
        "arm": arm.to_dict(),
        "cast": _traj_to_dict(traj),
        "dt_s": float(dt_s),
        "duration_s": float(duration_s),
        "n_steps": int(n_steps),
        "initial_state": "static equilibrium at the initial handle angle, rotating rigidly "
        "at the initial handle rate",
        "after_t_end": "arm holds its final angles (rates and accelerations 0)",
    }


def _result(
    rod: RodParams,
    arm: ArmParams,
    traj: JointTrajectory,
    base: BaseMotion,
    rt: RodTrajectory,
    dt_s: float,
    duration_s: float,
    half_steps: tuple[tuple[NDArray, NDArray, NDArray], HandKinematics] | None = None,
) -> SimResult:
    t = np.asarray(rt.t, dtype=np.float64)
    theta = np.asarray(rt.theta, dtype=np.float64)
    jx, jy = rt.joint_positions(rod, base)
    if half_steps is None:
        q, qd, qdd = traj.evaluate(t)
        elbow = hand_kinematics(arm, q, qd, qdd).elbow_pos
    else:
        # the base motion's samples at the integration steps: t = k dt is the
        # half-step grid's (2k) (dt / 2) to the bit, so these are what
        # evaluating at t would give, without evaluating twice
        (q, qd, qdd), hk = half_steps
        q, qd, qdd = (np.ascontiguousarray(a[::2]) for a in (q, qd, qdd))
        elbow = hk.elbow_pos[::2]
    meta = sim_metadata(rod, arm, traj, dt_s, duration_s, int(t.size - 1))
    return SimResult(
        t=t,
        theta=theta,
        omega=np.asarray(rt.omega, dtype=np.float64),
        joint_x=np.asarray(jx, dtype=np.float64),
        joint_y=np.asarray(jy, dtype=np.float64),
        elbow_x=elbow[:, 0].copy(),
        elbow_y=elbow[:, 1].copy(),
        q=q,
        qd=qd,
        qdd=qdd,
        metadata=meta,
    )


def simulate_cast(
    rod: RodParams,
    arm: ArmParams,
    traj: JointTrajectory,
    dt_s: float = 1e-3,
    duration_s: float = 2.0,
) -> SimResult:
    """Simulate the rod carried by the arm along one cast trajectory.

    Parameters
    ----------
    rod : RodParams
        The rod (Table 1 by default config).
    arm : ArmParams
        Arm geometry and angle reading.
    traj : JointTrajectory
        A :class:`~flycast_analysis.sim.GaussianCast` or
        :class:`~flycast_analysis.sim.SampledTrajectory`.
    dt_s : float
        RK4 step [s] (paper: 1 ms).
    duration_s : float
        Simulated time from the cast start [s] (default 2 s, as recorded in the
        paper); after the trajectory ends the arm holds its final angles.

    Returns
    -------
    SimResult

    Raises
    ------
    ConfigError
        dt_s or duration_s not > 0.
    SimulationError
        The state became non-finite.

    Notes
    -----
    Initial state: the rod hangs in its static equilibrium (gravity against
    the joint springs) at the initial handle angle, and every link rotates
    rigidly with the handle's initial rate (omega_i(0) = handle rate), so
    the rod starts with no bending rate relative to the handle. The Gaussian
    casts start with a handle rate of ~4e-5 of the peak, hence practically
    at rest.
    """
    base, commanded, hk = _arm_motion(arm, traj, dt_s, duration_s)
    theta0, omega0 = _initial_state(rod, base)
    rt = simulate_rod(rod, base, theta0, omega0)
    n_steps = check_steps(dt_s, duration_s)
    record_casts(single=1, steps=n_steps)
    duration = n_steps * dt_s
    return _result(rod, arm, traj, base, rt, dt_s, duration, (commanded, hk))


def simulate_casts(
    rod: RodParams,
    arm: ArmParams,
    trajs: Sequence[JointTrajectory],
    dt_s: float = 1e-3,
    duration_s: float = 2.0,
) -> list[SimResult]:
    """Simulate many casts of one rod and arm in one batch call (for sweeps).

    Same as ``[simulate_cast(rod, arm, tr, dt_s, duration_s) for tr in trajs]``
    but integrated by :func:`~flycast_analysis.sim.simulate_rod_batch`.
    """
    if not trajs:
        return []
    bases = [base_motion_from_trajectory(arm, rod, tr, dt_s, duration_s) for tr in trajs]
    init = [_initial_state(rod, b) for b in bases]
    theta0 = np.stack([th for th, _ in init])
    omega0 = np.stack([om for _, om in init])
    rts = simulate_rod_batch(rod, bases, theta0, omega0)
    n_steps = check_steps(dt_s, duration_s)
    record_casts(batched=len(trajs), batches=1, steps=n_steps * len(trajs))
    dur = n_steps * dt_s
    return [
        _result(rod, arm, tr, b, rt, dt_s, dur) for tr, b, rt in zip(trajs, bases, rts, strict=True)
    ]


_SIM_KEYS = ("dt_s", "duration_s", "cast")


@dataclass(frozen=True)
class SimulationSettings:
    """The ``simulation`` config section: step [s], duration [s], default cast name."""

    dt_s: float = 1e-3
    duration_s: float = 2.0
    cast: str = "table1"

    @classmethod
    def from_config(cls, sim: Mapping[str, Any], key: str = "simulation") -> SimulationSettings:
        """Validate the ``simulation`` section.

        Raises
        ------
        ConfigError
            Unknown or missing key, dt_s or duration_s not > 0, duration_s
            shorter than one step, or cast not a string; names the dotted key.
        """
        require_keys(sim, _SIM_KEYS, key)
        dt = require_positive(sim["dt_s"], f"{key}.dt_s")
        dur = require_positive(sim["duration_s"], f"{key}.duration_s")
        if dur < dt:
            raise ConfigError(f"{key}.duration_s must be >= {key}.dt_s ({dt!r}), got {dur!r}")
        cast = sim["cast"]
        if not isinstance(cast, str) or not cast:
            raise ConfigError(f"{key}.cast must be a cast name, got {cast!r}")
        return cls(dt, dur, cast)
