"""Equations of motion of the planar link-chain rod with a kinematically driven handle.

The numba kernels here (:func:`free_accelerations_kernel`, :func:`rk4_run_kernel`)
are what :mod:`flycast_analysis.sim` runs; :func:`free_accelerations`
is an independently written pure-numpy twin (full n x n matrices, no loops)
that the tests and the adaptive reference solver use.

Notes
-----
Geometry (y up, gravity along -y, angles from +x counter-clockwise). With
``e(t) = (cos t, sin t)`` and ``e_perp(t) = (-sin t, cos t)`` the centre of mass
of link k is

    G_k = J_0 + sum_j a_kj e(theta_j),
    a_kj = l_j  (j < k),   l^L_k  (j = k),   0  (j > k),

so ``dG_k/dtheta_j = a_kj e_perp(theta_j)`` and

    aG_k = a_J0 + sum_j a_kj (alpha_j e_perp(theta_j) - omega_j^2 e(theta_j)).

Lagrange's equations (equivalently d'Alembert: sum_k m_k aG_k . dG_k/dtheta_j
+ I_j alpha_j = generalised force on theta_j), with
``e_perp_j . e_perp_i = cos(theta_i - theta_j)`` and
``e_perp_j . e_i = sin(theta_i - theta_j)``, give for every link j

    sum_i M_ji alpha_i = Q_j,
    M_ji = I_j delta_ji + A_ji cos(theta_j - theta_i),      A_ji = sum_k m_k a_kj a_ki,
    Q_j  = - sum_i A_ji sin(theta_j - theta_i) omega_i^2
           - S_j e_perp(theta_j) . (a_J0 + g y_hat)         S_j = sum_k m_k a_kj
           + tau_j^spring + tau_j^damper,

where the spring and damper of joint J_i (links i, i+1) contribute
``-k_i (theta_{i+1} - theta_i) - c_i (omega_{i+1} - omega_i)`` to Q_{i+1} and
the opposite to Q_i. In closed form (1-based, i < j)
``A_ij = l_i (m_j l^L_j + l_j sum_{k>j} m_k)``,
``A_ii = m_i (l^L_i)^2 + l_i^2 sum_{k>i} m_k`` and
``S_j = m_j l^L_j + l_j sum_{k>j} m_k``.

This is the paper's reduced system ``M* phi'' = Q*`` (eqs. 3-9): eliminating the
link centres r and the multipliers lambda of the Lagrange-multiplier form
yields exactly the angle-space mass matrix ``M*`` and force ``Q*`` above.

The handle (link 1) is driven kinematically: J_0's acceleration a_J0 and
theta_1, omega_1, alpha_1 are prescribed, so only rows j = 2..n are solved,

    M_ff alpha_f = Q_f - M_f1 alpha_1,

an (n-1) x (n-1) symmetric positive definite system (a Cholesky solve). The
position and velocity of J_0 do not enter the dynamics; only its acceleration.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from ._params import RodParams

__all__ = [
    "chain_coefficients",
    "free_accelerations",
    "free_accelerations_kernel",
    "full_system",
    "rk4_run_kernel",
]


def chain_coefficients(rod: RodParams) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The constant inertia couplings ``A`` (n, n) [kg·m²] and first moments ``S`` (n,) [kg·m].

    Built from the definition ``A_ij = sum_k m_k a_ki a_kj``, ``S_j = sum_k m_k a_kj``
    (see the module Notes), not from the closed form, so the tests can check one
    against the other.
    """
    n = rod.n_links
    a = np.zeros((n, n))  # a[k, j]: lever of link j's angle on G_k
    for k in range(n):
        a[k, :k] = rod.length[:k]
        a[k, k] = rod.com_from_base[k]
    A = np.einsum("k,ki,kj->ij", rod.mass, a, a)
    A = 0.5 * (A + A.T)  # exactly symmetric (einsum's summation order differs per entry)
    S = rod.mass @ a
    return A, S


def full_system(
    rod: RodParams,
    theta: NDArray[np.float64],
    omega: NDArray[np.float64],
    ax: float,
    ay: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Mass matrix ``M`` (n, n) [kg·m²] and force ``Q`` (n,) [N·m] of all n link angles.

    Parameters
    ----------
    theta, omega : ndarray, shape (n,)
        Absolute link angles [rad] and rates [rad/s].
    ax, ay : float
        Acceleration of J_0 [m/s²].
    """
    A, S = chain_coefficients(rod)
    d = theta[:, None] - theta[None, :]  # d[j, i] = theta_j - theta_i
    M = np.diag(rod.inertia) + A * np.cos(d)
    Q = -(A * np.sin(d)) @ (omega**2)
    Q -= S * (-np.sin(theta) * ax + np.cos(theta) * (ay + rod.gravity))
    rel = np.diff(theta)
    rel_rate = np.diff(omega)
    tau = rod.stiffness * rel + rod.damping * rel_rate  # joint torques, J_1 .. J_{n-1}
    Q[1:] -= tau
    Q[:-1] += tau
    return M, Q


def free_accelerations(
    rod: RodParams,
    theta: NDArray[np.float64],
    omega: NDArray[np.float64],
    ax: float,
    ay: float,
    alpha1: float,
) -> NDArray[np.float64]:
    """Pure-numpy accelerations of links 2..n (shape (n-1,)) [rad/s²], the handle's prescribed.

    Parameters
    ----------
    theta, omega : ndarray, shape (n,)
        Absolute link angles [rad] and rates [rad/s]; entry 0 is the handle.
    ax, ay : float
        Acceleration of J_0 [m/s²].
    alpha1 : float
        Handle angular acceleration [rad/s²].
    """
    M, Q = full_system(rod, np.asarray(theta, float), np.asarray(omega, float), ax, ay)
    return np.asarray(np.linalg.solve(M[1:, 1:], Q[1:] - M[1:, 0] * alpha1), dtype=np.float64)


# inline="always" and error_model="numpy" (no zero-division checks) make the RK4 loop ~25 %
# faster; a non-positive pivot gives NaN, which the caller detects as a non-finite state.
@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def free_accelerations_kernel(theta, omega, ax, ay, alpha1, A, S, inertia, k, c, g, M, rhs, sn, cs):
    """Accelerations of links 2..n into ``rhs`` (length n-1) [rad/s²]; allocation-free.

    ``M`` (n-1, n-1), ``sn`` and ``cs`` (n,) are work arrays. Arguments as in
    :func:`free_accelerations`, with ``A``, ``S`` from :func:`chain_coefficients`.
    """
    n = theta.shape[0]
    m = n - 1
    for i in range(n):
        sn[i] = np.sin(theta[i])
        cs[i] = np.cos(theta[i])
    agy = ay + g
    for j in range(1, n):
        r = j - 1
        q = 0.0
        for i in range(n):
            if i != j:
                # sin(theta_j - theta_i) omega_i^2 velocity (centripetal) coupling
                q -= A[j, i] * (sn[j] * cs[i] - cs[j] * sn[i]) * omega[i] * omega[i]
        q -= S[j] * (-sn[j] * ax + cs[j] * agy)
        # joint J_j (0-based j-1) between links j-1 and j
        q -= k[j - 1] * (theta[j] - theta[j - 1]) + c[j - 1] * (omega[j] - omega[j - 1])
        if j < m:
            q += k[j] * (theta[j + 1] - theta[j]) + c[j] * (omega[j + 1] - omega[j])
        q -= A[j, 0] * (cs[j] * cs[0] + sn[j] * sn[0]) * alpha1
        rhs[r] = q
        for i in range(1, j + 1):
            M[r, i - 1] = A[j, i] * (cs[j] * cs[i] + sn[j] * sn[i])
        M[r, r] += inertia[j]
    # in-place Cholesky of the lower triangle, then forward/back substitution
    for p in range(m):
        s = M[p, p]
        for q2 in range(p):
            s -= M[p, q2] * M[p, q2]
        d = np.sqrt(s)
        M[p, p] = d
        for r2 in range(p + 1, m):
            s2 = M[r2, p]
            for q2 in range(p):
                s2 -= M[r2, q2] * M[p, q2]
            M[r2, p] = s2 / d
    for p in range(m):
        s = rhs[p]
        for q2 in range(p):
            s -= M[p, q2] * rhs[q2]
        rhs[p] = s / M[p, p]
    for p in range(m - 1, -1, -1):
        s = rhs[p]
        for q2 in range(p + 1, m):
            s -= M[q2, p] * rhs[q2]
        rhs[p] = s / M[p, p]


@numba.njit(cache=True, nogil=True, error_model="numpy")
def rk4_run_kernel(
    theta_f0,
    omega_f0,
    bax,
    bay,
    bth,
    bom,
    bal,
    base0,
    n_steps,
    dt,
    A,
    S,
    inertia,
    k,
    c,
    g,
    out_theta,
    out_omega,
    out0,
):
    """Classical RK4 for ``n_steps`` steps; returns -1, or the first step with a non-finite state.

    ``b*`` are the base samples on the half-step grid, this case's 2N+1 starting
    at index ``base0``; rows ``out0 ... out0 + N`` of ``out_theta``/``out_omega``
    (., n) receive the full state (column 0 = handle). Offsets rather than
    slices keep every array C-contiguous inside the batch's parallel loop.
    Work arrays are allocated once per call, none inside the step loop.
    """
    n = A.shape[0]
    m = n - 1
    M = np.empty((m, m))
    acc = np.empty(m)
    sn = np.empty(n)
    cs = np.empty(n)
    th = np.empty(n)
    om = np.empty(n)
    y = np.empty(m)
    w = np.empty(m)
    ky = np.empty(m)  # RK4 weighted sums of the stage slopes
    kw = np.empty(m)
    for i in range(m):
        y[i] = theta_f0[i]
        w[i] = omega_f0[i]
    out_theta[out0, 0] = bth[base0]
    out_omega[out0, 0] = bom[base0]
    for i in range(m):
        out_theta[out0, i + 1] = y[i]
        out_omega[out0, i + 1] = w[i]
    h2 = 0.5 * dt
    for step in range(n_steps):
        b = base0 + 2 * step
        # stage 1 (t)
        th[0] = bth[b]
        om[0] = bom[b]
        for i in range(m):
            th[i + 1] = y[i]
            om[i + 1] = w[i]
        free_accelerations_kernel(
            th, om, bax[b], bay[b], bal[b], A, S, inertia, k, c, g, M, acc, sn, cs
        )
        for i in range(m):
            ky[i] = w[i]
            kw[i] = acc[i]
            th[i + 1] = y[i] + h2 * w[i]
            om[i + 1] = w[i] + h2 * acc[i]
        # stage 2 (t + dt/2)
        th[0] = bth[b + 1]
        om[0] = bom[b + 1]
        free_accelerations_kernel(
            th, om, bax[b + 1], bay[b + 1], bal[b + 1], A, S, inertia, k, c, g, M, acc, sn, cs
        )
        for i in range(m):
            v = om[i + 1]
            ky[i] += 2.0 * v
            kw[i] += 2.0 * acc[i]
            th[i + 1] = y[i] + h2 * v
            om[i + 1] = w[i] + h2 * acc[i]
        # stage 3 (t + dt/2)
        free_accelerations_kernel(
            th, om, bax[b + 1], bay[b + 1], bal[b + 1], A, S, inertia, k, c, g, M, acc, sn, cs
        )
        for i in range(m):
            v = om[i + 1]
            ky[i] += 2.0 * v
            kw[i] += 2.0 * acc[i]
            th[i + 1] = y[i] + dt * v
            om[i + 1] = w[i] + dt * acc[i]
        # stage 4 (t + dt)
        th[0] = bth[b + 2]
        om[0] = bom[b + 2]
        free_accelerations_kernel(
            th, om, bax[b + 2], bay[b + 2], bal[b + 2], A, S, inertia, k, c, g, M, acc, sn, cs
        )
        ok = True
        for i in range(m):
            y[i] += dt / 6.0 * (ky[i] + om[i + 1])
            w[i] += dt / 6.0 * (kw[i] + acc[i])
            if not (np.isfinite(y[i]) and np.isfinite(w[i])):
                ok = False
        r = out0 + step + 1
        out_theta[r, 0] = bth[b + 2]
        out_omega[r, 0] = bom[b + 2]
        for i in range(m):
            out_theta[r, i + 1] = y[i]
            out_omega[r, i + 1] = w[i]
        if not ok:
            return step + 1
    return -1


@numba.njit(cache=True, parallel=True, error_model="numpy")
def rk4_batch_kernel(
    theta_f0,
    omega_f0,
    bax,
    bay,
    bth,
    bom,
    bal,
    base_off,
    out_off,
    dt,
    A,
    S,
    inertia,
    k,
    c,
    g,
    out_theta,
    out_omega,
    status,
):
    """:func:`rk4_run_kernel` over many cases (numba prange).

    Case b uses base samples ``base_off[b]:base_off[b+1]`` of the concatenated
    base arrays and writes rows ``out_off[b]:out_off[b+1]`` of the outputs;
    ``status[b]`` receives its return value.
    """
    n_cases = base_off.shape[0] - 1
    for b in numba.prange(n_cases):
        n_steps = (base_off[b + 1] - base_off[b] - 1) // 2
        status[b] = rk4_run_kernel(
            theta_f0[b],
            omega_f0[b],
            bax,
            bay,
            bth,
            bom,
            bal,
            base_off[b],
            n_steps,
            dt[b],
            A,
            S,
            inertia,
            k,
            c,
            g,
            out_theta,
            out_omega,
            out_off[b],
        )
