"""Building blocks of the trajectory shaping (paper sections 4.2-4.5).

The model's state-space form, the Bernstein basis and the KKT solve, under
:mod:`flycast_analysis.shaping` (import the public names from there). No
simulation, no file I/O.

* :func:`state_matrices`, :func:`kernels`: eqs. 12-17 for the identified
  :class:`flycast_analysis.analysis.SecondOrderModel` (eq. 10).
* :class:`ShapingDesign` (designer parameters) and :class:`Correction` (result).
* :func:`bernstein_basis`, :func:`basis_integrals`, :func:`correction_polynomial`:
  the basis phi_i(s) = s (1 - s) B_i^m(s) of eq. 18, its integrals, and a
  correction sum a_i phi_i as a scipy ``BPoly`` (exact antiderivatives).
* :func:`difference_matrix`: D1, D2 of eq. 21.
* :func:`trapezoid_weights`: the diagonal of W in eq. 23.
* :func:`propagate_piecewise_linear`: the exact terminal state of
  x' = A x + B u for an input that is linear between the samples (an
  augmented matrix exponential per step), the reference for the quadrature.
* :func:`gauss_legendre`: nodes and weights on [0, T] for the "exact"
  constraint matrix of a polynomial correction.
* :func:`solve_kkt`: the equality-constrained quadratic programme of eq. 25,
  equilibrated, solved as a symmetric system and checked for conditioning.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import BPoly
from scipy.special import comb

from .._validate import is_number, setting
from ..analysis import SecondOrderModel
from ..errors import ConfigError, ShapingError

#: Largest accepted 2-norm condition number of the *equilibrated* KKT matrix.
#: Heuristic: above ~1e12 a double-precision solve keeps fewer than ~4 correct
#: digits, which is no longer "to round-off".
MAX_KKT_CONDITION = 1e12

_F64 = NDArray[np.float64]
Terminal = Literal["paper", "velocity", "velocity+acceleration"]
Quadrature = Literal["trapezoid", "exact"]
TERMINALS: tuple[str, ...] = ("paper", "velocity", "velocity+acceleration")
QUADRATURES: tuple[str, ...] = ("trapezoid", "exact")


def state_matrices(model: SecondOrderModel) -> tuple[_F64, _F64]:
    """A [1/s, 1/s^2] and B [1] of x' = A x + B u, x = [delta, delta'] (eq. 12)."""
    wn, z = model.omega_n_rad_s, model.zeta
    A = np.array([[0.0, 1.0], [-(wn**2), -2.0 * z * wn]])
    B = np.array([0.0, model.gamma_in])
    return A, B


def kernels(model: SecondOrderModel, t_rel: ArrayLike, T: float) -> tuple[_F64, _F64]:
    """The kernels g, h of eqs. 16-17: [g(tau), h(tau)] = e^{A(T - tau)} B.

    Parameters
    ----------
    model : SecondOrderModel
    t_rel : array_like
        Times tau from t_s [s].
    T : float
        Interval length [s].

    Returns
    -------
    g : ndarray
        gamma_in e^{-alpha(T-tau)} sin(omega_d (T-tau)) / omega_d [s].
    h : ndarray
        gamma_in e^{-alpha(T-tau)} [cos(omega_d (T-tau)) - alpha/omega_d sin(omega_d (T-tau))] [1].
    """
    r = T - np.asarray(t_rel, dtype=float)
    a, wd = model.alpha_1_s, model.omega_d_rad_s
    e = model.gamma_in * np.exp(-a * r)
    s, c = np.sin(wd * r), np.cos(wd * r)
    return e * s / wd, e * (c - (a / wd) * s)


@dataclass(frozen=True)
class ShapingDesign:
    """Designer parameters of the correction.

    Attributes
    ----------
    m : int
        Bernstein degree; m + 1 coefficients.
    lambdas : tuple of 3 floats
        (lambda0, lambda1, lambda2) of eq. 21 [weights on |u|^2, |D1 u|^2, |D2 u|^2], >= 0.
    beta : float
        Gain of eq. 26 [1]; the KKT designs u_corr for beta = 1.
    terminal : {"paper", "velocity", "velocity+acceleration"}
        "paper": x(T) = 0 only (eqs. 23-25). "velocity": also wrist velocity 0
        at t_s + T. "velocity+acceleration": also u_corr'(T) = 0, so the
        corrected acceleration joins the nominal one with matching slope.
    quadrature : {"trapezoid", "exact"}
        How x_b and C are integrated (see :func:`design_correction`).
    """

    m: int = 8
    lambdas: tuple[float, float, float] = (1e-3, 1e-4, 1e-6)
    beta: float = 1.0
    terminal: str = "paper"
    quadrature: str = "trapezoid"
    #: "paper" or "robust" (also d^j x(T)/domega^j = 0, :mod:`._robust`)
    design: str = "paper"
    #: highest frequency derivative zeroed by the robust design (1 or 2)
    robust_order: int = 1
    #: how the robust rows treat the state at t_s: fixed, model, model_delta
    robust_x0: str = "fixed"

    def __post_init__(self) -> None:
        if int(self.m) != self.m or self.m < 0:
            raise ShapingError(f"m must be an integer >= 0, got {self.m!r}")
        lam = tuple(float(v) for v in self.lambdas)
        if len(lam) != 3 or not all(math.isfinite(v) and v >= 0 for v in lam):
            raise ShapingError(f"lambdas must be 3 finite numbers >= 0, got {self.lambdas!r}")
        object.__setattr__(self, "lambdas", lam)
        if not math.isfinite(self.beta):
            raise ShapingError(f"beta must be finite, got {self.beta!r}")
        if self.terminal not in TERMINALS:
            raise ShapingError(f"terminal must be one of {TERMINALS}, got {self.terminal!r}")
        if self.quadrature not in QUADRATURES:
            raise ShapingError(f"quadrature must be one of {QUADRATURES}, got {self.quadrature!r}")
        if self.design not in ("paper", "robust"):
            raise ShapingError(f"design must be 'paper' or 'robust', got {self.design!r}")
        if self.robust_x0 not in ("fixed", "model", "model_delta"):
            raise ShapingError(
                f"robust_x0 must be fixed, model or model_delta, got {self.robust_x0!r}"
            )
        if self.robust_order not in (1, 2):
            raise ShapingError(f"robust_order must be 1 or 2, got {self.robust_order!r}")

    @classmethod
    def from_config(
        cls, section: Mapping[str, Any], *, terminal_key: str = "terminal"
    ) -> ShapingDesign:
        """Build from the ``shaping`` config section (``terminal_key``: "terminal" or
        "robot_terminal"); a bad value raises ConfigError naming ``shaping.<key>``.

        Range checks: ``m`` an integer with m + 1 >= the constraint rows of the
        terminal mode (paper 2, velocity 3, velocity+acceleration 4), every
        lambda finite and >= 0 and not all 0 (Q = 0: the KKT system is
        singular), and 0 < beta <= 2. Why that range: the correction is
        designed so that x_b + C a = 0; applying beta u_corr leaves
        x(T) = (1 - beta) x_b, so beta = 0 does nothing, and beta > 2
        overshoots: |x(T)| = |1 - beta| |x_b| > |x_b|, worse than no shaping.
        """
        try:
            m, beta = section["m"], section["beta"]
            lambdas = [section[f"lambda_{i}"] for i in range(3)]
            terminal, quadrature = section[terminal_key], section["quadrature"]
        except KeyError as exc:
            raise ConfigError(f"shaping.{exc.args[0]} is missing") from None
        if terminal not in TERMINALS:
            raise ConfigError(
                f"shaping.{terminal_key} must be one of {', '.join(TERMINALS)}, got {terminal!r}"
            )
        if quadrature not in QUADRATURES:
            raise ConfigError(
                f"shaping.quadrature must be one of {', '.join(QUADRATURES)}, got {quadrature!r}"
            )
        n_rows = {"paper": 2, "velocity": 3, "velocity+acceleration": 4}[terminal]
        # the robot's design key pairs with its terminal key (robot_terminal -> robot_design)
        design_key = "robot_design" if terminal_key == "robot_terminal" else "design"
        design = setting(section, design_key, f"shaping.{design_key}")
        if design not in ("paper", "robust"):
            raise ConfigError(f"shaping.{design_key} must be paper or robust, got {design!r}")
        robust_order = setting(section, "robust_order", "shaping.robust_order")
        if robust_order not in (1, 2) or isinstance(robust_order, bool):
            raise ConfigError(f"shaping.robust_order must be 1 or 2, got {robust_order!r}")
        robust_x0 = setting(section, "robust_x0", "shaping.robust_x0")
        if robust_x0 not in ("fixed", "model", "model_delta"):
            raise ConfigError(
                f"shaping.robust_x0 must be fixed, model or model_delta, got {robust_x0!r}"
            )
        if design == "robust":
            n_rows += 2 * int(robust_order)
        if not is_number(m) or int(m) != m or m < n_rows - 1:
            raise ConfigError(
                f"shaping.m must be an integer >= {n_rows - 1} (shaping.{terminal_key} = "
                f"{terminal!r} has {n_rows} constraint rows), got {m!r}"
            )
        for i, lam in enumerate(lambdas):
            if not is_number(lam) or not (math.isfinite(lam) and lam >= 0):
                raise ConfigError(f"shaping.lambda_{i} must be a finite number >= 0, got {lam!r}")
        if all(lam == 0 for lam in lambdas):
            raise ConfigError(
                "shaping.lambda_0, lambda_1 and lambda_2 are all 0: the cost is zero and the "
                "KKT system singular; set shaping.lambda_0 > 0"
            )
        if not is_number(beta) or not (math.isfinite(beta) and 0 < beta <= 2):
            raise ConfigError(
                f"shaping.beta must be in (0, 2] (x(T) = (1 - beta) x_b: 0 does nothing, "
                f"above 2 it overshoots), got {beta!r}"
            )
        try:
            return cls(
                m=int(m),
                lambdas=(lambdas[0], lambdas[1], lambdas[2]),
                beta=beta,
                terminal=terminal,
                quadrature=quadrature,
                design=design,
                robust_order=int(robust_order),
                robust_x0=robust_x0,
            )
        except ShapingError as exc:
            raise ConfigError(f"shaping: {exc}") from None

    def to_dict(self) -> dict[str, Any]:
        return {
            "m": int(self.m),
            "lambdas": list(self.lambdas),
            "beta": self.beta,
            "terminal": self.terminal,
            "quadrature": self.quadrature,
            "design": self.design,
            "robust_order": int(self.robust_order),
            "robust_x0": self.robust_x0,
        }


@dataclass(frozen=True)
class Correction:
    """The designed correction u_corr on [0, T] (for beta = 1) and its diagnostics.

    Attributes
    ----------
    t_rel : ndarray, shape (N,)
        Design grid from 0 to T [s].
    u_corr : ndarray, shape (N,)
        Phi a on the grid [rad/s^2].
    coeffs : ndarray, shape (m + 1,)
        Basis coefficients a [rad/s^2].
    multipliers : ndarray, shape (r,)
        Lagrange multipliers nu (2 Q a + C^T nu = 0), one per constraint row.
    x_b : ndarray, shape (2,)
        Residual under the nominal input [rad, rad/s].
    x_T_pred : ndarray, shape (2,)
        Predicted x(T) with the full correction (beta = 1), same quadrature [rad, rad/s].
    kkt_condition : float
        Condition number of the equilibrated KKT matrix.
    constraint_residual : float
        max over rows j of |C_j a - d_j| / max(|d_j|, |C_j| |a|) [1]: round-off
        is ~1e-16 whatever the row's units.
    cost : float
        J(a) = a^T Q a [(rad/s^2)^2 times the lambdas].
    rows : tuple of str
        Names of the constraint rows ("delta", "delta_rate", "wrist_rate", "u_corr_slope_T").
    terminal, quadrature : str
        As designed.
    """

    t_rel: _F64
    u_corr: _F64
    coeffs: _F64
    multipliers: _F64
    x_b: _F64
    x_T_pred: _F64
    kkt_condition: float
    constraint_residual: float
    cost: float
    rows: tuple[str, ...] = ("delta", "delta_rate")
    terminal: str = "paper"
    quadrature: str = "trapezoid"

    @property
    def T_s(self) -> float:
        """Interval length T [s]."""
        return float(self.t_rel[-1])

    @property
    def m(self) -> int:
        return int(self.coeffs.size - 1)

    def polynomial(self, derivative: int = 0) -> BPoly:
        """u_corr(tau) on [0, T] as a scipy BPoly in tau [s]; ``derivative`` -1, -2 give
        the velocity [rad/s] and angle [rad] it adds (antiderivatives from 0)."""
        poly = correction_polynomial(self.coeffs, self.T_s)
        if derivative < 0:
            return poly.antiderivative(-derivative)
        return poly.derivative(derivative) if derivative else poly

    def u_at(self, tau: ArrayLike) -> _F64:
        """u_corr(tau) [rad/s^2] for tau in [0, T] [s] (0 outside)."""
        tau = np.asarray(tau, dtype=float)
        out = np.where(
            (tau >= 0) & (tau <= self.T_s), self.polynomial()(np.clip(tau, 0, self.T_s)), 0.0
        )
        return out

    @property
    def delta_rate_rad_s(self) -> float:
        """Wrist velocity change over [0, T] for beta = 1, integral of u_corr [rad/s]."""
        return float(self.polynomial(-1)(self.T_s))

    @property
    def delta_angle_rad(self) -> float:
        """Wrist angle change at T for beta = 1 [rad]."""
        return float(self.polynomial(-2)(self.T_s))

    def to_dict(self) -> dict[str, Any]:
        return {
            "T_s": self.T_s,
            "m": self.m,
            "terminal": self.terminal,
            "quadrature": self.quadrature,
            "rows": list(self.rows),
            "coeffs": self.coeffs.tolist(),
            "multipliers": self.multipliers.tolist(),
            "x_b": self.x_b.tolist(),
            "x_T_pred": self.x_T_pred.tolist(),
            "kkt_condition": self.kkt_condition,
            "constraint_residual": self.constraint_residual,
            "cost": self.cost,
            "delta_rate_rad_s": self.delta_rate_rad_s,
            "delta_angle_rad": self.delta_angle_rad,
            "u_corr_peak_rad_s2": float(np.max(np.abs(self.u_corr))),
        }


def bernstein_basis(s: ArrayLike, m: int) -> _F64:
    """phi_i(s) = s (1 - s) B_i^m(s), i = 0..m (eq. 18), shape (len(s), m + 1).

    B_i^m(s) = C(m, i) s^i (1 - s)^(m - i); phi_i(0) = phi_i(1) = 0.
    """
    if int(m) != m or m < 0:
        raise ShapingError(f"basis degree m must be an integer >= 0, got {m!r}")
    s = np.asarray(s, dtype=float).reshape(-1, 1)
    i = np.arange(m + 1)[None, :]
    return comb(m, i) * s ** (i + 1) * (1.0 - s) ** (m - i + 1)


def difference_matrix(N: int, order: int) -> _F64:
    """Forward-difference matrix D of ``order`` 1 or 2, shape (N - order, N).

    Plain differences without a 1/h factor, as in eq. 21: (D1 u)_k = u_{k+1} - u_k,
    (D2 u)_k = u_{k+2} - 2 u_{k+1} + u_k.
    """
    if order not in (1, 2) or N <= order:
        raise ShapingError(f"difference_matrix needs order 1 or 2 and N > order, got {N}, {order}")
    return np.diff(np.eye(N), n=order, axis=0)


def basis_integrals(m: int) -> _F64:
    """int_0^1 phi_i(s) ds = C(m, i) / (C(m + 2, i + 1) (m + 3)), i = 0..m [1]."""
    i = np.arange(m + 1)
    return comb(m, i) / (comb(m + 2, i + 1) * (m + 3))


def correction_polynomial(a: _F64, T: float) -> BPoly:
    """sum_i a_i phi_i(tau / T) as a BPoly in tau on [0, T] [s].

    s (1 - s) B_i^m(s) = C(m, i) / C(m + 2, i + 1) B_{i+1}^{m+2}(s): a degree
    m + 2 Bernstein polynomial whose end coefficients are zero.
    """
    m = a.size - 1
    i = np.arange(m + 1)
    b = np.zeros(m + 3)
    b[1:-1] = a * comb(m, i) / comb(m + 2, i + 1)
    return BPoly(b[:, None], [0.0, T])


def trapezoid_weights(t: _F64) -> _F64:
    """Trapezoid quadrature weights w_k on the grid ``t`` [s]: sum(w f) ~ integral of f.

    For a uniform step h: w = h (1/2, 1, ..., 1, 1/2) [s].
    """
    t = np.asarray(t, dtype=float)
    w = np.zeros_like(t)
    if t.size < 2:
        return w
    dt = np.diff(t)
    w[:-1] += dt / 2.0
    w[1:] += dt / 2.0
    return w


def propagate_piecewise_linear(A: _F64, B: _F64, x0: _F64, t: _F64, u: _F64) -> _F64:
    """Exact x(t[-1]) of x' = A x + B u, u linear between the samples.

    Parameters
    ----------
    A : ndarray, shape (n, n)
        System matrix [1/s].
    B : ndarray, shape (n,)
        Input vector.
    x0 : ndarray, shape (n,)
        State at ``t[0]``.
    t : ndarray, shape (N,)
        Strictly increasing sample times [s].
    u : ndarray, shape (N,)
        Input samples; the input is their piecewise-linear interpolant.

    Notes
    -----
    On a step of length h with u(s) = u_k + v s, the augmented state
    z = [x, u, v] obeys z' = M z with M = [[A, B, 0], [0, 0, 1], [0, 0, 0]],
    so expm(M h) maps [x_k, u_k, v] to [x_{k+1}, u_{k+1}, v] exactly. One
    exponential serves every step of the same length.
    """
    n = A.shape[0]
    M = np.zeros((n + 2, n + 2))
    M[:n, :n] = A
    M[:n, n] = B
    M[n, n + 1] = 1.0
    x = np.asarray(x0, dtype=float).copy()
    dts = np.diff(t)
    cache: dict[float, _F64] = {}
    for k, h in enumerate(dts):
        # Steps that agree to ~1e-12 relative share one exponential (uniform grids).
        key = float(np.round(h, 15))
        E = cache.get(key)
        if E is None:
            E = scipy.linalg.expm(M * h)
            cache[key] = E
        v = (u[k + 1] - u[k]) / h
        x = E[:n, :n] @ x + E[:n, n] * u[k] + E[:n, n + 1] * v
    return x


def gauss_legendre(T: float, n: int) -> tuple[_F64, _F64]:
    """Gauss-Legendre nodes [s] and weights [s] of ``n`` points on [0, T]."""
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * T * (x + 1.0), 0.5 * T * w


def solve_kkt(
    Q: _F64, C: _F64, d: _F64, *, max_condition: float = MAX_KKT_CONDITION
) -> tuple[_F64, _F64, float]:
    """Minimise a^T Q a subject to C a = d via the KKT system of eq. 25.

    Parameters
    ----------
    Q : ndarray, shape (p, p)
        Symmetric positive definite cost matrix.
    C : ndarray, shape (r, p)
        Constraint matrix, r <= p.
    d : ndarray, shape (r,)
        Right-hand side.
    max_condition : float
        Largest accepted condition number of the equilibrated KKT matrix.

    Returns
    -------
    a : ndarray, shape (p,)
        The minimiser.
    nu : ndarray, shape (r,)
        Lagrange multipliers: 2 Q a + C^T nu = 0.
    condition : float
        2-norm condition number of the equilibrated KKT matrix.

    Raises
    ------
    ShapingError
        Non-finite input, more constraints than unknowns, a cost that is not
        positive definite, or an ill-conditioned system.

    Notes
    -----
    The system [[2Q, C^T], [C, 0]] [a; nu] = [0; d] mixes scales (Q carries
    the lambdas, C carries gamma_in T^2), so its raw condition number says
    little. It is solved after the symmetric diagonal scaling
    a = S_a a~ (S_a = diag(2Q)^-1/2) and constraint rows scaled to unit norm
    (C~ = R C S_a), which leaves the solution unchanged and makes the
    condition number a statement about the problem, not its units.
    """
    p = Q.shape[0]
    r = C.shape[0]
    if not (np.all(np.isfinite(Q)) and np.all(np.isfinite(C)) and np.all(np.isfinite(d))):
        raise ShapingError("KKT system has non-finite entries (NaN or inf in the model or input)")
    if r > p:
        raise ShapingError(
            f"{r} constraints but only {p} basis coefficients: the KKT system is singular; "
            f"raise the basis degree m to at least {r - 1}"
        )
    diag = 2.0 * np.diag(Q)
    if np.any(diag <= 0.0):
        raise ShapingError(
            "the cost matrix Q is not positive definite (all lambdas zero?): the KKT system "
            "is singular; set lambda_0 > 0"
        )
    s_a = 1.0 / np.sqrt(diag)
    Cs = C * s_a[None, :]
    row = np.linalg.norm(Cs, axis=1)
    if np.any(row == 0.0):
        raise ShapingError(
            "a constraint row is identically zero (the grid has no interior point "
            "where the basis is non-zero): the KKT system is singular; lengthen T"
        )
    r_s = 1.0 / row
    Cs = Cs * r_s[:, None]
    K = np.zeros((p + r, p + r))
    K[:p, :p] = 2.0 * Q * s_a[:, None] * s_a[None, :]
    K[:p, p:] = Cs.T
    K[p:, :p] = Cs
    rhs = np.concatenate([np.zeros(p), d * r_s])
    cond = float(np.linalg.cond(K))
    if not np.isfinite(cond) or cond > max_condition:
        raise ShapingError(
            f"the KKT system is ill-conditioned (condition number {cond:.3g} > "
            f"{max_condition:.3g}); lower the basis degree (shaping.m), lengthen T "
            "(shaping.t_end_s / period_multiple) or drop a terminal row (shaping.terminal)"
        )
    sol = scipy.linalg.solve(K, rhs, assume_a="sym")
    a = sol[:p] * s_a
    nu = sol[p:] * r_s
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(nu))):
        raise ShapingError("the KKT solve returned non-finite coefficients")
    return a, nu, cond
