"""A post-RSP wrist correction as a polynomial in normalised time.

The KKT design (:mod:`._kkt`) parametrises the wrist *acceleration* and solves
for the model's terminal state. A design that searches the correction against
a nonlinear simulator (the twin update, :mod:`flycast_analysis.iteration`) needs the
correction as a few coefficients with the joins built in instead:

    d theta_w(s) = c_0 (6 s^5 - 15 s^4 + 10 s^3) + s^3 (1 - s)^3 sum_k c_k B_k,m(s),
    s = (t - t_s) / T  in [0, 1],

with B_k,m the Bernstein polynomials of degree m. Angle, rate and
acceleration of the correction vanish at s = 0 (the cast before the RSP is
untouched and joined C^2) and its rate and acceleration vanish at s = 1 (the
arm ends at rest, C^2); c_0 is the free terminal shift of the wrist [rad].
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from math import comb

import numpy as np
from numpy.polynomial import Polynomial
from numpy.typing import NDArray

from ..errors import ShapingError
from ..sim import JointTrajectory, SampledTrajectory
from ._step import sample_on_grid

_F64 = NDArray[np.float64]

#: Column of the wrist in a joint trajectory (shoulder, elbow, wrist).
WRIST = 2


@dataclass(frozen=True)
class WristPolynomial:
    """The correction's shape: start t_s [s], length T [s], Bernstein degree m.

    ``n_coefficients`` = m + 2 (the terminal shift c_0 and c_0 ... c_m of the
    middle part), every coefficient in [rad].
    """

    t_s: float
    T_s: float
    degree: int = 8

    def __post_init__(self) -> None:
        if not (math.isfinite(self.t_s) and self.t_s >= 0):
            raise ShapingError(f"correction start t_s must be >= 0 s, got {self.t_s!r}")
        if not (math.isfinite(self.T_s) and self.T_s > 0):
            raise ShapingError(f"correction length T must be > 0 s, got {self.T_s!r}")
        if self.degree < 0:
            raise ShapingError(f"Bernstein degree must be >= 0, got {self.degree!r}")

    @property
    def n_coefficients(self) -> int:
        return self.degree + 2

    @property
    def t_end_s(self) -> float:
        return self.t_s + self.T_s

    def _polys(self) -> list[Polynomial]:
        s = Polynomial([0.0, 1.0])
        m = self.degree
        return [6 * s**5 - 15 * s**4 + 10 * s**3] + [
            s**3 * (1 - s) ** 3 * comb(m, k) * s**k * (1 - s) ** (m - k) for k in range(m + 1)
        ]

    def basis(self, t: _F64) -> tuple[_F64, _F64, _F64]:
        """Angle [rad], rate [rad/s] and acceleration [rad/s^2] per unit coefficient.

        Each is (len(t), n_coefficients); zero before t_s; after t_s + T the
        angle holds its end value and the rate and acceleration are zero.
        """
        t = np.asarray(t, dtype=np.float64)
        u = np.clip((t - self.t_s) / self.T_s, 0.0, 1.0)
        after_start = (t >= self.t_s)[:, None]
        inside = ((t >= self.t_s) & (t <= self.t_end_s))[:, None]
        polys = self._polys()
        T = self.T_s
        b0 = np.array([p(u) for p in polys]).T * after_start
        b1 = np.array([p.deriv(1)(u) / T for p in polys]).T * inside
        b2 = np.array([p.deriv(2)(u) / T**2 for p in polys]).T * inside
        return b0, b1, b2


class WristCorrector:
    """Applies :class:`WristPolynomial` corrections to one cast on a fixed grid.

    The grid runs from 0 to max(t_s + T, the cast's end) every ``dt_s`` [s];
    the cast's samples and the basis are computed once, so each call of
    :meth:`trajectory` is a few matrix-vector products.
    """

    def __init__(self, cast: JointTrajectory, shape: WristPolynomial, dt_s: float = 1e-3):
        self.shape = shape
        self.name = getattr(cast, "name", "cast")
        end = max(shape.t_end_s, float(cast.t_end_s))
        self.t: _F64 = np.asarray(np.arange(math.ceil(end / dt_s - 1e-9) + 1) * dt_s, np.float64)
        self._q, self._qd, self._qdd = sample_on_grid(cast, self.t)
        self._b0, self._b1, self._b2 = shape.basis(self.t)

    def trajectory(self, c: _F64, name: str | None = None) -> SampledTrajectory:
        """The cast with the correction ``c`` [rad] (n_coefficients) added to the wrist."""
        c = np.asarray(c, dtype=np.float64)
        if c.shape != (self.shape.n_coefficients,) or not np.all(np.isfinite(c)):
            raise ShapingError(
                f"wrist correction needs {self.shape.n_coefficients} finite coefficients, got {c!r}"
            )
        q, qd, qdd = self._q.copy(), self._qd.copy(), self._qdd.copy()
        q[:, WRIST] += self._b0 @ c
        qd[:, WRIST] += self._b1 @ c
        qdd[:, WRIST] += self._b2 @ c
        return SampledTrajectory(self.t, q, qd, qdd, name=name or f"{self.name}_wrist_poly")

    def cast_samples(self) -> tuple[_F64, _F64, _F64]:
        """The cast's angle [rad], rate [rad/s], acceleration [rad/s^2] on the grid, (N, 3) each."""
        return self._q.copy(), self._qd.copy(), self._qdd.copy()

    def basis(self) -> tuple[_F64, _F64, _F64]:
        """The correction's angle, rate and acceleration per unit coefficient on the grid (N, n)."""
        return self._b0, self._b1, self._b2

    def correction(self, c: _F64) -> tuple[_F64, _F64, _F64]:
        """The correction's angle [rad], rate [rad/s] and acceleration [rad/s^2] on the grid."""
        c = np.asarray(c, dtype=np.float64)
        return self._b0 @ c, self._b1 @ c, self._b2 @ c

    def peak_correction(self, c: _F64) -> tuple[float, float]:
        """Largest |angle| [rad] and |acceleration| [rad/s^2] of the correction ``c``."""
        return float(np.max(np.abs(self._b0 @ c))), float(np.max(np.abs(self._b2 @ c)))
