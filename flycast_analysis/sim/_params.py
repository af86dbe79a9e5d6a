"""Rod parameters of the planar link-chain model (section 3, Table 1)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._validate import require_keys
from ..errors import ConfigError

_ROD_KEYS = (
    "length_mm",
    "com_from_base_mm",
    "stiffness_Nm_per_rad",
    "damping_Nms_per_rad",
    "mass_g",
    "inertia_kgm2",
    "gravity_m_s2",
)


@dataclass(frozen=True)
class RodParams:
    """The elastic rod as n rigid links joined by rotational springs and dampers.

    Link 1 is the handle (base link), carried rigidly by the hand; link n ends
    at the tip J_n. Joint J_i (i = 1 ... n-1) joins links i and i+1; its spring
    and damper act on the relative angle theta_{i+1} - theta_i (rest angle 0).

    Attributes
    ----------
    length : ndarray, shape (n,)
        l_i, distance J_{i-1} to J_i [m].
    com_from_base : ndarray, shape (n,)
        l_i^L, distance J_{i-1} to the centre of mass G_i [m].
    stiffness : ndarray, shape (n-1,)
        k_i of joint J_i [N·m/rad].
    damping : ndarray, shape (n-1,)
        c_i of joint J_i [N·m·s/rad].
    mass : ndarray, shape (n,)
        m_i [kg].
    inertia : ndarray, shape (n,)
        I_i about G_i [kg·m²].
    gravity : float
        g, acting along -y [m/s²].
    """

    length: NDArray[np.float64]
    com_from_base: NDArray[np.float64]
    stiffness: NDArray[np.float64]
    damping: NDArray[np.float64]
    mass: NDArray[np.float64]
    inertia: NDArray[np.float64]
    gravity: float = 9.80665

    @property
    def n_links(self) -> int:
        """Number of links n."""
        return int(self.length.size)

    @property
    def com_to_tip(self) -> NDArray[np.float64]:
        """l_i^R = l_i - l_i^L, distance G_i to J_i [m]."""
        return self.length - self.com_from_base

    @property
    def total_length(self) -> float:
        """Straight-rod length J_0 to J_n [m]."""
        return float(self.length.sum())

    def with_damping_scale(self, scale: float) -> RodParams:
        """A copy with every damper multiplied by ``scale`` (0 turns damping off)."""
        return RodParams(
            self.length,
            self.com_from_base,
            self.stiffness,
            self.damping * float(scale),
            self.mass,
            self.inertia,
            self.gravity,
        )

    @classmethod
    def from_config(cls, rod: Mapping[str, Any], key: str = "rod") -> RodParams:
        """Build and validate from the ``rod`` config section (mm, g, as in the YAML).

        Raises
        ------
        ConfigError
            A key is missing or unknown, lists have mismatched lengths, or a
            length, mass or inertia is not positive, or a stiffness or damping
            is negative. The message names the dotted key and the bad value.
        """
        require_keys(rod, _ROD_KEYS, key)

        def arr(name: str) -> NDArray[np.float64]:
            value = rod[name]
            if not isinstance(value, list | tuple) or not value:
                raise ConfigError(
                    f"{key}.{name} must be a non-empty list of numbers, got {value!r}"
                )
            try:
                out = np.asarray(value, dtype=np.float64)
            except (TypeError, ValueError):
                raise ConfigError(
                    f"{key}.{name} must be a list of numbers, got {value!r}"
                ) from None
            if out.ndim != 1 or not np.all(np.isfinite(out)):
                raise ConfigError(f"{key}.{name} must be a list of finite numbers, got {value!r}")
            return out

        length = arr("length_mm") * 1e-3
        n = length.size
        if n < 2:
            raise ConfigError(f"{key}.length_mm needs at least 2 links, got {rod['length_mm']!r}")
        per_link = {"com_from_base_mm": n, "mass_g": n, "inertia_kgm2": n}
        per_joint = {"stiffness_Nm_per_rad": n - 1, "damping_Nms_per_rad": n - 1}
        arrays = {}
        for name, size in {**per_link, **per_joint}.items():
            a = arr(name)
            if a.size != size:
                what = "links" if name in per_link else "joints (links - 1)"
                raise ConfigError(
                    f"{key}.{name} has {a.size} values but the rod has {size} {what} "
                    f"(from {key}.length_mm), got {rod[name]!r}"
                )
            arrays[name] = a
        for name, a in (
            ("length_mm", length),
            ("mass_g", arrays["mass_g"]),
            ("inertia_kgm2", arrays["inertia_kgm2"]),
        ):
            bad = np.flatnonzero(a <= 0)
            if bad.size:
                raise ConfigError(f"{key}.{name}[{bad[0]}] must be > 0, got {rod[name][bad[0]]!r}")
        for name in per_joint:
            bad = np.flatnonzero(arrays[name] < 0)
            if bad.size:
                raise ConfigError(f"{key}.{name}[{bad[0]}] must be >= 0, got {rod[name][bad[0]]!r}")
        com = arrays["com_from_base_mm"] * 1e-3
        bad = np.flatnonzero((com < 0) | (com > length))
        if bad.size:
            i = bad[0]
            raise ConfigError(
                f"{key}.com_from_base_mm[{i}] must lie within the link (0 to "
                f"{rod['length_mm'][i]!r} mm), got {rod['com_from_base_mm'][i]!r}"
            )
        g = rod["gravity_m_s2"]
        if not isinstance(g, int | float) or isinstance(g, bool) or not g >= 0:
            raise ConfigError(f"{key}.gravity_m_s2 must be a number >= 0, got {g!r}")
        return cls(
            length=length,
            com_from_base=com,
            stiffness=arrays["stiffness_Nm_per_rad"].copy(),
            damping=arrays["damping_Nms_per_rad"].copy(),
            mass=arrays["mass_g"] * 1e-3,
            inertia=arrays["inertia_kgm2"].copy(),
            gravity=float(g),
        )
