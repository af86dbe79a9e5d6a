"""The geometry a track is built from: checked take values, rigid-body axes, handle angles.

:func:`check_values` refuses implausible cells of a take,
:func:`rigid_body_axis` turns a rigid body's rotation columns into its local
+X direction (the handle axis), and :func:`handle_angles` gives the handle
axis direction in the 2-D frame, all for
:func:`flycast_analysis.analysis.extract_track`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import TrackError
from ..io import column_keys, column_values

#: Largest accepted |coordinate| of a tracked point [m]. Heuristic: capture
#: volumes are tens of metres, so a value beyond 10 km is a corrupt cell (and
#: squares of much larger values overflow float64 in the track geometry).
MAX_COORD_M = 1e4
#: Largest accepted |rotation value| of a rigid body: quaternion components
#: are <= 1 and Euler angles a few radians (heuristic bound, well above both).
MAX_ROTATION_VALUE = 1e3
_EULER = frozenset({"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"})


def check_values(
    values: NDArray[np.float64], t: NDArray[np.float64], what: str, limit: float, src: str
) -> None:
    """Refuse infinite values and |value| > ``limit`` (NaN = missing is fine)."""
    with np.errstate(invalid="ignore"):
        bad = np.isinf(values) | (np.abs(values) > limit)
    if bad.any():
        i, j = (int(k) for k in np.argwhere(bad)[0])
        v = values[i, j] if values.ndim == 2 else values[i]
        raise TrackError(
            f"{src}: {what} value {float(v)!r} at t = {t[i]:.4f} s is implausible "
            f"(|value| must be <= {limit:g}): a corrupt cell?"
        )


def rigid_body_axis(
    data: Any,
    name: str,
    rotation_type: str,
    t: NDArray[np.float64] | None = None,
    src: str = "<data>",
) -> tuple[NDArray, NDArray]:
    """Position (N,3) [m] and local +X direction (N,3) of a rigid body in world coordinates.

    ``data`` is a take (:class:`flycast_analysis.io.MotiveTake` or its DataFrame).
    With ``t`` given, implausible values raise :class:`TrackError` (``check_values``).
    """
    from scipy.spatial.transform import Rotation  # here: a take without rigid bodies never pays

    rot_cols = [
        c for c in column_keys(data) if c[0] == "Rigid Body" and c[1] == name and c[2] == "Rotation"
    ]
    axes = [c[3] for c in rot_cols]
    pos = _columns(data, [("Rigid Body", name, "Position", a) for a in "XYZ"])
    if t is not None:
        check_values(pos, t, f"rigid body {name!r} position [m]", MAX_COORD_M, src)
        rot = _columns(data, rot_cols)
        check_values(rot, t, f"rigid body {name!r} rotation", MAX_ROTATION_VALUE, src)
    if "W" in axes:
        q = _columns(data, [("Rigid Body", name, "Rotation", a) for a in "XYZW"])
        ok = np.all(np.isfinite(q), axis=1) & (np.linalg.norm(np.nan_to_num(q), axis=1) > 0)
        ax = np.full((q.shape[0], 3), np.nan)
        if ok.any():
            ax[ok] = Rotation.from_quat(q[ok]).apply([1.0, 0.0, 0.0])
    else:
        # Euler angles (the reader gives radians) in the file's order; intrinsic
        # rotations assumed (heuristic: Motive's Euler convention is unverified).
        order = rotation_type.upper() if rotation_type.upper() in _EULER else "XYZ"
        e = _columns(data, [("Rigid Body", name, "Rotation", a) for a in order])
        ok = np.all(np.isfinite(e), axis=1)
        ax = np.full((e.shape[0], 3), np.nan)
        if ok.any():
            ax[ok] = Rotation.from_euler(order, e[ok]).apply([1.0, 0.0, 0.0])
    ax[~np.all(np.isfinite(pos), axis=1)] = np.nan
    return pos, ax


def _columns(data: Any, keys: list[tuple[str, str, str, str]]) -> NDArray[np.float64]:
    """The columns ``keys`` of a take (KeyError naming the first absent one, as ``.loc`` did)."""
    values = column_values(data, keys)
    if values is None:
        have = set(column_keys(data))
        raise KeyError(next((k for k in keys if k not in have), keys))
    return values


def handle_angles(
    to2d: Any,
    rb: str,
    rb_ax: NDArray | None,
    pos: dict[str, NDArray],
    hm: tuple[str, ...],
) -> NDArray[np.float64]:
    """Handle axis direction in the 2-D frame (wrapped) [rad]."""
    if rb and rb_ax is not None:
        ax, ay = to2d(rb_ax)
    else:
        x0, y0 = to2d(pos[hm[0]])
        x1, y1 = to2d(pos[hm[1]])
        ax, ay = x1 - x0, y1 - y0
    return np.arctan2(ay, ax)
