"""Simulate a batch of casts in one compiled call: each its own rod and trajectory.

:func:`simulate_batch` is :func:`~flycast_analysis.sim.simulate_cast` for N
casts at once (one arm, one step, one length): the handle motion of every
cast is evaluated inside the compiled kernel, the casts run one per SIMD lane
in chunks spread over the cores (:mod:`flycast_analysis.sim._batch_kernel`
explains the layout), and the result is light by default, the tip and the
wrist (J0) of every cast as (N, samples) arrays, with a per-cast failure
record instead of an exception. Each cast equals ``simulate_cast`` of that
cast to rounding (the kernel's sin, cos, exp and normal CDF are its own,
branch-free so that they vectorise, within a few ulp of libm's, numpy's and
scipy's; the tests hold the tip to 1e-12 m).

The casts may have their own lengths (``duration_s`` a sequence): the kernel
runs them all to the longest, and each cast is then read to its own end, as
its own ``simulate_cast`` would have recorded it (the steps before a cast's
end do not depend on how long it runs on).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray
from scipy.special import ndtr

from ..errors import ConfigError
from ._arm import ArmParams
from ._batch_kernel import KIND_GAUSSIAN, KIND_HERMITE, LANES, NARROW_LANES, batch_kernel
from ._casts import GaussianCast, JointTrajectory, SampledTrajectory
from ._counter import record_casts
from ._dynamics import chain_coefficients
from ._params import RodParams
from ._simulate import SimResult, check_steps, sim_metadata

__all__ = ["BatchResult", "simulate_batch"]

_F64 = NDArray[np.float64]


@dataclass(frozen=True)
class BatchResult:
    """N simulated casts: tip and wrist tracks, and which casts failed.

    Attributes
    ----------
    t : ndarray, shape (S,)
        Sample times [s]: every ``stride``-th integration step, t = k dt, to
        the longest cast's end.
    tip_x, tip_y : ndarray, shape (N, S)
        Rod tip (J_n) in the cast frame [m]; NaN from a failed cast's failing
        step on, and after a shorter cast's own end.
    wrist_x, wrist_y : ndarray, shape (N, S)
        Wrist (J0, the handle's butt end) [m] (the prescribed arm motion, so
        finite even for a failed cast; NaN after a shorter cast's own end).
    failed_step : ndarray of int64, shape (N,)
        -1 for a cast that ran to the end; else the first integration step k
        (t = k dt) whose state is not finite or has blown up (a link angle
        beyond 1e5 rad), or 0 if the rod has no static equilibrium at the
        cast's initial handle angle (Newton did not converge). Where
        :func:`~flycast_analysis.sim.simulate_cast` raises, at the first
        non-finite state, a blown-up cast is caught a step or two earlier.
    results : tuple of (SimResult or None), optional
        With ``full=True``: each cast's :class:`~flycast_analysis.sim.SimResult`
        at every step (None for a failed cast); else None.
    dt_s : float
        Integration step [s].
    duration_s : float
        Simulated time N dt of the longest cast [s].
    stride : int
        Integration steps per output sample.
    n_steps : ndarray of int64, shape (N,), optional
        Each cast's own integration steps (its record is steps 0 ... n_steps);
        None when every cast runs the whole ``duration_s``.
    """

    t: _F64
    tip_x: _F64
    tip_y: _F64
    wrist_x: _F64
    wrist_y: _F64
    failed_step: NDArray[np.int64]
    results: tuple[SimResult | None, ...] | None
    dt_s: float
    duration_s: float
    stride: int
    n_steps: NDArray[np.int64] | None = None

    @property
    def n_casts(self) -> int:
        """Number of casts N."""
        return int(self.failed_step.size)

    @property
    def ok(self) -> NDArray[np.bool_]:
        """True for each cast that ran to the end, shape (N,)."""
        return np.asarray(self.failed_step < 0)

    @property
    def failed_t_s(self) -> _F64:
        """When each cast failed [s] (NaN for a cast that did not), shape (N,)."""
        return np.where(self.failed_step < 0, np.nan, self.failed_step * self.dt_s)

    def failure(self, c: int) -> str | None:
        """Why cast ``c`` failed, worded as simulate_cast words it (None: it did not)."""
        step = int(self.failed_step[c])
        if step < 0:
            return None
        if step == 0:
            return "the rod has no static equilibrium at the cast's initial handle angle"
        return (
            f"rod simulation state became non-finite at t = {step * self.dt_s:.6g} s "
            f"(step {step}, dt_s = {self.dt_s!r}); the step may be too large for the rod"
        )


#: Whether this process runs its batches on the threaded kernel (:func:`single_thread_batches`).
_THREADED = [True]


def single_thread_batches() -> None:
    """Run this process's later batches on one thread (no threading layer).

    For a worker process forked from one that may have run a batch: GNU
    OpenMP, numba's threading layer here, aborts a forked child that uses it
    again. A pool of such workers gets its parallelism from its processes.
    """
    _THREADED[0] = False


#: CPU time per cast of a chunk [ms], by chunk width (measured on the 2 s
#: Table 1 cast; only their ratio matters to :func:`chunk_width`).
_CAST_COST = {NARROW_LANES: 0.46, LANES: 0.36}


def chunk_width(n_casts: int, threaded: bool, n_threads: int) -> int:
    """The chunk width that finishes ``n_casts`` casts soonest on ``n_threads`` threads.

    The chunks share the threads in rounds; a round takes a chunk's time, its
    width x its cost per cast. The wide chunk costs less per cast, the narrow
    one spreads a small batch over more threads: 16 casts on 2 threads are one
    round of one wide chunk (5.8 ms) or one round of two narrow ones (3.7 ms),
    32 casts one round of two wide chunks (11.5 ms against 14.7 ms for two
    rounds of narrow ones). On one thread the wide chunk always wins.
    """
    if not threaded or n_threads < 2:
        return LANES

    def finish(width: int) -> float:
        chunks = -(-n_casts // width)
        rounds = -(-chunks // n_threads)
        return rounds * width * _CAST_COST[width]

    return NARROW_LANES if finish(NARROW_LANES) < finish(LANES) else LANES


def _as_list(value: Any, name: str, kind: type) -> list[Any] | None:
    """``value`` as a list if it is a sequence, None if it is a single ``kind``."""
    if isinstance(value, kind):
        return None
    if isinstance(value, str | bytes) or not isinstance(value, Sequence):
        raise ConfigError(
            f"{name} must be a {kind.__name__} or a sequence of them, got {type(value).__name__}"
        )
    return list(value)


def _check_casts(
    rods: RodParams | Sequence[RodParams],
    trajs: JointTrajectory | Sequence[JointTrajectory],
) -> tuple[list[RodParams], list[JointTrajectory]]:
    """One rod and one trajectory per cast (a single one of either is shared), checked."""
    rod_list = _as_list(rods, "rods", RodParams)
    traj_list = (
        None
        if type(trajs) in (GaussianCast, SampledTrajectory)
        else _as_list(trajs, "trajs", JointTrajectory)
    )
    for name, items in (("rods", rod_list), ("trajs", traj_list)):
        if items is not None and not items:
            raise ConfigError(f"{name} must hold at least one cast, got an empty sequence")
    if rod_list is None and traj_list is None:
        rod_list, traj_list = [rods], [trajs]
    elif rod_list is None:
        rod_list = [rods] * len(traj_list or [])
    elif traj_list is None:
        traj_list = [trajs] * len(rod_list)
    assert traj_list is not None
    if len(rod_list) != len(traj_list):
        raise ConfigError(
            f"rods and trajs must have the same length (one rod per cast), got "
            f"{len(rod_list)} rods and {len(traj_list)} trajectories"
        )
    for i, rod in enumerate(rod_list):
        if not isinstance(rod, RodParams):
            raise ConfigError(f"rods[{i}] must be a RodParams, got {type(rod).__name__}")
        if rod.n_links != rod_list[0].n_links:
            raise ConfigError(
                f"rods[{i}] has {rod.n_links} links but rods[0] has {rod_list[0].n_links}; "
                "a batch needs one link count"
            )
    for i, tr in enumerate(traj_list):
        # the concrete types first: a Protocol isinstance costs ~15 us
        if type(tr) not in (GaussianCast, SampledTrajectory) and not isinstance(
            tr, JointTrajectory
        ):
            raise ConfigError(
                f"trajs[{i}] must be a JointTrajectory (name, t_end_s, evaluate), "
                f"got {type(tr).__name__}"
            )
    return rod_list, traj_list


def _check_stride(stride: Any, n_steps: int) -> int:
    if isinstance(stride, bool) or not isinstance(stride, int | np.integer):
        raise ConfigError(f"stride must be an integer >= 1, got {stride!r}")
    if not 1 <= stride <= n_steps:
        raise ConfigError(f"stride must be between 1 and the {n_steps} steps, got {stride!r}")
    return int(stride)


def _pack_rods(rods: list[RodParams], index: NDArray[np.intp]) -> tuple[_F64, ...]:
    """A, S, inertia, length, stiffness, damping, gravity with the casts last, (.., P)."""
    unique: dict[int, int] = {}
    first: list[RodParams] = []
    slot = np.empty(len(rods), dtype=np.intp)
    for i, rod in enumerate(rods):
        j = unique.setdefault(id(rod), len(first))
        if j == len(first):
            first.append(rod)
        slot[i] = j
    coef = [chain_coefficients(rod) for rod in first]
    per = slot[index]

    def stack(values: list[Any]) -> _F64:
        a = np.asarray(values, dtype=np.float64)  # (U, ...)
        return np.ascontiguousarray(np.moveaxis(a[per], 0, -1))

    return (
        stack([a for a, _ in coef]),
        stack([s for _, s in coef]),
        stack([r.inertia for r in first]),
        stack([r.length for r in first]),
        stack([r.stiffness for r in first]),
        stack([r.damping for r in first]),
        stack([float(r.gravity) for r in first]),
    )


def _pack_trajectories(
    trajs: list[JointTrajectory], index: NDArray[np.intp], n_steps: int, dt_s: float
) -> tuple[Any, ...]:
    """The trajectories as the kernel reads them: kinds, Gaussian parameters, knot tables.

    A Gaussian cast is evaluated in closed form; a sampled table by its
    quintic Hermite; any other :class:`JointTrajectory` is evaluated here on
    the half-step grid and given to the kernel as a table with a knot at
    every sample (which the Hermite returns at its knots, to rounding).
    """
    p = index.size
    kind = np.empty(p, dtype=np.int64)
    gauss = np.zeros((7, 3, p))
    # sigma of the non-Gaussian lanes: the kernel evaluates the Gaussian on
    # every lane and discards these, so they only need to stay finite
    gauss[3] = 1.0
    knot_off = np.zeros(p, dtype=np.int64)
    knot_num = np.full(p, 2, dtype=np.int64)
    # offset 0: a two-knot dummy table for the Gaussian lanes
    t_parts: list[_F64] = [np.array([0.0, 1.0])]
    q_parts: list[_F64] = [np.zeros((2, 3))]
    qd_parts: list[_F64] = [np.zeros((2, 3))]
    qdd_parts: list[_F64] = [np.zeros((2, 3))]
    offset = 2
    grid = np.arange(2 * n_steps + 1, dtype=np.float64) * (0.5 * dt_s)
    placed: dict[int, tuple[int, int, int]] = {}
    for c in range(p):
        tr = trajs[index[c]]
        key = id(tr)
        if key not in placed:
            if type(tr) is GaussianCast:
                placed[key] = (KIND_GAUSSIAN, 0, 2)
            else:
                if type(tr) is SampledTrajectory:
                    t, q, qd, qdd = tr.t, tr.q, tr.qd, tr.qdd
                else:
                    t = grid
                    q, qd, qdd = (np.asarray(a, dtype=np.float64) for a in tr.evaluate(grid))
                t_parts.append(t)
                q_parts.append(q)
                qd_parts.append(qd)
                qdd_parts.append(qdd)
                placed[key] = (KIND_HERMITE, offset, t.size)
                offset += t.size
        kind[c], knot_off[c], knot_num[c] = placed[key]
        if kind[c] == KIND_GAUSSIAN:
            assert isinstance(tr, GaussianCast)
            gauss[0, :, c] = tr.theta0
            gauss[1, :, c] = tr.theta_scale
            gauss[2, :, c] = tr.mu
            gauss[3, :, c] = tr.sigma
            # the same expressions as GaussianCast._raw, so the same bits
            gauss[4, :, c] = tr.theta_scale / (math.sqrt(2.0 * math.pi) * tr.sigma)
            gauss[5, :, c] = ndtr(-tr.mu / tr.sigma)
            gauss[6, 0, c] = tr.t_end
    kt = np.concatenate(t_parts)
    kq, kqd, kqdd = (
        np.ascontiguousarray(np.concatenate(a).T) for a in (q_parts, qd_parts, qdd_parts)
    )
    return kind, gauss, knot_off, knot_num, kt, kq, kqd, kqdd


def simulate_batch(
    rods: RodParams | Sequence[RodParams],
    arm: ArmParams,
    trajs: JointTrajectory | Sequence[JointTrajectory],
    dt_s: float = 1e-3,
    duration_s: float | Sequence[float] = 2.0,
    *,
    stride: int = 1,
    full: bool = False,
) -> BatchResult:
    """Simulate N casts, each its own rod and trajectory, in one compiled call.

    Parameters
    ----------
    rods : RodParams or sequence of RodParams
        One rod per cast, or one rod for all; every rod has the same number of
        links.
    arm : ArmParams
        Arm geometry and angle reading (shared).
    trajs : JointTrajectory or sequence of JointTrajectory
        One trajectory per cast, or one for all rods.
    dt_s : float
        RK4 step [s] (shared).
    duration_s : float or sequence of float
        Simulated time [s], shared or one per cast (N = round(duration_s /
        dt_s) steps); after its end each trajectory holds its final angles.
        Casts of different lengths all run to the longest; each is read to its
        own end (module docstring), so one batch can hold a file and its
        time-scaled probes.
    stride : int
        Output every ``stride``-th step (1: every step).
    full : bool
        Also build each cast's :class:`~flycast_analysis.sim.SimResult`.

    Returns
    -------
    BatchResult
        Tip and wrist tracks (N, samples) [m], each cast's failure step (-1:
        none), and with ``full`` the SimResults.

    Raises
    ------
    ConfigError
        ``dt_s`` or ``duration_s`` not > 0, ``stride`` not in 1 ... N steps, an
        empty batch, rods, trajs or durations of different lengths, a rod that is not a
        RodParams or has another link count than ``rods[0]``, or a trajectory
        that is not a JointTrajectory. The message names the argument and value.

    Notes
    -----
    Each cast is what :func:`~flycast_analysis.sim.simulate_cast` computes
    (same initial state: the static equilibrium at the initial handle angle,
    rotating rigidly with the handle's initial rate; same RK4 on the same
    half-step samples), to rounding: the kernel's sin, cos and exp are its
    own (within 1 ulp of libm's), its normal CDF within 4 ulp of scipy's. A
    cast whose state blows up (an unstable step for a stiff rod) gets its
    ``failed_step`` and NaN tip samples from then on; the other casts are
    unaffected.

    The first call for a link count and chunk width (16 lanes, or 8 for a
    batch of a few casts: :func:`chunk_width`) compiles the kernel (~25 s on
    a 2-core machine) and caches it on disk; later processes load it in ~0.1 s.
    """
    for name, value in (("dt_s", dt_s), ("duration_s", duration_s)):
        if isinstance(value, bool):
            raise ConfigError(f"{name} must be a number > 0, got {value!r}")
    # the arguments in the order of the signature (per-cast durations once the casts are known)
    if _is_number_like(duration_s):
        _check_stride(stride, check_steps(dt_s, duration_s))  # type: ignore[arg-type]
    else:
        check_steps(dt_s, dt_s)
    if not isinstance(arm, ArmParams):
        raise ConfigError(f"arm must be an ArmParams, got {type(arm).__name__}")
    rod_list, traj_list = _check_casts(rods, trajs)
    n_casts = len(traj_list)
    own_steps = _check_durations(duration_s, dt_s, n_casts)
    n_steps = int(own_steps.max())
    stride = _check_stride(stride, n_steps)
    record_casts(batched=n_casts, batches=1, steps=int(own_steps.sum()))
    n_links = rod_list[0].n_links
    threaded = _THREADED[0]
    lanes = chunk_width(n_casts, threaded, numba.get_num_threads() if threaded else 1)
    padded = -(-n_casts // lanes) * lanes
    # the kernel's slots hold the casts grouped by trajectory kind, Gaussians
    # first (stably), so that a chunk holds one kind and skips the other's
    # evaluation; pad lanes repeat the last cast, their outputs are dropped
    gaussian = np.array([type(tr) is GaussianCast for tr in traj_list])
    order = np.argsort(~gaussian, kind="stable")
    index = np.concatenate([order, np.full(padded - n_casts, order[-1], dtype=np.intp)])
    # the kernel writes slot c's outputs to row dest[c]: the cast's own row
    # (the caller's order, so the outputs are views), the pad lanes past the end
    dest = np.concatenate([order, np.arange(n_casts, padded)]).astype(np.int64)
    slot = np.empty(n_casts, dtype=np.intp)  # the kernel slot of each cast
    slot[order] = np.arange(n_casts)
    rod_arrays = _pack_rods(rod_list, index)
    traj_arrays = _pack_trajectories(traj_list, index, n_steps, float(dt_s))
    arm_args = (float(arm.upper_arm_length), float(arm.forearm_length))
    relative = arm.angle_reading == "relative"

    n_out = n_steps // stride + 1
    tip = np.empty((2, padded, n_out))
    wrist = np.empty((2, padded, n_out))
    failed = np.empty(padded, dtype=np.int64)
    rows = padded if full else 0
    out_th = np.empty((rows, n_steps + 1, n_links))
    out_om = np.empty((rows, n_steps + 1, n_links))
    out_q, out_qd, out_qdd = (np.empty((rows, n_steps + 1, 3)) for _ in range(3))
    out_arm = np.empty((rows, n_steps + 1, 4))
    batch_kernel(n_links, threaded, lanes)(
        n_steps,
        float(dt_s),
        stride,
        *rod_arrays,
        *traj_arrays,
        *arm_args,
        relative,
        tip,
        wrist,
        failed,
        dest,
        bool(full),
        out_th,
        out_om,
        out_q,
        out_qd,
        out_qdd,
        out_arm,
    )
    failed_step = failed[slot]  # a copy (fancy indexing), in the caller's order
    uneven = bool((own_steps != n_steps).any())
    tip_x, tip_y = tip[0, :n_casts], tip[1, :n_casts]
    wrist_x, wrist_y = wrist[0, :n_casts], wrist[1, :n_casts]
    if uneven:
        # a cast failing after its own end ran to its end; nothing is read past it
        failed_step[failed_step > own_steps] = -1
        past = np.arange(n_out)[None, :] * stride > own_steps[:, None]
        for a in (tip_x, tip_y, wrist_x, wrist_y):
            a[past] = np.nan
    duration = n_steps * float(dt_s)
    results = None
    if full:
        results = _full_results(
            rod_list,
            arm,
            traj_list,
            failed_step,
            float(dt_s),
            own_steps,
            (out_th, out_om, out_q, out_qd, out_qdd, out_arm),
        )
    return BatchResult(
        t=np.arange(0, n_steps + 1, stride, dtype=np.float64) * float(dt_s),
        tip_x=tip_x,
        tip_y=tip_y,
        wrist_x=wrist_x,
        wrist_y=wrist_y,
        failed_step=failed_step,
        results=results,
        dt_s=float(dt_s),
        duration_s=duration,
        stride=stride,
        n_steps=own_steps if uneven else None,
    )


def _is_number_like(value: Any) -> bool:
    """A single duration (anything but a sequence of them; check_steps judges it)."""
    return isinstance(value, str | bytes) or not isinstance(value, Sequence | np.ndarray)


def _check_durations(
    duration_s: float | Sequence[float], dt_s: float, n_casts: int
) -> NDArray[np.int64]:
    """Each cast's integration steps from a shared or per-cast ``duration_s`` [s]."""
    if _is_number_like(duration_s):
        return np.full(n_casts, check_steps(dt_s, duration_s), dtype=np.int64)  # type: ignore[arg-type]
    values = list(duration_s)  # type: ignore[arg-type]
    if len(values) != n_casts:
        raise ConfigError(
            f"duration_s must be one number or one per cast ({n_casts}), got {len(values)} values"
        )
    steps = np.empty(n_casts, dtype=np.int64)
    for i, v in enumerate(values):
        if isinstance(v, bool) or not isinstance(v, int | float | np.floating | np.integer):
            raise ConfigError(f"duration_s[{i}] must be a number > 0, got {v!r}")
        try:
            steps[i] = check_steps(dt_s, float(v))
        except ConfigError as exc:
            raise ConfigError(f"duration_s[{i}]: {exc}") from None
    return steps


def _full_results(
    rods: list[RodParams],
    arm: ArmParams,
    trajs: list[JointTrajectory],
    failed_step: NDArray[np.int64],
    dt_s: float,
    own_steps: NDArray[np.int64],
    out: tuple[_F64, ...],
) -> tuple[SimResult | None, ...]:
    """Each cast's SimResult from the kernel's full outputs (joint positions as simulate_cast),
    each to its own end (``own_steps``)."""
    out_th, out_om, out_q, out_qd, out_qdd, out_arm = out
    n = len(trajs)
    t_all = np.arange(int(own_steps.max()) + 1, dtype=np.float64) * dt_s
    theta = out_th[:n]
    length = np.stack([r.length for r in rods])[:, None, :]
    # RodTrajectory.joint_positions, over the whole batch at once
    x0 = out_arm[:n, :, 2:3]
    y0 = out_arm[:n, :, 3:4]
    jx = np.concatenate([x0, x0 + np.cumsum(length * np.cos(theta), axis=2)], axis=2)
    jy = np.concatenate([y0, y0 + np.cumsum(length * np.sin(theta), axis=2)], axis=2)
    results: list[SimResult | None] = []
    for c in range(n):
        if failed_step[c] >= 0:
            results.append(None)
            continue
        k = int(own_steps[c])
        rows = slice(0, k + 1)
        # copies: a result must not keep the whole batch's (padded) arrays alive
        results.append(
            SimResult(
                t=t_all[rows].copy(),
                theta=out_th[c, rows].copy(),
                omega=out_om[c, rows].copy(),
                joint_x=jx[c, rows].copy(),
                joint_y=jy[c, rows].copy(),
                elbow_x=out_arm[c, rows, 0].copy(),
                elbow_y=out_arm[c, rows, 1].copy(),
                q=out_q[c, rows].copy(),
                qd=out_qd[c, rows].copy(),
                qdd=out_qdd[c, rows].copy(),
                metadata=sim_metadata(rods[c], arm, trajs[c], dt_s, k * dt_s, k),
            )
        )
    return tuple(results)
