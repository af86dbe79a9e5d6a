"""Time integration of the rod: fixed-step RK4 (numba) and an adaptive reference solver.

Notes
-----
The handle motion is sampled on a uniform grid of spacing dt/2
(:class:`BaseMotion`), so the classical RK4 stages at t, t + dt/2 and t + dt
read samples instead of interpolating. Only the acceleration of J_0 and the
handle's angle, rate and acceleration enter the dynamics (see
:mod:`flycast_analysis.sim`); J_0's position and velocity are used
for the joint positions and the energy.

When the arm stops the caller's BaseMotion simply holds its final values
(zero rates and accelerations); the rod then rings down freely about the held
handle.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import SimulationError
from ._dynamics import chain_coefficients, free_accelerations, rk4_batch_kernel, rk4_run_kernel
from ._params import RodParams

__all__ = [
    "BaseMotion",
    "RodTrajectory",
    "mechanical_energy",
    "simulate_rod",
    "simulate_rod_batch",
    "simulate_rod_reference",
]

_BASE_FIELDS = ("x", "y", "vx", "vy", "ax", "ay", "theta", "omega", "alpha")


@dataclass(frozen=True)
class BaseMotion:
    """Prescribed handle motion on a uniform grid of spacing dt/2.

    Every array has 2N+1 samples at t = k dt/2, k = 0 ... 2N (so RK4 half steps
    need no interpolation).

    Attributes
    ----------
    dt_s : float
        Integration step [s].
    x, y : ndarray
        J_0 position [m].
    vx, vy : ndarray
        J_0 velocity [m/s].
    ax, ay : ndarray
        J_0 acceleration [m/s²].
    theta, omega, alpha : ndarray
        Handle angle [rad], rate [rad/s] and acceleration [rad/s²].

    Raises
    ------
    SimulationError
        ``dt_s`` is not > 0, an array is not 1-D, the arrays differ in length,
        the length is not odd and >= 3, or a value is not finite.
    """

    dt_s: float
    x: NDArray[np.float64]
    y: NDArray[np.float64]
    vx: NDArray[np.float64]
    vy: NDArray[np.float64]
    ax: NDArray[np.float64]
    ay: NDArray[np.float64]
    theta: NDArray[np.float64]
    omega: NDArray[np.float64]
    alpha: NDArray[np.float64]

    def __post_init__(self) -> None:
        dt = self.dt_s
        if (
            isinstance(dt, bool)
            or not isinstance(dt, int | float)
            or not (np.isfinite(dt) and dt > 0)
        ):
            raise SimulationError(f"BaseMotion.dt_s must be a finite number > 0, got {dt!r}")
        object.__setattr__(self, "dt_s", float(dt))
        size = None
        for name in _BASE_FIELDS:
            a = np.ascontiguousarray(getattr(self, name), dtype=np.float64)
            if a.ndim != 1:
                raise SimulationError(f"BaseMotion.{name} must be 1-D, got shape {a.shape}")
            if size is None:
                size = a.size
                if size < 3 or size % 2 == 0:
                    raise SimulationError(
                        f"BaseMotion.{name} must have 2N+1 >= 3 samples (grid dt/2), got {size}"
                    )
            elif a.size != size:
                raise SimulationError(
                    f"BaseMotion.{name} has {a.size} samples but BaseMotion.x has {size}"
                )
            bad = np.flatnonzero(~np.isfinite(a))
            if bad.size:
                raise SimulationError(
                    f"BaseMotion.{name}[{bad[0]}] is not finite: {float(a[bad[0]])!r}"
                )
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    @property
    def n_steps(self) -> int:
        """Number of integration steps N."""
        return (self.theta.size - 1) // 2

    @property
    def t(self) -> NDArray[np.float64]:
        """Times of the integration steps, shape (N+1,) [s]."""
        return np.arange(self.n_steps + 1, dtype=np.float64) * self.dt_s

    @classmethod
    def held(
        cls, n_steps: int, dt_s: float, x: float = 0.0, y: float = 0.0, theta: float = 0.0
    ) -> BaseMotion:
        """The handle held still at J_0 = (x, y) [m] and angle ``theta`` [rad] for ``n_steps``."""
        size = 2 * int(n_steps) + 1
        zero = np.zeros(size)
        return cls(dt_s, zero + x, zero + y, zero, zero, zero, zero, zero + theta, zero, zero)

    @classmethod
    def sample(
        cls, fn: Callable[[NDArray[np.float64]], Sequence[Any]], n_steps: int, dt_s: float
    ) -> BaseMotion:
        """Sample a closed-form motion ``fn(t) -> (x, y, vx, vy, ax, ay, theta, omega, alpha)``.

        ``t`` [s] is the array of the 2N+1 half-step times; each returned item is
        an array of that shape (or a scalar, broadcast).
        """
        t = np.arange(2 * int(n_steps) + 1, dtype=np.float64) * (0.5 * dt_s)
        values = fn(t)
        if len(values) != len(_BASE_FIELDS):
            raise SimulationError(
                f"BaseMotion.sample: fn must return {len(_BASE_FIELDS)} arrays "
                f"({', '.join(_BASE_FIELDS)}), got {len(values)}"
            )
        arrays = [np.broadcast_to(np.asarray(v, dtype=np.float64), t.shape) for v in values]
        return cls(dt_s, *arrays)


@dataclass(frozen=True)
class RodTrajectory:
    """A simulated rod motion.

    Attributes
    ----------
    t : ndarray, shape (N+1,)
        Time [s].
    theta : ndarray, shape (N+1, n)
        Absolute link angles [rad]; column 0 is the (prescribed) handle.
    omega : ndarray, shape (N+1, n)
        Link angular rates [rad/s].
    """

    t: NDArray[np.float64]
    theta: NDArray[np.float64]
    omega: NDArray[np.float64]

    def joint_positions(
        self, rod: RodParams, base: BaseMotion
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """x and y of J_0 ... J_n (J_n = tip), each (N+1, n+1) [m].

        ``base`` is the motion the trajectory was simulated with (its J_0 samples
        at the integration steps are used).
        """
        x0, y0 = _base_at_steps(base, self.t.size, "x"), _base_at_steps(base, self.t.size, "y")
        dx = np.cumsum(rod.length * np.cos(self.theta), axis=1)
        dy = np.cumsum(rod.length * np.sin(self.theta), axis=1)
        x = np.concatenate([x0[:, None], x0[:, None] + dx], axis=1)
        y = np.concatenate([y0[:, None], y0[:, None] + dy], axis=1)
        return x, y

    def to_dict(self) -> dict[str, Any]:
        """Plain lists, for JSON."""
        return {f.name: getattr(self, f.name).tolist() for f in fields(self)}


def _base_at_steps(base: BaseMotion, n_samples: int, name: str) -> NDArray[np.float64]:
    if base.n_steps + 1 != n_samples:
        raise SimulationError(
            f"the trajectory has {n_samples} samples but the base motion has "
            f"{base.n_steps + 1} integration steps"
        )
    return getattr(base, name)[::2]


def check_initial(
    rod: RodParams, theta0: Any, omega0: Any, th_base: float, om_base: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Initial link angles [rad] and rates [rad/s] as float64 arrays, checked against the base.

    Raises
    ------
    SimulationError
        A shape other than ``(n_links,)``, a non-finite value, or a first link
        that does not start at the base's angle ``th_base`` / rate ``om_base``.
    """
    n = rod.n_links
    out = []
    for name, v, ref in (("theta0", theta0, th_base), ("omega0", omega0, om_base)):
        a = np.asarray(v, dtype=np.float64)
        if a.shape != (n,):
            raise SimulationError(f"{name} must have shape ({n},) (one per link), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise SimulationError(f"{name} must be finite, got {a.tolist()!r}")
        if abs(a[0] - ref) > 1e-9 * max(1.0, abs(ref)):
            raise SimulationError(
                f"{name}[0] = {float(a[0])!r} must equal the handle's prescribed value "
                f"{float(ref)!r} at t = 0"
            )
        out.append(a)
    return out[0], out[1]


def _rod_arrays(rod: RodParams) -> tuple[Any, ...]:
    A, S = chain_coefficients(rod)
    return (
        A,
        S,
        np.ascontiguousarray(rod.inertia, float),
        np.ascontiguousarray(rod.stiffness, float),
        np.ascontiguousarray(rod.damping, float),
        float(rod.gravity),
    )


def simulate_rod(
    rod: RodParams, base: BaseMotion, theta0: NDArray[np.float64], omega0: NDArray[np.float64]
) -> RodTrajectory:
    """Integrate the rod with fixed-step classical RK4 at ``base.dt_s``.

    Parameters
    ----------
    rod : RodParams
        The chain.
    base : BaseMotion
        Prescribed handle motion (N steps).
    theta0, omega0 : array_like, shape (n,)
        Initial absolute link angles [rad] and rates [rad/s]; entry 0 must equal
        ``base.theta[0]`` / ``base.omega[0]``.

    Returns
    -------
    RodTrajectory
        N+1 samples at t = k dt.

    Raises
    ------
    SimulationError
        Bad initial state, or the state becomes non-finite (the message gives
        the time).

    Notes
    -----
    The kernel is numba-compiled with ``cache=True``: the first call on a
    machine compiles (a few seconds) and stores the machine code next to the
    module; later processes load it.
    """
    th0, om0 = check_initial(rod, theta0, omega0, base.theta[0], base.omega[0])
    n = rod.n_links
    out_th = np.empty((base.n_steps + 1, n))
    out_om = np.empty((base.n_steps + 1, n))
    status = rk4_run_kernel(  # type: ignore[call-arg]
        th0[1:].copy(),
        om0[1:].copy(),
        base.ax,
        base.ay,
        base.theta,
        base.omega,
        base.alpha,
        0,
        base.n_steps,
        base.dt_s,
        *_rod_arrays(rod),
        out_th,
        out_om,
        0,
    )
    if status >= 0:
        raise SimulationError(
            f"rod simulation state became non-finite at t = {status * base.dt_s:.6g} s "
            f"(step {status}, dt_s = {base.dt_s!r}); the step may be too large for the rod"
        )
    return RodTrajectory(base.t, out_th, out_om)


def simulate_rod_batch(
    rod: RodParams,
    bases: Sequence[BaseMotion],
    theta0: NDArray[np.float64],
    omega0: NDArray[np.float64],
) -> list[RodTrajectory]:
    """Simulate many handle motions in one compiled call (cases run in parallel threads).

    Parameters
    ----------
    rod : RodParams
        The chain (shared by all cases).
    bases : sequence of BaseMotion
        One per case; lengths and steps may differ.
    theta0, omega0 : array_like, shape (n,) or (len(bases), n)
        Initial state [rad], [rad/s], shared or per case.

    Returns
    -------
    list of RodTrajectory
        In the order of ``bases``; each equals :func:`simulate_rod` on that case.
    """
    bases = list(bases)
    nb = len(bases)
    if nb == 0:
        return []
    n = rod.n_links
    th_all = np.asarray(theta0, dtype=np.float64)
    om_all = np.asarray(omega0, dtype=np.float64)
    th_all = np.broadcast_to(th_all, (nb, n)) if th_all.ndim == 1 else th_all
    om_all = np.broadcast_to(om_all, (nb, n)) if om_all.ndim == 1 else om_all
    for name, a in (("theta0", th_all), ("omega0", om_all)):
        if a.shape != (nb, n):
            raise SimulationError(f"{name} must have shape ({n},) or ({nb}, {n}), got {a.shape}")
    for b, base in enumerate(bases):
        if not isinstance(base, BaseMotion):
            raise SimulationError(f"bases[{b}] must be a BaseMotion, got {type(base).__name__}")
        check_initial(rod, th_all[b], om_all[b], base.theta[0], base.omega[0])
    sizes = np.array([b.theta.size for b in bases])
    base_off = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    out_off = np.concatenate([[0], np.cumsum((sizes - 1) // 2 + 1)]).astype(np.int64)
    cat = {
        f: np.concatenate([getattr(b, f) for b in bases])
        for f in ("ax", "ay", "theta", "omega", "alpha")
    }
    dts = np.array([b.dt_s for b in bases])
    out_th = np.empty((out_off[-1], n))
    out_om = np.empty((out_off[-1], n))
    status = np.empty(nb, dtype=np.int64)
    rk4_batch_kernel(  # type: ignore[call-arg]
        np.ascontiguousarray(th_all[:, 1:]),
        np.ascontiguousarray(om_all[:, 1:]),
        cat["ax"],
        cat["ay"],
        cat["theta"],
        cat["omega"],
        cat["alpha"],
        base_off,
        out_off,
        dts,
        *_rod_arrays(rod),
        out_th,
        out_om,
        status,
    )
    bad = np.flatnonzero(status >= 0)
    if bad.size:
        b = bad[0]
        raise SimulationError(
            f"rod simulation of bases[{b}] became non-finite at t = "
            f"{status[b] * dts[b]:.6g} s (step {status[b]})"
        )
    return [
        RodTrajectory(
            base.t, out_th[out_off[b] : out_off[b + 1]], out_om[out_off[b] : out_off[b + 1]]
        )
        for b, base in enumerate(bases)
    ]


def simulate_rod_reference(
    rod: RodParams,
    base_fn: Callable[[float], Sequence[float]],
    t_end_s: float,
    theta0: NDArray[np.float64],
    omega0: NDArray[np.float64],
    rtol: float = 1e-9,
    atol: float = 1e-12,
    t_eval: NDArray[np.float64] | None = None,
) -> RodTrajectory:
    """High-accuracy adaptive solution (scipy ``solve_ivp``, DOP853) for checking RK4.

    Parameters
    ----------
    rod : RodParams
        The chain.
    base_fn : callable
        ``base_fn(t) -> (ax, ay, theta, omega, alpha)`` at a scalar time t [s]:
        J_0 acceleration [m/s²] and handle angle [rad], rate [rad/s],
        acceleration [rad/s²], in closed form.
    t_end_s : float
        End time [s] (start is 0).
    theta0, omega0 : array_like, shape (n,)
        Initial state; entry 0 must match ``base_fn(0)``.
    rtol, atol : float
        Solver tolerances (relative, absolute [rad], [rad/s]).
    t_eval : ndarray, optional
        Output times [s]; default: the solver's own steps.

    Notes
    -----
    The right-hand side is the pure-numpy twin
    :func:`~flycast_analysis.sim.free_accelerations`, so this also
    checks the numba kernel.
    """
    from scipy.integrate import solve_ivp

    b0 = base_fn(0.0)
    th0, om0 = check_initial(rod, theta0, omega0, float(b0[2]), float(b0[3]))
    m = rod.n_links - 1

    def rhs(t: float, z: NDArray[np.float64]) -> NDArray[np.float64]:
        ax, ay, th1, om1, al1 = base_fn(t)
        th = np.concatenate([[th1], z[:m]])
        om = np.concatenate([[om1], z[m:]])
        return np.concatenate([z[m:], free_accelerations(rod, th, om, ax, ay, al1)])

    sol = solve_ivp(
        rhs,
        (0.0, float(t_end_s)),
        np.concatenate([th0[1:], om0[1:]]),
        method="DOP853",
        rtol=rtol,
        atol=atol,
        t_eval=t_eval,
    )
    if not sol.success:
        raise SimulationError(f"reference solver failed: {sol.message}")
    base_vals = np.array([base_fn(t)[2:4] for t in sol.t])
    theta = np.column_stack([base_vals[:, 0], sol.y[:m].T])
    omega = np.column_stack([base_vals[:, 1], sol.y[m:].T])
    return RodTrajectory(sol.t, theta, omega)


def mechanical_energy(rod: RodParams, traj: RodTrajectory, base: BaseMotion) -> NDArray[np.float64]:
    """Kinetic + gravitational + spring energy per sample, shape (N+1,) [J].

    Gravitational energy is measured from y = 0.
    """
    n_s = traj.t.size
    vx0, vy0 = _base_at_steps(base, n_s, "vx"), _base_at_steps(base, n_s, "vy")
    y0 = _base_at_steps(base, n_s, "y")
    th, om = traj.theta, traj.omega
    lever = np.zeros((rod.n_links, rod.n_links))
    for k in range(rod.n_links):
        lever[k, :k] = rod.length[:k]
        lever[k, k] = rod.com_from_base[k]
    # G_k velocity = v_J0 + sum_j a_kj omega_j e_perp(theta_j)
    ux = -np.sin(th) * om
    uy = np.cos(th) * om
    vgx = vx0[:, None] + ux @ lever.T
    vgy = vy0[:, None] + uy @ lever.T
    ygk = y0[:, None] + np.sin(th) @ lever.T
    kinetic = 0.5 * (vgx**2 + vgy**2) @ rod.mass + 0.5 * (om**2) @ rod.inertia
    gravity = rod.gravity * ygk @ rod.mass
    spring = 0.5 * (np.diff(th, axis=1) ** 2) @ rod.stiffness
    return kinetic + gravity + spring
