"""Where the synthetic markers are: rod stations and the handle pose, in the cast frame.

Helpers of :mod:`flycast_analysis.io`: they read the simulation
columns (convention of :mod:`flycast_analysis.sim`), place markers at
stations along the rod (joints, the tip, or fractions of the rod length),
and give the handle's orientation as quaternions (scalar-last x, y, z, w,
Hamilton convention, active body-to-world rotation).
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from ..errors import ConfigError, SimulationError


def parse_stations(spec: str | Sequence[str | float] | None) -> tuple[str | float, ...] | None:
    """Parse rod stations written ``"J0,J1,0.5,tip"`` (or a list; ``None`` = default).

    Parameters
    ----------
    spec : str, sequence or None
        Comma-separated text or a list of items: ``Jk`` (joint k, case-free),
        ``tip`` (the last joint Jn), or a number f = fraction of the straight
        rod length from J0, measured along the links [-].

    Returns
    -------
    tuple or None
        ``"Jk"`` strings, ``"tip"`` and floats, in the given order; ``None``
        if ``spec`` is ``None`` (the caller's default).

    Raises
    ------
    ConfigError
        An item is none of these; the message quotes it.
    """
    if spec is None:
        return None
    items: list[Any] = spec.split(",") if isinstance(spec, str) else list(spec)
    out: list[str | float] = []
    for raw in items:
        s = str(raw).strip()
        if not s:
            continue
        if re.fullmatch(r"(?i)J\d+|tip", s):
            out.append(f"J{int(s[1:])}" if s[0] in "jJ" else "tip")
            continue
        try:
            out.append(float(s))
        except ValueError:
            raise ConfigError(
                f"station {s!r} is neither Jk, tip nor a fraction of the rod length"
            ) from None
    return tuple(out)


def n_links(sim: pd.DataFrame) -> int:
    """Number of links n of a simulation frame (joint columns x_J0 ... x_Jn)."""
    n = 0
    while f"x_J{n + 1}" in sim.columns and f"y_J{n + 1}" in sim.columns:
        n += 1
    if n == 0 or "x_J0" not in sim.columns:
        raise SimulationError("simulation frame has no joint columns x_J0, y_J0, x_J1, ...")
    return n


def sim_column(sim: pd.DataFrame, name: str) -> NDArray[np.float64]:
    """Column ``name`` as float64; SimulationError if it is missing or non-finite."""
    if name not in sim.columns:
        raise SimulationError(f"simulation frame has no column {name!r}")
    v = sim[name].to_numpy(dtype=np.float64)
    if not np.all(np.isfinite(v)):
        raise SimulationError(f"simulation column {name!r} has non-finite values")
    return v


def station_name(st: str | float) -> str:
    """Marker name of a station: ``Rod:J2``, ``Rod:Tip``, ``Rod:S050`` (f = 0.5), ``Rod:S012p5``."""
    if isinstance(st, str):
        return "Rod:Tip" if st == "tip" else f"Rod:{st}"
    pct = st * 100.0
    if abs(pct - round(pct)) < 1e-9:
        return f"Rod:S{round(pct):03d}"
    return "Rod:S" + f"{pct:05.1f}".replace(".", "p")


def joints_of(sim: pd.DataFrame) -> NDArray[np.float64]:
    """Cast-frame joints J0 ... Jn [m] at the simulation steps, shape (n+1, T, 2)."""
    n = n_links(sim)
    return np.stack(
        [
            np.stack([sim_column(sim, f"x_J{i}"), sim_column(sim, f"y_J{i}")], axis=1)
            for i in range(n + 1)
        ]
    )


def rod_points(
    sim: pd.DataFrame, stations: Sequence[str | float]
) -> dict[str, NDArray[np.float64]]:
    """Cast-frame (x, y) [m] of each station at the simulation steps, shape (T, 2)."""
    joints = joints_of(sim)
    n = joints.shape[0] - 1
    # Links are rigid: their lengths are constant, so the first step gives them.
    lengths = np.linalg.norm(joints[1:, 0] - joints[:-1, 0], axis=1)
    arc = np.concatenate([[0.0], np.cumsum(lengths)])
    out: dict[str, NDArray[np.float64]] = {}
    for st in stations:
        name = station_name(st)
        if name in out:
            raise ConfigError(f"export.stations: station {st!r} given twice ({name})")
        if isinstance(st, str):
            k = n if st == "tip" else int(st[1:])
            if k > n:
                raise ConfigError(f"export.stations: {st} does not exist (the rod has J0...J{n})")
            out[name] = joints[k]
            continue
        if not 0.0 <= st <= 1.0:
            raise ConfigError(f"export.stations: fraction {st} is outside [0, 1]")
        s = st * arc[-1]
        i = min(int(np.searchsorted(arc, s, side="right")) - 1, n - 1)
        f = (s - arc[i]) / lengths[i]
        out[name] = (1.0 - f) * joints[i] + f * joints[i + 1]
    return out


def handle_quaternion(theta: NDArray[np.float64], yaw: float) -> NDArray[np.float64]:
    """Quaternions (x, y, z, w) of ``R_y(yaw) @ R_z(theta)``, shape (T, 4).

    Parameters
    ----------
    theta : ndarray, shape (T,)
        Handle angle in the casting plane, from cast +x, counter-clockwise [rad].
    yaw : float
        Yaw of the casting plane about world +Y [rad].

    Notes
    -----
    ``q = q_y(yaw) ⊗ q_z(theta)`` with ``q_y = (0, sin(yaw/2), 0, cos(yaw/2))``
    and ``q_z = (0, 0, sin(theta/2), cos(theta/2))``: the body's +X (along the
    handle) maps to ``R_y(yaw) @ (cos theta, sin theta, 0)`` in the world.
    """
    sy, cy = math.sin(yaw / 2.0), math.cos(yaw / 2.0)
    sz, cz = np.sin(theta / 2.0), np.cos(theta / 2.0)
    return np.stack([sy * sz, sy * cz, cy * sz, cy * cz], axis=1)


def quat_mul(p: NDArray[np.float64], q: NDArray[np.float64]) -> NDArray[np.float64]:
    """Hamilton product p ⊗ q of scalar-last quaternions, row by row."""
    pv, pw = p[:, :3], p[:, 3:]
    qv, qw = q[:, :3], q[:, 3:]
    v = pw * qv + qw * pv + np.cross(pv, qv)
    w = pw * qw - np.sum(pv * qv, axis=1, keepdims=True)
    return np.concatenate([v, w], axis=1)


def quat_from_rotvec(r: NDArray[np.float64]) -> NDArray[np.float64]:
    """Quaternions (x, y, z, w) of rotation vectors ``r`` [rad], shape (T, 3) -> (T, 4)."""
    ang = np.linalg.norm(r, axis=1, keepdims=True)
    # sin(a/2)/a -> 1/2 as a -> 0; the series avoids 0/0 for zero noise.
    k = np.where(ang > 1e-8, np.sin(ang / 2.0) / np.where(ang > 0, ang, 1.0), 0.5 - ang**2 / 48.0)
    return np.concatenate([r * k, np.cos(ang / 2.0)], axis=1)
