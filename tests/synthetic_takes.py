"""Synthetic Motive takes for the analysis-core tests (tracks, analysis, CLI).

A plain helper module (not a conftest): ``from synthetic_takes import make_rod, make_take``.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pandas as pd
from scipy.spatial.transform import Rotation

FS = 120.0
LINKS = (0.328, 1.0, 1.33)  # J0-J1 (the handle), J1-J2, J2-tip [m]


def unit(a):
    return np.column_stack([np.cos(a), np.sin(a)])


def make_rod(t, theta, bend, *, butt=(0.45, 1.6), names=("Rod:J0", "Rod:J1", "Rod:J2", "Rod:Tip")):
    """Cast-frame marker positions (N, 2) [m] of a 3-link rod.

    The handle J0->J1 points along ``theta``; link 2 turns by bend/2 and link 3
    by bend, so the rod is straight (chord = handle) exactly where bend = 0 and
    the bend angle chord - handle has the sign of ``bend``.
    """
    j0 = np.tile(np.asarray(butt, dtype=float), (t.size, 1))
    j1 = j0 + LINKS[0] * unit(theta)
    j2 = j1 + LINKS[1] * unit(theta + 0.5 * bend)
    tip = j2 + LINKS[2] * unit(theta + bend)
    return dict(zip(names, (j0, j1, j2, tip), strict=True))


def make_take(
    t,
    pos2d,
    *,
    yaw_deg=30.0,
    origin=(0.0, 0.0, 0.0),
    noise_m=1e-4,
    seed=0,
    gaps=None,
    shoulder=(0.0, 1.5),
    rigid_body_theta=None,
    path="synthetic.csv",
):
    """A take DataFrame like read_motive_csv's (Y up, metres) and a minimal meta.

    world = origin + (x cos yaw, y, -x sin yaw); ``gaps`` maps a marker name to
    (first, last + 1) frame ranges left NaN.
    """
    rng = np.random.default_rng(seed)
    yaw = math.radians(yaw_deg)
    pos = dict(pos2d)
    if shoulder is not None:
        pos["Arm:Shoulder"] = np.tile(np.asarray(shoulder, dtype=float), (t.size, 1))
    cols, values = [], []
    if rigid_body_theta is not None:
        rot = Rotation.from_euler("y", yaw) * Rotation.from_euler(
            "z", np.asarray(rigid_body_theta)[:, None]
        )
        q = rot.as_quat()
        p0 = pos[next(iter(pos2d))]
        w = np.column_stack(
            [
                origin[0] + p0[:, 0] * math.cos(yaw),
                origin[1] + p0[:, 1],
                origin[2] - p0[:, 0] * math.sin(yaw),
            ]
        )
        for i, a in enumerate("XYZW"):
            cols.append(("Rigid Body", "Handle", "Rotation", a))
            values.append(q[:, i])
        for i, a in enumerate("XYZ"):
            cols.append(("Rigid Body", "Handle", "Position", a))
            values.append(w[:, i])
    for name, p in pos.items():
        w = np.column_stack(
            [
                origin[0] + p[:, 0] * math.cos(yaw),
                origin[1] + p[:, 1],
                origin[2] - p[:, 0] * math.sin(yaw),
            ]
        )
        w = w + noise_m * rng.standard_normal(w.shape)
        for i0, i1 in (gaps or {}).get(name, ()):
            w[i0:i1] = np.nan
        for i, a in enumerate("XYZ"):
            cols.append(("Marker", name, "Position", a))
            values.append(w[:, i])
    data = pd.DataFrame(
        np.column_stack(values),
        index=pd.Index(t, name="t"),
        columns=pd.MultiIndex.from_tuples(cols, names=["type", "name", "field", "axis"]),
    )
    meta = SimpleNamespace(
        path=path,
        export_rate_hz=FS,
        frames=np.arange(t.size) + 1000,
        rotation_type="Quaternion",
        warnings=(),
    )
    return data, meta


def cast_signals(duration_s=2.5, *, t_max=0.3, f_d=1.8, zeta=0.05, amp=0.08):
    """(t, theta, bend): a handle that turns and stops, a bend that decays after its maximum.

    bend = -amp e^{-alpha (t - t_max)} cos(w_d (t - t_max)) for t >= t_max, and a
    smooth rise before; the RSP (first zero after the maximum) is at
    t_max + 1 / (4 f_d). The handle turns by 0.6 rad until 0.3 s, then is still.
    """
    t = np.arange(round(duration_s * FS)) / FS
    wd = 2 * math.pi * f_d
    al = zeta * wd / math.sqrt(1 - zeta**2)
    tau = t - t_max
    decay = amp * np.exp(-al * tau) * np.cos(wd * tau)
    rise = amp * np.sin(0.5 * math.pi * np.clip(t / t_max, 0, 1)) ** 2
    # the handle turns counter-clockwise, so the loading bend (the rod lagging
    # behind it) is negative
    bend = -np.where(t < t_max, rise, decay)
    s = np.clip(t / 0.3, 0, 1)
    theta = 1.2 + 0.6 * (3 * s**2 - 2 * s**3)
    return t, theta, bend


def sim_like(duration_s=2.5, f_d=1.8, zeta=0.05, t_max=0.3, amp=0.08):
    """A simulator-convention frame at 1 kHz (3-link rod, J0 ... J3) with a known cast."""
    t = np.arange(int(duration_s * 1000) + 1) / 1000
    wd = 2 * math.pi * f_d
    al = zeta * wd / math.sqrt(1 - zeta**2)
    tau = t - t_max
    bend = -np.where(  # negative: the rod lags the counter-clockwise handle
        t < t_max,
        amp * np.sin(0.5 * math.pi * np.clip(t / t_max, 0, 1)) ** 2,
        amp * np.exp(-al * tau) * np.cos(wd * tau),
    )
    s = np.clip(t / 0.3, 0, 1)
    theta = 1.2 + 0.6 * (3 * s**2 - 2 * s**3)
    pos = make_rod(t, theta, bend, names=("J0", "J1", "J2", "J3"))
    cols = {"t": t}
    for k in range(4):
        cols[f"x_J{k}"] = pos[f"J{k}"][:, 0]
        cols[f"y_J{k}"] = pos[f"J{k}"][:, 1]
    cols["handle_angle"] = theta
    return pd.DataFrame(cols)
