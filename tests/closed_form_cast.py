"""Shared test helpers of the rod-dynamics tests: a smooth closed-form cast (no sim.arm dependency).

A plain helper module (not a conftest): ``from closed_form_cast import cast_fn, cast_base``;
the shared fixture ``cast`` (tests/conftest.py) is this cast sampled at 1 ms.
"""

from __future__ import annotations

import numpy as np
from scipy.special import ndtr

from flycast_analysis.sim import BaseMotion

#: Handle angle: theta0 + scale (Phi((t - mu)/sigma) - Phi(-mu/sigma)) [rad], [s].
HANDLE = {"theta0": 0.0, "scale": np.deg2rad(90.0), "mu": 0.48, "sigma": 0.08}
#: J_0 on a circle of radius R [m] about the shoulder (origin), angle psi(t) of the same form.
ARM = {"radius": 0.55, "psi0": 0.0, "scale": np.deg2rad(30.0), "mu": 0.45, "sigma": 0.08}


def _profile(t, p0, scale, mu, sigma):
    z = (t - mu) / sigma
    phi = np.exp(-0.5 * z**2) / np.sqrt(2 * np.pi)
    ang = p0 + scale * (ndtr(z) - ndtr(-mu / sigma))
    rate = scale * phi / sigma
    acc = -scale * z * phi / sigma**2
    return ang, rate, acc


def cast_fn(t):
    """Closed-form cast at times t [s]: (x, y, vx, vy, ax, ay, theta, omega, alpha)."""
    t = np.asarray(t, dtype=float)
    th, om, al = _profile(t, HANDLE["theta0"], HANDLE["scale"], HANDLE["mu"], HANDLE["sigma"])
    psi, dpsi, ddpsi = _profile(t, ARM["psi0"], ARM["scale"], ARM["mu"], ARM["sigma"])
    r = ARM["radius"]
    c, s = np.cos(psi), np.sin(psi)
    x, y = r * c, r * s
    vx, vy = -r * s * dpsi, r * c * dpsi
    ax = -r * s * ddpsi - r * c * dpsi**2
    ay = r * c * ddpsi - r * s * dpsi**2
    return x, y, vx, vy, ax, ay, th, om, al


def cast_base_fn(t):
    """``simulate_rod_reference``'s base_fn: (ax, ay, theta, omega, alpha) at scalar t [s]."""
    _, _, _, _, ax, ay, th, om, al = cast_fn(t)
    return float(ax), float(ay), float(th), float(om), float(al)


def cast_base(t_end_s=2.0, dt_s=1e-3):
    """The cast sampled as a BaseMotion."""
    return BaseMotion.sample(cast_fn, round(t_end_s / dt_s), dt_s)
