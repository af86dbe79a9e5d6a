"""Classic input shapers as data (impulse amplitudes A_i and times t_i), and their use on a cast.

The registry (:data:`SHAPERS`) is data in the style of Klipper's
``shaper_defs``: each shaper is a function of (f_n [Hz], zeta [1]) that returns
``(A, T)``, the impulse amplitudes [1] (summing to 1) and times [s] (first at
0). Convolving a command with the impulse train delays and blends it so that a
second-order mode at (f_n, zeta) is left without residual vibration (f_n the
undamped natural frequency, T_d = 1 / (f_n sqrt(1 - zeta^2)) the damped period):

* ZV (Singer & Seering 1990): K = exp(-zeta pi / sqrt(1 - zeta^2)),
  A = [1, K] / (1 + K), t = [0, T_d / 2]; zero residual at the design frequency.
* ZVD: A = [1, 2K, K^2] / (1 + K)^2, t = [0, T_d / 2, T_d]; also zero
  derivative with respect to the frequency.
* EI (extra-insensitive, Singhose, Seering & Singer 1994), tolerable residual
  V = 5 %: undamped A = [(1 + V) / 4, (1 - V) / 2, (1 + V) / 4], t = [0, T_d / 2, T_d];
  for zeta > 0 the published curve fit of amplitudes and middle time.

:func:`convolve_cast` convolves the whole commanded cast (every joint) with a
shaper: the cast gets longer by the shaper's duration, and its early part is
changed too (the price the robustness study's ``cast_cost`` reports).

References
----------
N. C. Singer and W. P. Seering, ASME J. Dyn. Sys. Meas. Control 112(1), 76-82, 1990.
W. Singhose, W. Seering and N. Singer, "Residual vibration reduction using
vector diagrams to generate shaped inputs", ASME J. Mech. Des. 116(2), 654-659, 1994.
W. Singhose, S. Derezinski and N. Singer, "Extra-insensitive input shapers for
controlling flexible spacecraft", J. Guid. Control Dyn. 19(2), 385-391, 1996.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from ..errors import ShapingError
from ..sim import JointTrajectory, SampledTrajectory

_F64 = NDArray[np.float64]
Shaper = tuple[_F64, _F64]

#: Tolerable residual vibration of the EI shaper [1] (5 %).
EI_V = 0.05


def _damped_period(f_n: float, z: float) -> tuple[float, float]:
    """(K = exp(-zeta pi / sqrt(1 - zeta^2)) [1], damped period T_d [s]) of the mode."""
    c = math.sqrt(1.0 - z * z)
    return math.exp(-z * math.pi / c), 1.0 / (f_n * c)


def _zv(f_n: float, z: float) -> Shaper:
    K, td = _damped_period(f_n, z)
    return np.array([1.0, K]) / (1.0 + K), np.array([0.0, 0.5 * td])


def _zvd(f_n: float, z: float) -> Shaper:
    K, td = _damped_period(f_n, z)
    return np.array([1.0, 2.0 * K, K * K]) / (1.0 + K) ** 2, np.array([0.0, 0.5 * td, td])


def _ei(f_n: float, z: float) -> Shaper:
    # The damped EI shaper's curve fit in zeta and the tolerance V (Singhose,
    # Derezinski & Singer 1996, Table 1); at zeta = 0 it is [1+V, 2(1-V), 1+V]/4.
    _, td = _damped_period(f_n, z)
    v = EI_V
    a1 = 0.24968 + 0.24961 * v + (0.80008 + 1.23328 * v) * z + (0.49599 + 3.17316 * v) * z**2
    a3 = 0.25149 + 0.21474 * v + (-0.83249 + 1.41498 * v) * z + (0.85181 - 4.90094 * v) * z**2
    t2 = (
        0.49990
        + (0.46159 * v + 8.57843 * v**2) * z
        + (4.26169 * v - 108.644 * v**2) * z**2
        + (1.75601 * v + 336.989 * v**2) * z**3
    )
    return np.array([a1, 1.0 - a1 - a3, a3]), np.array([0.0, t2 * td, td])


#: name -> (f_n [Hz], zeta [1]) -> (amplitudes [1], times [s])
SHAPERS: dict[str, Callable[[float, float], Shaper]] = {"zv": _zv, "zvd": _zvd, "ei": _ei}


def shaper(name: str, f_n_hz: float, zeta: float) -> Shaper:
    """(A, t) of shaper ``name`` tuned to a mode of natural frequency f_n [Hz] and damping zeta."""
    if name not in SHAPERS:
        raise ShapingError(f"unknown input shaper {name!r} (known: {', '.join(SHAPERS)})")
    if not (math.isfinite(f_n_hz) and f_n_hz > 0 and math.isfinite(zeta) and 0 <= zeta < 1):
        raise ShapingError(f"shaper needs f_n > 0 and 0 <= zeta < 1, got {f_n_hz!r}, {zeta!r}")
    return SHAPERS[name](float(f_n_hz), float(zeta))


def residual_ratio(A: _F64, t: _F64, f_n_hz: float, zeta: float) -> float:
    """Residual vibration of the impulse train on a mode (f_n [Hz], zeta), relative to one impulse.

    V = |sum_i A_i e^{-zeta omega_n (t_N - t_i)} e^{j omega_d t_i}| (Singer & Seering 1990).
    """
    wn = 2 * math.pi * f_n_hz
    wd = wn * math.sqrt(1 - zeta * zeta)
    tn = float(t[-1])
    s = np.sum(A * np.exp(zeta * wn * (t - tn)) * np.exp(1j * wd * t))
    return float(abs(s))


def convolve_cast(
    cast: JointTrajectory, A: _F64, t_imp: _F64, dt_s: float, name: str | None = None
) -> SampledTrajectory:
    """The cast convolved with the impulse train: q_s(t) = sum_i A_i q(t - t_i), every joint.

    Before t_i the cast is at its start (q(t < 0) = q(0), rates 0); after its
    end it holds. Sampled every ``dt_s`` [s] up to t_end + t_N.
    """
    t_end = float(cast.t_end_s) + float(t_imp[-1])
    k = math.ceil(t_end / dt_s - 1e-9)
    t: _F64 = np.asarray(np.arange(k + 1) * dt_s, dtype=np.float64)
    q = np.zeros((t.size, 3))
    qd = np.zeros_like(q)
    qdd = np.zeros_like(q)
    for a, ti in zip(A, t_imp, strict=True):
        tau = t - ti
        qi, qdi, qddi = cast.evaluate(np.clip(tau, 0.0, None))
        before = tau < 0
        qdi[before] = 0.0
        qddi[before] = 0.0
        q += a * qi
        qd += a * qdi
        qdd += a * qddi
    return SampledTrajectory(t, q, qd, qdd, name=name or f"{cast.name}_shaped")
