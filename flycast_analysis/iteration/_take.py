"""What the loop measures: one take of a robot file, in the file's own time.

A :class:`Take` is the same record whichever plant made it: a lab take
(a Motive or C3D file analysed by :mod:`flycast_analysis.analysis`: its
analysis JSON and track, :func:`take_from_analysis`) or a cast played on the
bundled simulator (:func:`take_from_simulation`). Every update reads takes
only through it, so the loop is written once for both plants.

Time: a take's arrays and events are on the *trajectory's* clock (t = 0 at the
first row of the robot file the take played). A lab's recording may start
before the robot moves; :func:`align_take` finds that offset from the
measured handle rotation against the commanded one, and refuses a take whose
handle does not follow its file (a wrong cast label, a wrong iteration, a
file changed after it was played).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from .._validate import is_number
from ..errors import TakeError
from ..sim import ArmParams, JointTrajectory, hand_kinematics

_F64 = NDArray[np.float64]

#: What a take is for: a repeat of the iteration's file, or one of its two
#: time-scaled probes (the file played slower or faster: a rod whose modes are
#: off by the probe band, measured on the lab's own rod; :mod:`._probes`).
Purpose = Literal["repeat", "probe_slow", "probe_fast"]
PURPOSES: tuple[str, ...] = ("repeat", "probe_slow", "probe_fast")

#: Largest RMS mismatch of the measured handle rate against the commanded one,
#: relative to the commanded peak rate [1], for a take to count as a take of its
#: file. Heuristic, measured: a take of its own file gives 0.002-0.01 (0.1 mm
#: marker noise, 120 Hz); the forward cast's take read as the back cast's gives
#: 2.0, a take of iteration 1 read as iteration 0's 0.3-0.6.
MAX_HANDLE_MISMATCH = 0.15
#: Largest time offset searched between a take and its file [s] (a recording
#: may start up to this long before the robot moves).
MAX_OFFSET_S = 10.0


@dataclass(frozen=True)
class ModelEstimate:
    """The second-order model a take's analysis identified (the paper's update reads it).

    Attributes
    ----------
    omega_n_rad_s : float
        Natural frequency [rad/s].
    zeta : float
        Damping ratio [1].
    delta0 : float
        Model state at the RSP [rad].
    delta_dot0 : float
        Its rate [rad/s].
    L2_m : float
        Effective rod length of the model [m].
    """

    omega_n_rad_s: float
    zeta: float
    delta0: float
    delta_dot0: float
    L2_m: float


@dataclass(frozen=True)
class Take:
    """One measured take of a robot file.

    Attributes
    ----------
    name : str
        The take's name (its file's stem, or the simulated take's label).
    purpose : str
        One of :data:`PURPOSES`.
    t : ndarray
        Sample times on the trajectory's clock [s].
    tip_x, tip_y : ndarray
        Rod tip in the cast frame (x horizontal in the casting plane, y up) [m].
    butt_x, butt_y : ndarray
        Handle butt (the wrist, J0) in the same frame [m].
    lag_m : ndarray
        Tip lag deflection in the handle frame [m] (the ILC reads its free decay).
    peak_to_peak_m : float
        Residual peak-to-peak of the tip over W from the measured arm stop [m].
    rsp_time_s : float
        Rod straight position on the trajectory's clock [s].
    arm_stop_time_s : float
        Measured arm stop on the trajectory's clock [s].
    model : ModelEstimate or None
        The identified model, if the analysis identified one.
    model_error : str or None
        Why no model was identified (the analysis' message), else None.
    time_offset_s : float
        Take clock minus trajectory clock [s] (0 for a simulated take).
    handle_mismatch : float
        RMS of measured minus commanded handle rate over the commanded peak rate [1].
    source : str
        Where the take came from (its file, or "simulator").
    sim, measurement : object, optional
        A simulated take's :class:`~flycast_analysis.sim.SimResult` and its
        :class:`~flycast_analysis.analysis.SimMeasurement` (the studies read them).
    """

    name: str
    purpose: str
    t: _F64
    tip_x: _F64
    tip_y: _F64
    butt_x: _F64
    butt_y: _F64
    lag_m: _F64
    peak_to_peak_m: float
    rsp_time_s: float
    arm_stop_time_s: float
    model: ModelEstimate | None = None
    model_error: str | None = None
    time_offset_s: float = 0.0
    handle_mismatch: float = 0.0
    source: str = "simulator"
    sim: Any = field(default=None, repr=False, compare=False)
    measurement: Any = field(default=None, repr=False, compare=False)

    def tip_deviation(
        self, start_s: float, window_s: float, dt_s: float, scale: float = 1.0
    ) -> _F64:
        """The tip's x and y deviation from their means over the window [m].

        Samples at ``start_s + k dt_s scale`` (k = 0 ... round(window_s / dt_s) - 1)
        on the trajectory's clock, interpolated by a cubic spline (the take is
        sampled at 120 Hz: linear interpolation would err by ~3 % of a 10 Hz
        mode's amplitude). ``scale`` reads a probe played ``scale`` times slower
        at the same phases of its own motion.
        """
        from scipy.interpolate import CubicSpline

        n = round(window_s / dt_s)
        ts = start_s + np.arange(n) * dt_s * scale
        if ts[-1] > self.t[-1] + 1e-9 or ts[0] < self.t[0] - 1e-9:
            raise TakeError(
                f"{self.source}: the window {ts[0]:.3f}-{ts[-1]:.3f} s (trajectory clock) is "
                f"outside the take ({self.t[0]:.3f}-{self.t[-1]:.3f} s): record longer"
            )
        ok = np.isfinite(self.tip_x) & np.isfinite(self.tip_y)
        x = CubicSpline(self.t[ok], self.tip_x[ok])(ts)
        y = CubicSpline(self.t[ok], self.tip_y[ok])(ts)
        return np.concatenate([x - x.mean(), y - y.mean()])

    def relative_tip(self) -> tuple[_F64, _F64, _F64]:
        """(t, tip - butt x, tip - butt y) [s], [m], [m] at the finite samples."""
        dx, dy = self.tip_x - self.butt_x, self.tip_y - self.butt_y
        ok = np.isfinite(dx) & np.isfinite(dy)
        return self.t[ok], dx[ok], dy[ok]

    def summary(self) -> dict[str, Any]:
        """JSON-able plain types (no time series)."""
        return {
            "name": self.name,
            "purpose": self.purpose,
            "peak_to_peak_m": self.peak_to_peak_m,
            "rsp_time_s": self.rsp_time_s,
            "arm_stop_time_s": self.arm_stop_time_s,
            "time_offset_s": self.time_offset_s,
            "handle_mismatch": self.handle_mismatch,
            "source": self.source,
        }


# ------------------------------------------------------------- alignment
@dataclass(frozen=True)
class Alignment:
    """How a take's clock relates to its file's.

    Attributes
    ----------
    offset_s : float
        Take time minus trajectory time [s].
    mismatch : float
        RMS of measured minus commanded handle rate over the commanded peak rate [1].
    """

    offset_s: float
    mismatch: float


def commanded_handle_rate(traj: JointTrajectory, arm: ArmParams, t: _F64) -> _F64:
    """The handle's commanded angular rate at ``t`` (trajectory clock) [rad/s]."""
    q, qd, qdd = traj.evaluate(t)
    return np.asarray(hand_kinematics(arm, q, qd, qdd).handle_rate, dtype=np.float64)


def align_take(
    t: _F64,
    handle_angle: _F64,
    traj: JointTrajectory,
    arm: ArmParams,
    *,
    source: str = "take",
    max_mismatch: float = MAX_HANDLE_MISMATCH,
) -> Alignment:
    """The take's clock offset from its file, from the handle rotation.

    The measured handle rate (a central difference of the unwrapped handle
    angle, which needs no marker-placement offset) is matched to the
    commanded one: first on a grid of whole frames over +-:data:`MAX_OFFSET_S`,
    then refined by a parabola through the three best frames. Rates rather
    than angles, so that a handle marker pair that is not exactly on the
    handle axis (a constant angle offset) does not matter.

    Raises
    ------
    TakeError
        The measured rotation does not follow the file: the mismatch after
        alignment exceeds ``max_mismatch`` (the message gives both, and the
        likely causes).
    """
    t = np.asarray(t, dtype=np.float64)
    h = np.asarray(handle_angle, dtype=np.float64)
    ok = np.isfinite(h)
    if ok.sum() < 10:
        raise TakeError(f"{source}: too few handle samples ({int(ok.sum())}) to align the take")
    t, h = t[ok], h[ok]
    rate = np.gradient(h, t)
    dt = float(np.median(np.diff(t)))
    t_cmd = np.arange(0.0, float(traj.t_end_s) + 0.5, dt)
    w_cmd = commanded_handle_rate(traj, arm, t_cmd)
    peak = float(np.max(np.abs(w_cmd)))
    if not peak > 0:
        raise TakeError(f"{source}: the commanded trajectory never turns the handle")

    def cost(offset: float) -> float:
        w_meas = np.interp(t_cmd + offset, t, rate, left=np.nan, right=np.nan)
        good = np.isfinite(w_meas)
        if good.sum() < 0.9 * t_cmd.size:
            return math.inf
        return float(np.sqrt(np.mean((w_meas[good] - w_cmd[good]) ** 2)))

    n = int(min(MAX_OFFSET_S, max(float(t[-1] - t[0]), dt)) / dt)
    grid = np.arange(-n, n + 1) * dt
    costs = np.array([cost(float(o)) for o in grid])
    if not np.isfinite(costs).any():
        raise TakeError(
            f"{source}: the take ({t[0]:.2f}-{t[-1]:.2f} s) is shorter than its file "
            f"({traj.t_end_s:.2f} s)"
        )
    i = int(np.nanargmin(costs))
    offset = float(grid[i])
    if 0 < i < grid.size - 1 and np.all(np.isfinite(costs[i - 1 : i + 2])):
        c0, c1, c2 = costs[i - 1 : i + 2] ** 2
        denom = c0 - 2 * c1 + c2
        if denom > 0:
            offset += float(np.clip(0.5 * (c0 - c2) / denom, -1.0, 1.0)) * dt
    mismatch = cost(offset) / peak
    if not mismatch <= max_mismatch:
        raise TakeError(
            f"{source}: the handle does not follow its robot file: RMS rate mismatch "
            f"{mismatch:.2f} of the commanded peak ({math.degrees(peak):.0f} deg/s) after the "
            f"best time alignment (bound {max_mismatch:g}); a take of another cast, another "
            "iteration's file, or a file changed after it was played"
        )
    return Alignment(offset, float(mismatch))


# ------------------------------------------------------ from an analysis
_EVENT_KEYS = ("rsp_time_s", "arm_stop_time_s", "peak_to_peak_m")
_MODEL_KEYS = ("omega_n_rad_s", "zeta", "delta0", "delta_dot0", "L2_m")
_TRACK_COLUMNS = ("t", "tip_x", "tip_y", "handle_x", "handle_y", "handle_angle", "lag_deflection_m")


def _number(analysis: Mapping[str, Any], key: str, source: str) -> float:
    v: Any = analysis.get(key)
    if not is_number(v) or not math.isfinite(v):
        raise TakeError(f"{source}: {key} must be a finite number, got {v!r}")
    return float(v)


def _model(analysis: Mapping[str, Any], source: str) -> ModelEstimate | None:
    values = [analysis.get(k) for k in _MODEL_KEYS]
    if all(v is None for v in values):
        return None
    return ModelEstimate(*(_number(analysis, k, source) for k in _MODEL_KEYS))


def _identification_error(analysis: Mapping[str, Any]) -> str | None:
    reason = analysis.get("identification_error")
    return str(reason) if reason else None


def take_from_analysis(
    analysis: Mapping[str, Any],
    track: Mapping[str, Any],
    *,
    purpose: str,
    trajectory: JointTrajectory,
    arm: ArmParams,
    source: str,
) -> Take:
    """A lab take from its analysis JSON and track, on its file's clock.

    Parameters
    ----------
    analysis : mapping
        The take's ``results/analysis/{take}.json`` (``flycast analyze``).
    track : mapping
        Its track columns (``results/tracks/{take}.parquet``).
    purpose : str
        One of :data:`PURPOSES`.
    trajectory : JointTrajectory
        The file the take played (a probe's time-scaled file for a probe).
    arm : ArmParams
        The arm (its reading gives the commanded handle angle).
    source : str
        The take's name or file, for messages.

    Raises
    ------
    TakeError
        A missing or non-numeric field (a boolean is no number), an RSP or
        arm stop outside the commanded motion, a track without the columns the
        loop reads, or a handle that does not follow its file.
    """
    if purpose not in PURPOSES:
        raise TakeError(f"{source}: purpose must be one of {', '.join(PURPOSES)}, got {purpose!r}")
    missing = [c for c in _TRACK_COLUMNS if c not in track]
    if missing:
        raise TakeError(f"{source}: the track has no column {missing[0]!r}")
    cols = {c: np.asarray(track[c], dtype=np.float64) for c in _TRACK_COLUMNS}
    if cols["t"].size < 10:
        raise TakeError(f"{source}: the track has {cols['t'].size} samples")
    rsp, stop, p2p = (_number(analysis, k, source) for k in _EVENT_KEYS)
    model = _model(analysis, source)
    al = align_take(cols["t"], cols["handle_angle"], trajectory, arm, source=source)
    t_traj = cols["t"] - al.offset_s
    rsp_traj, stop_traj = rsp - al.offset_s, stop - al.offset_s
    if not 0.0 < rsp_traj < float(trajectory.t_end_s):
        raise TakeError(
            f"{source}: rsp_time_s {rsp:.4g} s is {rsp_traj:.4g} s on its file's clock, outside "
            f"the commanded motion (0-{trajectory.t_end_s:.4g} s)"
        )
    return Take(
        name=str(analysis.get("trial") or source),
        purpose=purpose,
        t=t_traj,
        tip_x=cols["tip_x"],
        tip_y=cols["tip_y"],
        butt_x=cols["handle_x"],
        butt_y=cols["handle_y"],
        lag_m=cols["lag_deflection_m"],
        peak_to_peak_m=p2p,
        rsp_time_s=rsp_traj,
        arm_stop_time_s=stop_traj,
        model=model,
        model_error=None if model is not None else _identification_error(analysis),
        time_offset_s=al.offset_s,
        handle_mismatch=al.mismatch,
        source=source,
    )


# ---------------------------------------------------- from the simulator
def take_from_simulation(
    sim: Any, measurement: Any, *, name: str, purpose: str, x0_source: str = "fit"
) -> Take:
    """A take of a simulated cast (``sim``: a :class:`~flycast_analysis.sim.SimResult`;
    ``measurement``: its :func:`~flycast_analysis.analysis.measure_sim`), at the
    simulator's rate, on the trajectory's clock; the model's state at the RSP
    from ``x0_source`` ("fit" or "measured")."""
    from ..analysis import tip_lag

    lag, _, _ = tip_lag(sim)
    fit = measurement.fit
    model = None
    if fit is not None:
        d0, dd0 = measurement.x0(x0_source)
        model = ModelEstimate(fit.omega_n_rad_s, fit.zeta, d0, dd0, fit.L2_m)
    return Take(
        name=name,
        purpose=purpose,
        t=np.asarray(sim.t, dtype=np.float64),
        tip_x=np.asarray(sim.tip_x, dtype=np.float64),
        tip_y=np.asarray(sim.tip_y, dtype=np.float64),
        butt_x=np.asarray(sim.joint_x[:, 0], dtype=np.float64),
        butt_y=np.asarray(sim.joint_y[:, 0], dtype=np.float64),
        lag_m=np.asarray(lag, dtype=np.float64),
        peak_to_peak_m=float(measurement.p2p_stop.value_m),
        rsp_time_s=float(measurement.rsp.t_s),
        arm_stop_time_s=float(measurement.arm_stop_t_s),
        model=model,
        model_error=None if model is not None else measurement.fit_error,
        sim=sim,
        measurement=measurement,
    )


def mean_peak_to_peak(takes: Sequence[Take]) -> tuple[float, float, int]:
    """(mean [m], sample sd [m] (NaN for one take), n) of the takes' peak-to-peak."""
    v = np.array([tk.peak_to_peak_m for tk in takes], dtype=np.float64)
    if v.size == 0:
        return math.nan, math.nan, 0
    sd = float(np.std(v, ddof=1)) if v.size > 1 else math.nan
    return float(np.mean(v)), sd, int(v.size)
