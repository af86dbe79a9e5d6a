"""Static equilibrium and linear vibration modes of the rod with a clamped handle.

Notes
-----
With the handle held still at angle theta_1 the free angles theta_f =
(theta_2 ... theta_n) obey (see :mod:`flycast_analysis.sim`)

    M_ff(theta) alpha_f = Q_f(theta, omega),
    Q_j = -sum_i A_ji sin(theta_j - theta_i) omega_i^2 - S_j g cos(theta_j)
          - (K theta)_j - (C omega)_j,

with K, C the tridiagonal joint stiffness and damping matrices of the full
chain (``K = D^T diag(k) D``, D the first difference). The static equilibrium
solves ``Q_f(theta, 0) = 0`` (Newton, with gravity ramped in from 0 so the
iteration follows the branch that starts at the straight rod). Linearising
about it (the velocity terms are quadratic and drop out, and ``alpha = 0``
there so ``dM/dtheta`` does not enter):

    M_ff delta'' + C_ff delta' + (K_ff - diag(S_j g sin theta_j)) delta = 0.

The gravity term is the geometric stiffness: it stiffens a hanging rod and
softens one held upright. The modes are the eigenvalues s of the first-order
system ``z' = [[0, 1], [-M^-1 K_eff, -M^-1 C]] z``: for each complex pair
``omega_n = |s|``, ``zeta = -Re(s) / |s|``, ``f_n = omega_n / (2 pi)``
(the python-control ``damp`` convention).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import SimulationError
from ._dynamics import chain_coefficients
from ._params import RodParams

__all__ = ["Mode", "linear_modes", "modal_system", "static_equilibrium"]


def _joint_matrix(values: NDArray[np.float64]) -> NDArray[np.float64]:
    """``D^T diag(values) D`` for the n-1 joints of an n-link chain (n, n)."""
    n = values.size + 1
    D = np.diff(np.eye(n), axis=0)  # (n-1, n): row i is theta_{i+1} - theta_i
    return D.T @ (values[:, None] * D)


def static_equilibrium(rod: RodParams, handle_angle_rad: float) -> NDArray[np.float64]:
    """Link angles of the rod at rest under gravity, handle clamped at ``handle_angle_rad``.

    Parameters
    ----------
    rod : RodParams
        The chain.
    handle_angle_rad : float
        Handle (link 1) angle from +x [rad].

    Returns
    -------
    ndarray, shape (n,)
        Absolute link angles [rad]; entry 0 is ``handle_angle_rad``.

    Raises
    ------
    SimulationError
        The angle is not finite or Newton's method does not converge (e.g. a rod
        too soft to stand upright).
    """
    a0 = float(handle_angle_rad)
    if not np.isfinite(a0):
        raise SimulationError(f"handle_angle_rad must be finite, got {handle_angle_rad!r}")
    _, S = chain_coefficients(rod)
    K = _joint_matrix(rod.stiffness)
    minus_K = -K  # built once, not per iteration
    theta = np.full(rod.n_links, a0)
    for g in np.linspace(0.0, rod.gravity, 9)[1:]:  # continuation in gravity
        for _ in range(50):
            # Q_f(theta, 0) at gravity g: -(K theta)_j - S_j g cos(theta_j)
            res = (minus_K @ theta - S * g * np.cos(theta))[1:]
            jac = -K[1:, 1:] + np.diag(S[1:] * g * np.sin(theta[1:]))
            step = np.linalg.solve(jac, -res)
            theta[1:] += step
            if np.max(np.abs(step)) < 1e-14:
                break
        else:
            raise SimulationError(
                f"static equilibrium did not converge at handle_angle_rad = {a0!r} "
                f"(gravity {g:.3g} m/s², last step {np.max(np.abs(step)):.3g} rad)"
            )
    return theta


@dataclass(frozen=True)
class Mode:
    """One linear vibration mode of the clamped rod.

    Attributes
    ----------
    f_n_hz : float
        Undamped natural frequency omega_n / (2 pi) [Hz].
    zeta : float
        Damping ratio [-].
    omega_n_rad_s : float
        Natural frequency |s| [rad/s].
    shape : tuple of float
        Mode shape in the n link angles (entry 0, the clamped handle, is 0),
        scaled so the largest entry is +1 [-]. With non-proportional damping
        the eigenvector is slightly complex; this is its real part after
        rotating the largest entry onto the real axis.
    """

    f_n_hz: float
    zeta: float
    omega_n_rad_s: float
    shape: tuple[float, ...]

    def to_dict(self) -> dict[str, Any]:
        """Plain types, for JSON."""
        d = asdict(self)
        d["shape"] = list(self.shape)
        return d


def modal_system(
    rod: RodParams, handle_angle_rad: float = 0.0
) -> tuple[
    NDArray[np.float64], NDArray[np.complex128], NDArray[np.complex128], NDArray[np.float64]
]:
    """The first-order linearised system behind :func:`linear_modes`.

    Returns
    -------
    s : ndarray, complex, shape (2(n-1),)
        Eigenvalues [1/s], the upper-half-plane ones sorted by |s| first,
        followed by their conjugates in the same order.
    right, left : ndarray, complex, shape (2(n-1), 2(n-1))
        Right eigenvectors (columns) and left eigenvectors (rows of ``left``),
        normalised so ``left @ right = I``; the state is
        ``z = (theta_f - theta_f*, omega_f)``.
    theta_eq : ndarray, shape (n,)
        The static equilibrium [rad].
    """
    theta = static_equilibrium(rod, handle_angle_rad)
    A, S = chain_coefficients(rod)
    d = theta[:, None] - theta[None, :]
    M = (np.diag(rod.inertia) + A * np.cos(d))[1:, 1:]
    K = _joint_matrix(rod.stiffness)[1:, 1:] - np.diag(S[1:] * rod.gravity * np.sin(theta[1:]))
    C = _joint_matrix(rod.damping)[1:, 1:]
    m = rod.n_links - 1
    Minv = np.linalg.inv(M)
    F = np.block([[np.zeros((m, m)), np.eye(m)], [-Minv @ K, -Minv @ C]])
    s, right = np.linalg.eig(F)
    # order: upper half plane (and real) by |s|, then the conjugates
    upper = np.flatnonzero(s.imag >= 0)
    upper = upper[np.argsort(np.abs(s[upper]))]
    lower = np.flatnonzero(s.imag < 0)
    lower = lower[np.argsort(np.abs(s[lower]))]
    order = np.concatenate([upper, lower])
    s, right = s[order], right[:, order]
    left = np.linalg.inv(right)
    return s, right, left, theta


def linear_modes(rod: RodParams, handle_angle_rad: float = 0.0) -> list[Mode]:
    """Natural frequencies, damping ratios and shapes of the clamped rod, sorted by frequency.

    Parameters
    ----------
    rod : RodParams
        The chain.
    handle_angle_rad : float
        Clamped handle angle from +x [rad]; 0 is horizontal, pi/2 upright.

    Returns
    -------
    list of Mode
        One per complex eigenvalue pair (n-1 for an underdamped rod). An
        overdamped (real) eigenvalue s appears as its own Mode with
        ``omega_n = |s|`` and ``zeta = 1`` (a heuristic label: such a root has
        no frequency).

    Raises
    ------
    SimulationError
        The equilibrium is unstable (an eigenvalue with Re(s) > 0), e.g. a rod
        too soft for gravity when held upright.
    """
    s, right, _, _ = modal_system(rod, handle_angle_rad)
    m = rod.n_links - 1
    if np.any(s.real > 1e-9 * np.abs(s).max()):
        raise SimulationError(
            f"the rod held at handle_angle_rad = {handle_angle_rad!r} is statically unstable "
            f"(eigenvalue {s[np.argmax(s.real)]!r} 1/s)"
        )
    modes = []
    for idx in np.flatnonzero(s.imag >= 0):
        mag = float(abs(s[idx]))
        vec = right[:m, idx]
        vec = vec * np.exp(-1j * np.angle(vec[np.argmax(np.abs(vec))]))
        shape = vec.real / np.max(np.abs(vec.real))
        zeta = 1.0 if s[idx].imag == 0 else float(-s[idx].real / mag)
        modes.append(Mode(mag / (2 * np.pi), zeta, mag, (0.0, *map(float, shape))))
    return sorted(modes, key=lambda md: md.omega_n_rad_s)
