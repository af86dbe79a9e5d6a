"""The one second-order model of the rod tip: identified here, consumed by the shaping.

:class:`SecondOrderModel` is eq. 10 of the paper,
delta'' + 2 zeta omega_n delta' + omega_n^2 delta = gamma_in u,
with delta the tip deflection angle [rad] and u the wrist acceleration
[rad/s^2]. Identification (:func:`flycast_analysis.analysis.fit_second_order`)
measures omega_n and zeta from the free ringing after the RSP and returns them
in a :class:`~flycast_analysis.analysis.SecondOrderFit` with their standard
errors; :meth:`SecondOrderFit.model` gives the model with the input gain
gamma_in, which a free response cannot identify (a designer's value,
``shaping.gamma_in``). :mod:`flycast_analysis.shaping` designs its
correction on this type.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import ShapingError


@dataclass(frozen=True)
class SecondOrderModel:
    """The identified rod-tip model of eq. 10.

    Attributes
    ----------
    omega_n_rad_s : float
        Natural frequency omega_n [rad/s], > 0.
    zeta : float
        Damping ratio [1], 0 <= zeta < 1 (the paper's range; the kernels of
        eqs. 16-17 need an underdamped model).
    gamma_in : float
        Input gain [1]: delta'' [rad/s^2] per wrist acceleration u [rad/s^2].
    """

    omega_n_rad_s: float
    zeta: float
    gamma_in: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.omega_n_rad_s) and self.omega_n_rad_s > 0):
            raise ShapingError(f"omega_n_rad_s must be finite and > 0, got {self.omega_n_rad_s!r}")
        if not (math.isfinite(self.zeta) and 0.0 <= self.zeta < 1.0):
            raise ShapingError(f"zeta must be in [0, 1), got {self.zeta!r}")
        if not (math.isfinite(self.gamma_in) and self.gamma_in != 0.0):
            raise ShapingError(f"gamma_in must be finite and non-zero, got {self.gamma_in!r}")

    @property
    def alpha_1_s(self) -> float:
        """Decay rate alpha = zeta omega_n [1/s]."""
        return self.zeta * self.omega_n_rad_s

    @property
    def omega_d_rad_s(self) -> float:
        """Damped natural frequency omega_d = omega_n sqrt(1 - zeta^2) [rad/s]."""
        return self.omega_n_rad_s * math.sqrt(1.0 - self.zeta**2)

    def to_dict(self) -> dict[str, float]:
        """The three parameters by name."""
        return {"omega_n_rad_s": self.omega_n_rad_s, "zeta": self.zeta, "gamma_in": self.gamma_in}


__all__ = ["SecondOrderModel"]
