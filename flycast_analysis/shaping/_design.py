"""Trajectory shaping of the wrist acceleration (paper section 4).

After the rod straight position (RSP) at t_s the rod tip is modelled as a
second-order system driven by the wrist angular acceleration u = theta''_w
(eqs. 10-11, time origin at t_s)::

    y(t) ~ L2 delta(t),   delta'' + 2 zeta omega_n delta' + omega_n^2 delta = gamma_in u(t).

A smooth correction u_corr on [0, T], a sum of Bernstein polynomials that
vanish at both ends (eq. 18), is chosen with the least cost
J = lambda0 |u|^2 + lambda1 |D1 u|^2 + lambda2 |D2 u|^2 (eq. 21) such that
x(T) = [delta(T), delta'(T)] = 0 when it is added to the nominal input
(eqs. 13-15, 23-25); it is then added with a gain beta (eq. 26) and the wrist
angle is rebuilt from the corrected acceleration (:func:`apply_correction`).
The iteration of section 4.6 and the simulations live elsewhere
(``studies``); this module is math only.

Units: delta [rad] (y [m] = L2 [m] delta), u [rad/s^2], so gamma_in [1].

Terminal rows (``ShapingDesign.terminal``): "paper" keeps the
paper's two rows; "velocity" adds zero wrist velocity at t_s + T, written for
the *applied* correction beta u_corr (rhs / beta), so the wrist stops whatever
beta is while the x rows keep the paper's beta = 1 design; and
"velocity+acceleration" also asks u_corr'(T) = 0 (the terminal acceleration
itself is always the nominal one, since the basis vanishes at s = 1). See
:func:`design_correction`.

Every public name, including the building blocks kept in
:mod:`flycast_analysis.shaping` (model, basis, KKT solver, result types),
is importable from here.

References
----------
R. Hakamata, M. Endo, Y. Sugahara, "Trajectory Shaping to Reproduce Rod Tip
Vibration Suppression in the Rebound Phenomenon of Fly-Casting", Robotics 2026,
15, 42, section 4.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from ..analysis import SecondOrderModel
from ..errors import ShapingError
from ._kkt import (
    QUADRATURES,
    Correction,
    Quadrature,
    ShapingDesign,
    basis_integrals,
    bernstein_basis,
    gauss_legendre,
    kernels,
    propagate_piecewise_linear,
    solve_kkt,
    state_matrices,
    trapezoid_weights,
)

__all__ = [
    "apply_correction",
    "design_correction",
    "design_grid",
    "interval_T",
    "residual_state",
]

_F64 = NDArray[np.float64]
#: Shortest accepted interval, as a fraction of the damped period (heuristic:
#: below it the correction needed grows like 1/T^2 and is not a robot input).
MIN_PERIOD_FRACTION = 0.1


def residual_state(
    model: SecondOrderModel,
    x0: ArrayLike,
    t_rel: ArrayLike,
    u_nom: ArrayLike,
    *,
    quadrature: Quadrature = "trapezoid",
) -> _F64:
    """Residual x_b = x(T) under the nominal input alone (eq. 13), shape (2,).

    Parameters
    ----------
    x0 : array_like, shape (2,)
        [delta, delta'] at t_s [rad, rad/s].
    t_rel : array_like, shape (N,)
        Uniform grid from 0 to T [s] (see :func:`design_grid`).
    u_nom : array_like, shape (N,)
        Nominal wrist acceleration on the grid [rad/s^2].
    quadrature : {"trapezoid", "exact"}
        "trapezoid": the paper's quadrature of the convolution on the grid
        (error O(h^2)); "exact": the exact response to the piecewise-linear
        interpolant of u_nom (augmented matrix exponential).

    Returns
    -------
    ndarray, shape (2,)
        x_b = [X_b, V_b] [rad, rad/s].
    """
    x0a = _vector(x0, 2, "x0")
    t, u = _grid(t_rel, u_nom)
    A, B = state_matrices(model)
    if quadrature == "exact":
        return propagate_piecewise_linear(A, B, x0a, t, u)
    if quadrature != "trapezoid":
        raise ShapingError(f"quadrature must be one of {QUADRATURES}, got {quadrature!r}")
    T = float(t[-1])
    g, h = kernels(model, t, T)
    w = trapezoid_weights(t)
    return scipy.linalg.expm(A * T) @ x0a + np.array([w @ (g * u), w @ (h * u)])


def design_grid(T: float, dt_s: float) -> _F64:
    """Uniform design grid t_k = k h, k = 0..N-1, with (N - 1) h = T exactly (section 4.5).

    N - 1 = round(T / dt_s), so h is the nearest step to ``dt_s`` [s] that ends on T [s].
    """
    if not (math.isfinite(T) and T > 0 and math.isfinite(dt_s) and dt_s > 0):
        raise ShapingError(f"design_grid needs T > 0 and dt_s > 0, got T={T!r}, dt_s={dt_s!r}")
    n = max(round(T / dt_s), 2)
    return np.linspace(0.0, T, n + 1)


def design_correction(
    model: SecondOrderModel,
    x0: ArrayLike,
    t_rel: ArrayLike,
    u_nom: ArrayLike,
    design: ShapingDesign,
    *,
    wrist_rate_at_end: float | None = None,
    x0_domega: ArrayLike | None = None,
) -> Correction:
    """The least-cost correction that zeroes x(T) (eqs. 13-25), plus optional wrist rows.

    Parameters
    ----------
    model : SecondOrderModel
    x0 : array_like, shape (2,)
        [delta, delta'] at t_s [rad, rad/s].
    t_rel : array_like, shape (N,)
        Uniform grid from 0 to T [s] (see :func:`design_grid`).
    u_nom : array_like, shape (N,)
        Nominal wrist acceleration theta''_w on the grid [rad/s^2].
    design : ShapingDesign
    wrist_rate_at_end : float, optional
        Nominal wrist velocity the correction must cancel [rad/s]; required
        when ``design.terminal`` is not "paper". theta'_w,nom(t_s + T) stops
        the wrist at t_s + T; since the velocity offset beta dv is constant
        afterwards, :func:`flycast_analysis.shaping.kkt_step` passes the
        nominal rate at the last row of the written trajectory.
    x0_domega : array_like, shape (2,), optional
        d x0 / d omega_n for the robust rows (:func:`flycast_analysis.shaping.robust_rows`).

    Returns
    -------
    Correction

    Raises
    ------
    ShapingError
        Bad grid or input, too few basis functions for the constraints, all
        lambdas zero, an ill-conditioned KKT system, beta = 0 with wrist rows.

    Notes
    -----
    Constraint rows (C a = d), each for the correction as designed (beta = 1):

    * delta, delta_rate (eqs. 23-24): sum_k w_k g(t_k) Phi_ki a = -X_b and the
      same with h and -V_b. The extracted paper text lost the minus sign of
      eq. 14: the correction cancels the residual. ``quadrature="trapezoid"``
      uses the paper's trapezoid weights w_k on the grid (x_b likewise);
      ``"exact"`` takes x_b as the exact response to the piecewise-linear
      u_nom and integrates the polynomial correction by Gauss-Legendre, so the
      true plant reaches x(T) = 0 to round-off rather than to O(h^2).
    * wrist_rate (terminal "velocity"): the *applied* correction is beta u_corr,
      and the wrist must really stop whatever beta is, so the row is
      beta int_0^T u_corr = -theta'_w,nom(t_s + T), i.e. rhs / beta. The
      integral is exact (int_0^1 phi_i = C(m,i) / (C(m+2,i+1) (m+3))), matching
      the analytic integration in :func:`apply_correction`. The x rows stay
      beta-free: beta != 1 deliberately over/under-shoots x(T) = 0 (eq. 26).
      So, on the model, every mode gives x(T) = (1 - beta) x_b, and the
      velocity modes give a wrist velocity of exactly 0 at t_s + T.
    * u_corr_slope_T ("velocity+acceleration"): the terminal wrist acceleration
      is theta''_nom(T) + beta u_corr(T) = theta''_nom(T) whatever a is,
      because every phi_i vanishes at s = 1; a zero terminal *acceleration*
      cannot be imposed with this basis (with the fixed_end reading it need
      not be: the casts end nearly at rest, theta''_nom(t_end) ~ 0). What
      can be added is u_corr'(T) = 0 (= -a_m / T), so the acceleration also
      joins the nominal with matching slope: no jerk step at t_s + T.

    The cost J = a^T Q a uses the grid samples (eq. 22) in both quadratures.
    """
    x0a = _vector(x0, 2, "x0")
    t, u = _grid(t_rel, u_nom)
    T, N, m = float(t[-1]), t.size, int(design.m)
    _check_design(model, design, T, N)
    Phi = bernstein_basis(np.arange(N) / (N - 1), m)
    Q = _cost_matrix(Phi, design.lambdas)
    x_b = residual_state(model, x0a, t, u, quadrature=design.quadrature)  # type: ignore[arg-type]
    Cx, Cv, (tau_c, w_c, P_c) = _state_rows(model, t, Phi, m, design.quadrature)
    rows, rhs, names = [Cx, Cv], [-x_b[0], -x_b[1]], ["delta", "delta_rate"]
    w_rows, w_rhs, w_names = _wrist_rows(design, T, m, wrist_rate_at_end)
    rows, rhs, names = rows + w_rows, rhs + w_rhs, names + w_names
    if design.design == "robust":
        from ._robust import robust_rows

        r_rows, r_rhs, r_names = robust_rows(
            model, x0a, t, u, trapezoid_weights(t), tau_c, w_c, P_c, design.robust_order,
            None if x0_domega is None else np.asarray(x0_domega, dtype=float),
        )  # fmt: skip
        rows, rhs, names = rows + r_rows, rhs + r_rhs, names + r_names
    C, d = np.vstack(rows), np.asarray(rhs, dtype=float)
    a, nu, cond = solve_kkt(Q, C, d)
    return Correction(
        t_rel=t,
        u_corr=Phi @ a,
        coeffs=a,
        multipliers=nu,
        x_b=x_b,
        x_T_pred=x_b + np.array([Cx @ a, Cv @ a]),
        kkt_condition=cond,
        constraint_residual=_relative_residual(C, a, d),
        cost=float(a @ Q @ a),
        rows=tuple(names),
        terminal=design.terminal,
        quadrature=design.quadrature,
    )


def _check_design(model: SecondOrderModel, design: ShapingDesign, T: float, N: int) -> None:
    """Refuse a design the KKT system cannot solve on an N-point grid over [0, T] (T in [s])."""
    m = int(design.m)
    n_rows = {"paper": 2, "velocity": 3, "velocity+acceleration": 4}[design.terminal]
    n_rows += 2 * design.robust_order if design.design == "robust" else 0
    if m + 1 < n_rows:
        raise ShapingError(
            f"m = {m} gives {m + 1} coefficients for {n_rows} constraints "
            f"(terminal={design.terminal!r}): the KKT system is singular; "
            f"set shaping.m >= {n_rows - 1}"
        )
    if N < m + 3:
        raise ShapingError(
            f"the grid has {N} points on [0, T = {T:.4g} s] but m = {m} needs at least {m + 3}; "
            "lengthen T or refine the grid (shaping.grid_dt_s)"
        )
    if all(v == 0.0 for v in design.lambdas):
        raise ShapingError(
            "lambda_0 = lambda_1 = lambda_2 = 0: the cost is zero and the KKT system singular; "
            "set shaping.lambda_0 > 0"
        )
    # The undamped period 2 pi / omega_n is the time scale here: the damped one
    # grows without bound as zeta -> 1 and would refuse any T.
    if T < MIN_PERIOD_FRACTION * 2 * math.pi / model.omega_n_rad_s:
        raise ShapingError(
            f"T = {T:.4g} s is shorter than {MIN_PERIOD_FRACTION} natural periods "
            f"({2 * math.pi / model.omega_n_rad_s:.4g} s): lengthen T "
            "(shaping.t_end_s or shaping.period_multiple)"
        )


def _cost_matrix(Phi: _F64, lambdas: tuple[float, float, float]) -> _F64:
    """Q of J = a^T Q a = lambda0 |u|^2 + lambda1 |D1 u|^2 + lambda2 |D2 u|^2 on the grid (eq. 22).

    ``Phi`` is the basis sampled on the grid, shape (N, m + 1).
    """
    lam0, lam1, lam2 = lambdas
    D1, D2 = np.diff(Phi, 1, axis=0), np.diff(Phi, 2, axis=0)
    return lam0 * Phi.T @ Phi + lam1 * D1.T @ D1 + lam2 * D2.T @ D2


def _state_rows(
    model: SecondOrderModel, t: _F64, Phi: _F64, m: int, quadrature: str
) -> tuple[_F64, _F64, tuple[_F64, _F64, _F64]]:
    """The paper's rows (eqs. 23-24): the correction's delta(T) [rad] and delta'(T) [rad/s] per a.

    Returns the two rows and the quadrature they use: nodes tau [s], weights [s]
    and the basis at the nodes (the grid and its trapezoid weights, or
    Gauss-Legendre nodes on [0, T = t[-1]]).
    """
    T = float(t[-1])
    if quadrature == "trapezoid":
        g, h = kernels(model, t, T)
        w = trapezoid_weights(t)
        return (w * g) @ Phi, (w * h) @ Phi, (t, w, Phi)
    # Heuristic node count: polynomial degree m + 2 times an entire function
    # of at most ~omega_d T / (2 pi) oscillations; 32 spare nodes put the
    # Gauss-Legendre error far below round-off.
    n_gl = m + 3 + math.ceil(model.omega_n_rad_s * T) + 32
    tau, wq = gauss_legendre(T, n_gl)
    g, h = kernels(model, tau, T)
    P = bernstein_basis(tau / T, m)
    return (wq * g) @ P, (wq * h) @ P, (tau, wq, P)


def _wrist_rows(
    design: ShapingDesign, T: float, m: int, wrist_rate_at_end: float | None
) -> tuple[list[_F64], list[float], list[str]]:
    """The terminal wrist rows of ``design.terminal`` (none for "paper"); T in [s].

    "velocity": beta int_0^T u_corr = -theta'_w,nom(t_s + T) [rad/s];
    "velocity+acceleration" adds u_corr'(T) = 0 [rad/s^3].
    """
    rows: list[_F64] = []
    rhs: list[float] = []
    names: list[str] = []
    if design.terminal != "paper":
        if wrist_rate_at_end is None or not math.isfinite(wrist_rate_at_end):
            raise ShapingError(
                f"terminal={design.terminal!r} needs a finite wrist_rate_at_end, "
                f"got {wrist_rate_at_end!r}"
            )
        if design.beta == 0.0:
            raise ShapingError(
                f"terminal={design.terminal!r} needs beta != 0 (beta = 0 applies no correction)"
            )
        rows.append(T * basis_integrals(m))
        rhs.append(-float(wrist_rate_at_end) / design.beta)
        names.append("wrist_rate")
    if design.terminal == "velocity+acceleration":
        slope = np.zeros(m + 1)
        slope[m] = -1.0 / T
        rows.append(slope)
        rhs.append(0.0)
        names.append("u_corr_slope_T")
    return rows, rhs, names


def _relative_residual(C: _F64, a: _F64, d: _F64) -> float:
    """Largest |C a - d| per row, relative to max(|d|, |C_row| |a|) [1]."""
    res = np.abs(C @ a - d)
    scale = np.maximum(np.maximum(np.abs(d), np.linalg.norm(C, axis=1) * np.linalg.norm(a)), 1e-300)
    return float(np.max(res / scale))


def apply_correction(
    t: ArrayLike,
    q_w: ArrayLike,
    qd_w: ArrayLike,
    qdd_w: ArrayLike,
    t_s: float,
    correction: Correction,
    beta: float,
) -> tuple[_F64, _F64, _F64]:
    """Add beta u_corr to the wrist acceleration from t_s and rebuild angle and velocity (eq. 26).

    Parameters
    ----------
    t : array_like, shape (K,)
        Trajectory time grid [s], strictly increasing (e.g. the 1 kHz controller grid).
    q_w, qd_w, qdd_w : array_like, shape (K,)
        Nominal wrist angle [rad], velocity [rad/s], acceleration [rad/s^2].
    t_s : float
        Correction start (the RSP) [s]; t_s + T must lie within ``t``.
    correction : Correction
    beta : float
        Gain [1].

    Returns
    -------
    q_new, qd_new, qdd_new : ndarray, shape (K,)

    Notes
    -----
    The correction is a polynomial in tau = t - t_s, integrated analytically
    (Bernstein antiderivatives), and its integrals are added to the nominal
    angle and velocity: this equals integrating the corrected acceleration
    from t_s with theta_w(t_s) and theta'_w(t_s) unchanged, without
    re-integrating (and drifting from) the nominal. Samples before t_s are
    returned bit-identical. After t_s + T the wrist follows the nominal
    acceleration with the offsets the correction left: velocity
    + beta dv, angle + beta (dp + dv (tau - T)); with terminal="velocity",
    beta dv = -theta'_w,nom(t_s + T), so the wrist is at rest at t_s + T. Since
    u_corr and its first two integrals vanish at tau = 0 and u_corr(T) = 0,
    the result is C^2 across t_s and t_s + T.
    """
    tt = np.asarray(t, dtype=float)
    arrs = [np.array(a, dtype=float, copy=True) for a in (q_w, qd_w, qdd_w)]
    if tt.ndim != 1 or any(a.shape != tt.shape for a in arrs):
        raise ShapingError("apply_correction: t, q_w, qd_w, qdd_w must be 1-D arrays of one length")
    if tt.size < 2 or np.any(np.diff(tt) <= 0):
        raise ShapingError("apply_correction: t must be strictly increasing")
    T = correction.T_s
    if not (math.isfinite(beta) and math.isfinite(t_s)):
        raise ShapingError(f"apply_correction: beta and t_s must be finite, got {beta!r}, {t_s!r}")
    if t_s < tt[0] or t_s + T > tt[-1] * (1 + 1e-12) + 1e-12:
        raise ShapingError(
            f"apply_correction: [t_s, t_s + T] = [{t_s:.6g}, {t_s + T:.6g}] s is not inside the "
            f"trajectory [{tt[0]:.6g}, {tt[-1]:.6g}] s"
        )
    q, qd, qdd = arrs
    u, v, p = correction.polynomial(), correction.polynomial(-1), correction.polynomial(-2)
    tau = tt - t_s
    inside = (tau >= 0.0) & (tau <= T)
    after = tau > T
    r = tau[inside]
    qdd[inside] += beta * u(r)
    qd[inside] += beta * v(r)
    q[inside] += beta * p(r)
    dv, dp = float(v(T)), float(p(T))
    qd[after] += beta * dv
    q[after] += beta * (dp + dv * (tau[after] - T))
    return q, qd, qdd


def interval_T(
    reading: Literal["fixed_end", "period_multiple"],
    *,
    t_s: float,
    t_end_s: float | None = None,
    omega_d_rad_s: float | None = None,
    multiple: float | None = None,
) -> float:
    """The correction interval T [s] under one of two readings of the paper.

    Parameters
    ----------
    reading : {"fixed_end", "period_multiple"}
        "fixed_end": T = t_end - t_s with t_end fixed (the cast end, e.g. 0.8 s).
        "period_multiple": T = multiple * 2 pi / omega_d (then t_end := t_s + T).
    t_s : float
        Correction start [s].
    t_end_s : float, optional
        Fixed end [s] ("fixed_end").
    omega_d_rad_s : float, optional
        Damped natural frequency [rad/s] ("period_multiple"; with "fixed_end"
        it enables the too-short check).
    multiple : float, optional
        Number of damped periods, > 0 ("period_multiple").

    Raises
    ------
    ShapingError
        Missing argument, T <= 0, or T below MIN_PERIOD_FRACTION damped periods.
    """
    if reading == "fixed_end":
        if t_end_s is None:
            raise ShapingError("interval reading 'fixed_end' needs t_end_s")
        T = float(t_end_s) - float(t_s)
    elif reading == "period_multiple":
        if omega_d_rad_s is None or multiple is None or not omega_d_rad_s > 0 or not multiple > 0:
            raise ShapingError(
                "interval reading 'period_multiple' needs omega_d_rad_s > 0 and multiple > 0, "
                f"got {omega_d_rad_s!r}, {multiple!r}"
            )
        T = float(multiple) * 2.0 * math.pi / float(omega_d_rad_s)
    else:
        raise ShapingError(
            f"interval reading must be 'fixed_end' or 'period_multiple', got {reading!r}"
        )
    if not (math.isfinite(T) and T > 0):
        raise ShapingError(
            f"interval reading {reading!r} gives T = {T:.6g} s (t_s = {t_s!r} s): need T > 0"
        )
    if omega_d_rad_s is not None and omega_d_rad_s > 0:
        period = 2.0 * math.pi / omega_d_rad_s
        if T < MIN_PERIOD_FRACTION * period:
            raise ShapingError(
                f"interval reading {reading!r} gives T = {T:.4g} s, under {MIN_PERIOD_FRACTION} of "
                f"the damped period {period:.4g} s: too short to shape"
            )
    return T


def _vector(x: ArrayLike, n: int, name: str) -> _F64:
    v = np.asarray(x, dtype=float)
    if v.shape != (n,) or not np.all(np.isfinite(v)):
        raise ShapingError(f"{name} must be {n} finite numbers, got {x!r:.80}")
    return v


def _grid(t_rel: ArrayLike, u: ArrayLike) -> tuple[_F64, _F64]:
    t = np.asarray(t_rel, dtype=float)
    uu = np.asarray(u, dtype=float)
    if t.ndim != 1 or t.size < 3 or uu.shape != t.shape:
        raise ShapingError(
            f"t_rel and u_nom must be 1-D of one length >= 3, got {t.shape} and {uu.shape}"
        )
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(uu))):
        bad = "t_rel" if not np.all(np.isfinite(t)) else "u_nom"
        raise ShapingError(f"{bad} has non-finite values (NaN or inf)")
    dt = np.diff(t)
    if abs(t[0]) > 1e-12 * abs(t[-1]) or np.any(dt <= 0):
        raise ShapingError(f"t_rel must start at 0 and increase strictly, got t_rel[0] = {t[0]!r}")
    # Heuristic tolerance: linspace/arange round-off is ~1e-15; 1e-6 admits
    # grids read back from %.9g text but not a genuinely non-uniform grid.
    if np.max(np.abs(dt - dt.mean())) > 1e-6 * dt.mean():
        raise ShapingError("t_rel must be uniform (section 4.5: t_k = k h)")
    return t, uu
