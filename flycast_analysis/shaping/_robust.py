"""Frequency-insensitive terminal rows for the shaping KKT system (``shaping.design: robust``).

The paper's rows zero the model's terminal state (eqs. 13-15, time from t_s)

    x(T; omega) = Phi(T) x0 + int_0^T k(T - tau) (u_nom + u_corr)(tau) dtau,
    k(r) = e^{A r} B = gamma_in [G(r), H(r)],

for the identified omega_n only. A rod whose first mode is off by a few per
cent then rings again. As with the ZV -> ZVD input shapers (Singer & Seering
1990), the robust design also asks d^j x(T) / d omega^j = 0 (j = 1, optionally
2) at the identified omega_n, zeta held fixed: two (four) more equality rows
of the same KKT system.

Closed forms (G(r) = e^{-zeta omega r} sin(omega_d r) / omega_d, H = dG/dr,
omega_d = omega sqrt(1 - zeta^2); G(r; omega) = F(omega r) / omega, so
H(r; omega) = F'(omega r) and the omega-derivatives follow from the ODE
G'' = -2 zeta omega G' - omega^2 G):

    dG/domega = (r H - G) / omega
    dH/domega = -r (2 zeta H + omega G)
    d2G/domega2 = (r dH/domega - 2 dG/domega) / omega
    d2H/domega2 = -r (2 zeta dH/domega + G + omega dG/domega)

and the free response Phi(r) = e^{A r} = [[H + 2 zeta omega G, G], [-omega^2 G, H]]
is differentiated term by term. :func:`sensitivity_kernels` and
:func:`transition_sensitivity` are tested against finite differences of
:func:`flycast_analysis.shaping.kernels` and ``scipy.linalg.expm``.

References
----------
N. C. Singer and W. P. Seering, "Preshaping command inputs to reduce system
residual vibration", ASME J. Dyn. Sys. Meas. Control 112(1), 76-82, 1990.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from ..analysis import SecondOrderModel
from ..errors import ShapingError

_F64 = NDArray[np.float64]

#: ``shaping.design`` values: the paper's two rows, or also the frequency derivatives.
DESIGNS: tuple[str, ...] = ("paper", "robust")


def _gh(wn: float, z: float, r: _F64) -> tuple[_F64, _F64]:
    c = math.sqrt(1.0 - z * z)
    wd = wn * c
    e = np.exp(-z * wn * r)
    s, co = np.sin(wd * r), np.cos(wd * r)
    G = e * s / wd
    H = e * (co - (z / c) * s)
    return G, H


def sensitivity_kernels(
    model: SecondOrderModel, r: ArrayLike, order: int = 1
) -> list[tuple[_F64, _F64]]:
    """[(d^j g / domega^j, d^j h / domega^j) for j = 1 .. order] at lag r = T - tau [s].

    g = gamma_in G [s], h = gamma_in H [1] (eqs. 16-17); the j-th derivative
    has units [s^{1+j}] and [s^j]. zeta and gamma_in are held fixed.
    """
    if order not in (1, 2):
        raise ShapingError(f"robust order must be 1 or 2, got {order!r}")
    rr = np.asarray(r, dtype=float)
    wn, z, gam = model.omega_n_rad_s, model.zeta, model.gamma_in
    G, H = _gh(wn, z, rr)
    dG = (rr * H - G) / wn
    dH = -rr * (2 * z * H + wn * G)
    out = [(gam * dG, gam * dH)]
    if order == 2:
        d2G = (rr * dH - 2 * dG) / wn
        d2H = -rr * (2 * z * dH + G + wn * dG)
        out.append((gam * d2G, gam * d2H))
    return out


def transition_sensitivity(model: SecondOrderModel, T: float, order: int = 1) -> list[_F64]:
    """[d^j e^{A T} / domega^j for j = 1 .. order], each 2 x 2 (zeta fixed)."""
    wn, z = model.omega_n_rad_s, model.zeta
    r = np.array([float(T)])
    G, _H = (v[0] for v in _gh(wn, z, r))
    one = SecondOrderModel(wn, z, 1.0)
    ks = sensitivity_kernels(one, r, order)
    dG, dH = ks[0][0][0], ks[0][1][0]
    d1 = np.array(
        [[dH + 2 * z * G + 2 * z * wn * dG, dG], [-2 * wn * G - wn**2 * dG, dH]], dtype=float
    )
    out = [d1]
    if order == 2:
        d2G, d2H = ks[1][0][0], ks[1][1][0]
        out.append(
            np.array(
                [
                    [d2H + 4 * z * dG + 2 * z * wn * d2G, d2G],
                    [-2 * G - 4 * wn * dG - wn**2 * d2G, d2H],
                ],
                dtype=float,
            )
        )
    return out


def robust_rows(
    model: SecondOrderModel,
    x0: _F64,
    t_grid: _F64,
    u_nom: _F64,
    w_grid: _F64,
    tau_c: _F64,
    w_c: _F64,
    basis_c: _F64,
    order: int = 1,
    x0_domega: _F64 | None = None,
) -> tuple[list[_F64], list[float], list[str]]:
    """Equality rows d^j x(T) / domega^j = 0, j = 1 .. order, for C a = d.

    Parameters
    ----------
    model : SecondOrderModel
    x0 : ndarray, shape (2,)
        State at t_s [rad, rad/s].
    t_grid, u_nom, w_grid : ndarray, shape (N,)
        Design grid [s], nominal input on it [rad/s^2], quadrature weights [s].
    tau_c, w_c : ndarray, shape (M,)
        Quadrature nodes [s] and weights [s] for the correction (the grid
        itself for the trapezoid quadrature, Gauss-Legendre for "exact").
    basis_c : ndarray, shape (M, m + 1)
        Basis functions at ``tau_c``.
    order : {1, 2}
    x0_domega : ndarray, shape (2,), optional
        d x0 / d omega_n [rad s, rad]: how the state at t_s itself moves with
        the rod's frequency (the cast before the RSP rides on the same rod).
        Added through e^{A T} to the first-derivative rows; None = x0 fixed.

    Returns
    -------
    rows, rhs, names
        Two rows per order: ("ddelta_domega", "ddelta_rate_domega"), then the
        second-derivative pair.
    """
    T = float(t_grid[-1])
    k_nom = sensitivity_kernels(model, T - t_grid, order)
    k_c = sensitivity_kernels(model, T - tau_c, order)
    dPhi = transition_sensitivity(model, T, order)
    rows: list[_F64] = []
    rhs: list[float] = []
    names: list[str] = []
    for j in range(order):
        (gn, hn), (gc, hc) = k_nom[j], k_c[j]
        resid = dPhi[j] @ x0 + np.array([w_grid @ (gn * u_nom), w_grid @ (hn * u_nom)])
        if j == 0 and x0_domega is not None:
            A = np.array(
                [[0.0, 1.0], [-(model.omega_n_rad_s**2), -2 * model.zeta * model.omega_n_rad_s]]
            )
            resid = resid + scipy.linalg.expm(A * T) @ np.asarray(x0_domega, dtype=float)
        rows += [(w_c * gc) @ basis_c, (w_c * hc) @ basis_c]
        rhs += [-float(resid[0]), -float(resid[1])]
        sfx = "domega" if j == 0 else "domega2"
        names += [f"ddelta_{sfx}", f"ddelta_rate_{sfx}"]
    return rows, rhs, names


def x0_sensitivity(model: SecondOrderModel, t_pre: _F64, u_pre: _F64, x0_measured: _F64) -> _F64:
    """d x(t_s) / d omega_n [rad s, rad] predicted by the model for the cast before the RSP.

    The model, driven by the wrist acceleration ``u_pre`` [rad/s^2] on the
    grid ``t_pre`` [s] (0 ... t_s, rod at rest at 0), gives x(t_s) and its
    omega-derivative (the kernels' derivatives); the derivative is scaled by
    |x0_measured| / |x0_model| (the model's gain is not the rod's).
    Measured on the Table 1 rod (+-10 % rods): the model predicts the delta
    part (+0.149 / -0.136 rad vs +0.171 / -0.134 rad) but the wrong sign of
    the delta' part (+0.93 / -0.61 rad/s vs -0.88 / +0.90 rad/s), which the
    nonlinear loading bend sets.
    """
    unit = SecondOrderModel(model.omega_n_rad_s, model.zeta, 1.0)
    ts = float(t_pre[-1])
    r = ts - t_pre
    w = np.full(t_pre.size, float(t_pre[1] - t_pre[0]))
    w[0] *= 0.5
    w[-1] *= 0.5
    G, H = _gh(unit.omega_n_rad_s, unit.zeta, r)
    x_model = np.array([w @ (G * u_pre), w @ (H * u_pre)])
    ((dg, dh),) = sensitivity_kernels(unit, r, 1)
    dx = np.array([w @ (dg * u_pre), w @ (dh * u_pre)])
    wn = model.omega_n_rad_s
    n_model = math.hypot(x_model[0] * wn, x_model[1])
    n_meas = math.hypot(float(x0_measured[0]) * wn, float(x0_measured[1]))
    return dx * (n_meas / n_model if n_model > 0 else 0.0)
