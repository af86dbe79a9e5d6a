"""The planar 3-DOF casting arm (shoulder, elbow, wrist) that carries the rod handle.

The arm moves in the casting plane (the x-y plane of the cast frame, y up).
The shoulder is the origin of the cast frame; the upper arm runs from the
shoulder to the elbow, the forearm from the elbow to the wrist, and the hand
*is* the rod's base link (link 1 of the rod, of length ``rod.length[0]``): the
wrist is the rod joint J0 (the handle's butt end) and the hand angle is the
handle angle theta_1. The arm is driven kinematically (its angles are
prescribed); it has no dynamics of its own.

Two readings of the arm angles (theta_s, theta_e, theta_w)
----------------------------------------------------------
``absolute`` (the default)
    Each angle is the angle of its link (upper arm, forearm, hand) from the
    horizontal +x axis, counter-clockwise positive [rad]. The handle angle is
    theta_w.
``relative``
    Joint angles: theta_s is the upper arm from +x, theta_e the forearm
    relative to the upper arm, theta_w the hand relative to the forearm. The
    handle angle is theta_s + theta_e + theta_w.

Why absolute is the default: the paper (section 2) calls the angles "the
rotation angle of each link" and gives, in section 6.1, theta(0) = [10, 60, 95]
deg with theta_scale = [20, 30, 35] deg. Read as absolute link angles these put
the rod handle at 95 deg (just past vertical) at the start and 130 deg at the
end of the cast, which is a casting stroke. Read as relative joint angles they
put the handle at 10 + 60 + 95 = 165 deg at the start and 30 + 90 + 130 = 250
deg (pointing down, behind and below the hand) at the end, which no caster
does. The relative reading is kept behind the switch for robot controllers
that command joint angles.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import require_choice, require_keys, require_positive
from ..errors import ConfigError, TrajectoryError

AngleReading = Literal["absolute", "relative"]
ANGLE_READINGS: tuple[str, ...] = ("absolute", "relative")

_ARM_KEYS = ("upper_arm_length_m", "forearm_length_m", "angle_reading", "shoulder_height_m")


@dataclass(frozen=True)
class ArmParams:
    """Geometry of the planar casting arm.

    Attributes
    ----------
    upper_arm_length : float
        Shoulder to elbow [m].
    forearm_length : float
        Elbow to wrist (the rod joint J0) [m].
    angle_reading : {"absolute", "relative"}
        How the commanded angles (theta_s, theta_e, theta_w) are read (see the
        module docstring).
    shoulder_height : float
        Height of the shoulder above the floor [m]. The dynamics do not use it
        (gravity is uniform); it only places a synthetic take in the room.
    """

    upper_arm_length: float = 0.30
    forearm_length: float = 0.25
    angle_reading: AngleReading = "absolute"
    shoulder_height: float = 1.40

    def __post_init__(self) -> None:
        require_positive(self.upper_arm_length, "upper_arm_length")
        require_positive(self.forearm_length, "forearm_length")
        require_positive(self.shoulder_height, "shoulder_height", allow_zero=True)
        require_choice(self.angle_reading, "angle_reading", ANGLE_READINGS)

    @classmethod
    def from_config(cls, arm: Mapping[str, Any], key: str = "arm") -> ArmParams:
        """Build and validate from the ``arm`` config section.

        Raises
        ------
        ConfigError
            A key is unknown or missing, a length is not > 0, the shoulder
            height is negative, or ``angle_reading`` is not ``absolute`` or
            ``relative``; the message names the dotted key and the bad value.
        """
        require_keys(arm, _ARM_KEYS, key)
        upper = require_positive(arm["upper_arm_length_m"], f"{key}.upper_arm_length_m")
        fore = require_positive(arm["forearm_length_m"], f"{key}.forearm_length_m")
        height = require_positive(
            arm["shoulder_height_m"], f"{key}.shoulder_height_m", allow_zero=True
        )
        reading = require_choice(arm["angle_reading"], f"{key}.angle_reading", ANGLE_READINGS)
        return cls(upper, fore, reading, height)  # type: ignore[arg-type]

    def to_dict(self) -> dict[str, Any]:
        """JSON-able plain types (SI units; the keys say the unit)."""
        return {
            "upper_arm_length_m": float(self.upper_arm_length),
            "forearm_length_m": float(self.forearm_length),
            "angle_reading": str(self.angle_reading),
            "shoulder_height_m": float(self.shoulder_height),
        }


@dataclass(frozen=True)
class HandKinematics:
    """Arm link angles and the elbow and wrist motion, from :func:`hand_kinematics`.

    Every array has the leading shape ``S`` of the input angles.

    Attributes
    ----------
    link_angle, link_rate, link_acc : ndarray, shape S + (3,)
        Absolute angles of upper arm, forearm and hand (= rod handle) from +x
        [rad], their rates [rad/s] and accelerations [rad/s²].
    elbow_pos, elbow_vel, elbow_acc : ndarray, shape S + (2,)
        Elbow (x, y) [m], velocity [m/s], acceleration [m/s²].
    wrist_pos, wrist_vel, wrist_acc : ndarray, shape S + (2,)
        Wrist = rod joint J0 (x, y) [m], velocity [m/s], acceleration [m/s²].
    """

    link_angle: NDArray[np.float64]
    link_rate: NDArray[np.float64]
    link_acc: NDArray[np.float64]
    elbow_pos: NDArray[np.float64]
    elbow_vel: NDArray[np.float64]
    elbow_acc: NDArray[np.float64]
    wrist_pos: NDArray[np.float64]
    wrist_vel: NDArray[np.float64]
    wrist_acc: NDArray[np.float64]

    @property
    def handle_angle(self) -> NDArray[np.float64]:
        """Rod handle angle theta_1 [rad] (= hand link angle)."""
        return self.link_angle[..., 2]

    @property
    def handle_rate(self) -> NDArray[np.float64]:
        """Handle angular rate [rad/s]."""
        return self.link_rate[..., 2]

    @property
    def handle_acc(self) -> NDArray[np.float64]:
        """Handle angular acceleration [rad/s²]."""
        return self.link_acc[..., 2]


def to_link_angles(reading: AngleReading, q: NDArray[np.float64]) -> NDArray[np.float64]:
    """Absolute link angles from commanded angles in ``reading`` (also for rates, accelerations).

    The map is linear (a cumulative sum for ``relative``), so the same call
    converts angles [rad], rates [rad/s] and accelerations [rad/s²].
    """
    if reading == "absolute":
        return np.array(q, dtype=np.float64, copy=True)
    if reading == "relative":
        return np.cumsum(q, axis=-1, dtype=np.float64)
    raise ConfigError(f"angle_reading must be one of {', '.join(ANGLE_READINGS)}, got {reading!r}")


def from_link_angles(reading: AngleReading, phi: NDArray[np.float64]) -> NDArray[np.float64]:
    """Inverse of :func:`to_link_angles`: commanded angles from absolute link angles."""
    phi = np.asarray(phi, dtype=np.float64)
    if reading == "absolute":
        return phi.copy()
    if reading == "relative":
        return np.diff(phi, axis=-1, prepend=0.0)
    raise ConfigError(f"angle_reading must be one of {', '.join(ANGLE_READINGS)}, got {reading!r}")


def _as_q(name: str, a: ArrayLike) -> NDArray[np.float64]:
    out = np.asarray(a, dtype=np.float64)
    if out.ndim == 0 or out.shape[-1] != 3:
        raise TrajectoryError(f"{name} must have a last axis of 3 (s, e, w), got shape {out.shape}")
    return out


def hand_kinematics(arm: ArmParams, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> HandKinematics:
    """Forward kinematics of the arm, with exact first and second time derivatives.

    Parameters
    ----------
    arm : ArmParams
        Geometry and angle reading.
    q : array_like, shape (..., 3)
        Commanded (theta_s, theta_e, theta_w) in ``arm.angle_reading`` [rad].
    qd : array_like, shape (..., 3)
        Their rates [rad/s].
    qdd : array_like, shape (..., 3)
        Their accelerations [rad/s²].

    Returns
    -------
    HandKinematics
        Absolute link angles, rates and accelerations; elbow and wrist (J0)
        positions [m], velocities [m/s] and accelerations [m/s²].

    Raises
    ------
    TrajectoryError
        The arrays do not end in an axis of 3 or do not share a shape.

    Notes
    -----
    With absolute link angles phi_u (upper arm), phi_f (forearm), the elbow is
    E = L_u (cos phi_u, sin phi_u) and the wrist W = E + L_f (cos phi_f, sin phi_f).
    For a link of length L at angle phi, the end moves at
    L phi' (-sin phi, cos phi) and accelerates at
    L phi'' (-sin phi, cos phi) - L phi'^2 (cos phi, sin phi)
    (tangential plus centripetal). These closed forms are used; nothing is
    finite-differenced.
    """
    q_a, qd_a, qdd_a = _as_q("q", q), _as_q("qd", qd), _as_q("qdd", qdd)
    if not (q_a.shape == qd_a.shape == qdd_a.shape):
        raise TrajectoryError(
            f"q, qd, qdd must share a shape, got {q_a.shape}, {qd_a.shape}, {qdd_a.shape}"
        )
    phi = to_link_angles(arm.angle_reading, q_a)
    phid = to_link_angles(arm.angle_reading, qd_a)
    phidd = to_link_angles(arm.angle_reading, qdd_a)

    def link_end(length: float, j: int) -> tuple[NDArray, NDArray, NDArray]:
        c, s = np.cos(phi[..., j]), np.sin(phi[..., j])
        w, a = phid[..., j], phidd[..., j]
        pos = length * np.stack([c, s], axis=-1)
        vel = length * np.stack([-s * w, c * w], axis=-1)
        acc = length * np.stack([-s * a - c * w * w, c * a - s * w * w], axis=-1)
        return pos, vel, acc

    e_pos, e_vel, e_acc = link_end(arm.upper_arm_length, 0)
    f_pos, f_vel, f_acc = link_end(arm.forearm_length, 1)
    return HandKinematics(
        link_angle=phi,
        link_rate=phid,
        link_acc=phidd,
        elbow_pos=e_pos,
        elbow_vel=e_vel,
        elbow_acc=e_acc,
        wrist_pos=e_pos + f_pos,
        wrist_vel=e_vel + f_vel,
        wrist_acc=e_acc + f_acc,
    )
