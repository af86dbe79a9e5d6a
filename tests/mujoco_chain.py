"""The same rod chain built in MuJoCo, as an independent check of the dynamics and for benchmarks.

MuJoCo is optional (a test dependency) and imported lazily, inside the functions.

Notes
-----
Model (MJCF): the casting plane is MuJoCo's x-y plane with gravity (0, -g, 0),
contacts off. Body ``link1`` (the handle) carries three joints at J_0: slide x,
slide y and a hinge about z, so J_0 and theta_1 are generalised coordinates.
Each further body ``link{i+1}`` sits at (l_i, 0, 0) in its parent with a
hinge about z whose angle is the *relative* angle theta_{i+1} - theta_i, with
``stiffness = k_i``, ``damping = c_i``, ``springref = 0``. Each body has an
``inertial`` at (l^L_i, 0, 0) with mass m_i and ``diaginertia = (I_i, I_i,
I_i)`` (only the z entry matters for planar motion; the others keep MuJoCo's
triangle inequality). A site ``tip`` marks J_n.

Two ways to impose the handle motion:

* ``method="dynamics"``: MuJoCo only evaluates the dynamics (``mj_forward``:
  ``mj_fullM`` mass matrix, ``qfrc_bias`` gravity and Coriolis,
  ``qfrc_passive`` springs and dampers); the free accelerations solve
  ``M_ff qacc_f = (qfrc_passive - qfrc_bias)_f - M_fb qacc_b`` with the base
  accelerations prescribed, integrated by the same classical RK4 on the same
  half-step samples as :func:`~flycast_analysis.sim.simulate_rod`
  (RK4 commutes with the linear map between absolute and relative angles), so
  the two differ only by the model (and rounding).
* ``method="native"``: MuJoCo steps itself (``integrator="RK4"``, in C via
  ``mujoco.rollout``). The base joints get a huge armature ``B`` and a motor
  each with ``ctrl = B * a_base(t_k + dt/2)``: then
  ``qacc_b = a_base + O(F_base / B)``, i.e. the base follows the prescribed
  acceleration, held constant over each step at its midpoint value (MuJoCo
  holds ctrl over a step), which is second-order accurate in dt. This is a
  fair native stepping of the same chain, not a Python-loop integrator.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from flycast_analysis.errors import SimulationError
from flycast_analysis.sim import BaseMotion, RodParams, RodTrajectory, check_initial

__all__ = [
    "NATIVE_BASE_ARMATURE",
    "chain_mjcf",
    "native_controls",
    "native_rollout",
    "simulate_rod_mujoco",
    "tip_positions_mujoco",
]

#: Armature [kg] / [kg·m²] of the base joints for ``method="native"``: large
#: against the rod's reaction (~10 N, ~4 N·m) so the acceleration error
#: F/B is ~1e-7 m/s², and small enough that ctrl ~ B * 100 keeps ~1e-6 relative
#: precision margin in double. A heuristic choice.
NATIVE_BASE_ARMATURE = 1e8


def chain_mjcf(rod: RodParams, dt_s: float = 1e-3, base_armature: float = 0.0) -> str:
    """The MJCF text of the chain (see the module Notes); motors on the base when armature > 0."""
    n = rod.n_links

    def f(v: float) -> str:
        return repr(float(v))

    def body(i: int) -> str:
        inertia = f(rod.inertia[i])
        inertial = (
            f'<inertial pos="{f(rod.com_from_base[i])} 0 0" mass="{f(rod.mass[i])}" '
            f'diaginertia="{inertia} {inertia} {inertia}"/>'
        )
        if i == 0:
            arm = f' armature="{f(base_armature)}"' if base_armature > 0 else ""
            joints = (
                f'<joint name="base_x" type="slide" axis="1 0 0"{arm}/>'
                f'<joint name="base_y" type="slide" axis="0 1 0"{arm}/>'
                f'<joint name="base_th" type="hinge" axis="0 0 1"{arm}/>'
            )
            pos = "0 0 0"
        else:
            joints = (
                f'<joint name="j{i}" type="hinge" axis="0 0 1" '
                f'stiffness="{f(rod.stiffness[i - 1])}" '
                f'damping="{f(rod.damping[i - 1])}" springref="0"/>'
            )
            pos = f"{f(rod.length[i - 1])} 0 0"
        inner = body(i + 1) if i + 1 < n else f'<site name="tip" pos="{f(rod.length[i])} 0 0"/>'
        return f'<body name="link{i + 1}" pos="{pos}">{joints}{inertial}{inner}</body>'

    motors = ""
    if base_armature > 0:
        motors = (
            "<actuator>"
            + "".join(
                f'<motor joint="{j}" gear="1" ctrllimited="false"/>'
                for j in ("base_x", "base_y", "base_th")
            )
            + "</actuator>"
        )
    return (
        f'<mujoco model="rod"><option timestep="{f(dt_s)}" integrator="RK4" '
        f'gravity="0 {f(-rod.gravity)} 0"><flag contact="disable"/></option>'
        f"<worldbody>{body(0)}</worldbody>{motors}</mujoco>"
    )


def _to_q(theta: NDArray[np.float64]) -> NDArray[np.float64]:
    """Absolute link angles -> (theta_1, relative angles)."""
    return np.concatenate([theta[..., :1], np.diff(theta, axis=-1)], axis=-1)


def simulate_rod_mujoco(
    rod: RodParams,
    base: BaseMotion,
    theta0: NDArray[np.float64],
    omega0: NDArray[np.float64],
    method: Literal["dynamics", "native"] = "dynamics",
) -> RodTrajectory:
    """Simulate the chain with MuJoCo's dynamics (see the module Notes for ``method``).

    Parameters and result are those of
    :func:`~flycast_analysis.sim.simulate_rod`.
    """
    import mujoco

    th0, om0 = check_initial(rod, theta0, omega0, base.theta[0], base.omega[0])
    if method not in ("dynamics", "native"):
        raise SimulationError(f"method must be 'dynamics' or 'native', got {method!r}")
    n, N, dt = rod.n_links, base.n_steps, base.dt_s
    arm = NATIVE_BASE_ARMATURE if method == "native" else 0.0
    model = mujoco.MjModel.from_xml_string(chain_mjcf(rod, dt, arm))
    data = mujoco.MjData(model)
    q0 = np.concatenate([[base.x[0], base.y[0]], _to_q(th0)])
    v0 = np.concatenate([[base.vx[0], base.vy[0]], _to_q(om0)])
    if method == "native":
        qpos, qvel = native_rollout(model, data, base, q0, v0)
        theta = np.cumsum(qpos[:, 2:], axis=1)
        omega = np.cumsum(qvel[:, 2:], axis=1)
    else:
        M = np.empty((n + 2, n + 2))

        def accel(k: int, q: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
            data.qpos[2:] = q
            data.qvel[2:] = v
            data.qpos[:2] = base.x[k], base.y[k]
            data.qvel[:2] = base.vx[k], base.vy[k]
            mujoco.mj_forward(model, data)
            mujoco.mj_fullM(model, data, M)
            qacc_b = np.array([base.ax[k], base.ay[k], base.alpha[k]])
            force = (data.qfrc_passive - data.qfrc_bias)[3:] - M[3:, :3] @ qacc_b
            out = np.empty(n)
            out[0] = base.alpha[k]
            out[1:] = np.linalg.solve(M[3:, 3:], force)
            return out

        q = _to_q(th0)
        v = _to_q(om0)
        theta = np.empty((N + 1, n))
        omega = np.empty((N + 1, n))
        theta[0], omega[0] = th0, om0
        for i in range(N):
            b = 2 * i
            q[0], v[0] = base.theta[b], base.omega[b]
            a1 = accel(b, q, v)
            qb, vb = q + 0.5 * dt * v, v + 0.5 * dt * a1
            qb[0], vb[0] = base.theta[b + 1], base.omega[b + 1]
            a2 = accel(b + 1, qb, vb)
            qc, vc = q + 0.5 * dt * vb, v + 0.5 * dt * a2
            qc[0], vc[0] = base.theta[b + 1], base.omega[b + 1]
            a3 = accel(b + 1, qc, vc)
            qd, vd = q + dt * vc, v + dt * a3
            qd[0], vd[0] = base.theta[b + 2], base.omega[b + 2]
            a4 = accel(b + 2, qd, vd)
            q = q + dt / 6 * (v + 2 * vb + 2 * vc + vd)
            v = v + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
            q[0], v[0] = base.theta[b + 2], base.omega[b + 2]
            theta[i + 1], omega[i + 1] = np.cumsum(q), np.cumsum(v)
    if not (np.all(np.isfinite(theta)) and np.all(np.isfinite(omega))):
        raise SimulationError(f"MuJoCo simulation ({method}) became non-finite")
    return RodTrajectory(base.t, theta, omega)


def native_rollout(
    model: Any, data: Any, base: BaseMotion, q0: NDArray[np.float64], v0: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Step ``model`` (built with the base armature) natively with ``mujoco.rollout``.

    Returns qpos, qvel, each (N+1, n+2) (x, y, theta_1, relative angles), at the steps.
    """
    import mujoco
    from mujoco import rollout

    N = base.n_steps
    data.qpos[:] = q0
    data.qvel[:] = v0
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state0, spec)
    ctrl = native_controls(base)
    states, _ = rollout.rollout(model, data, state0[None], ctrl[None])
    nq, nv = model.nq, model.nv
    qpos = np.empty((N + 1, nq))
    qvel = np.empty((N + 1, nv))
    qpos[0], qvel[0] = q0, v0
    # FULLPHYSICS layout: time, qpos, qvel, ...
    qpos[1:] = states[0, :, 1 : 1 + nq]
    qvel[1:] = states[0, :, 1 + nq : 1 + nq + nv]
    return qpos, qvel


def native_controls(base: BaseMotion) -> NDArray[np.float64]:
    """Motor controls (N, 3) for ``method="native"``: armature x midpoint base acceleration."""
    mid = slice(1, 2 * base.n_steps, 2)
    return NATIVE_BASE_ARMATURE * np.column_stack([base.ax[mid], base.ay[mid], base.alpha[mid]])


def tip_positions_mujoco(
    rod: RodParams, traj: RodTrajectory, base: BaseMotion
) -> NDArray[np.float64]:
    """Tip (site ``tip``) positions (N+1, 2) [m] by MuJoCo's own forward kinematics.

    J_0 is taken from ``base``; for ``method="native"`` trajectories this
    ignores the (tiny) base tracking error, which is reported separately by the
    tests.
    """
    import mujoco

    model = mujoco.MjModel.from_xml_string(chain_mjcf(rod, base.dt_s))
    data = mujoco.MjData(model)
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "tip")
    out = np.empty((traj.t.size, 2))
    q = _to_q(traj.theta)
    for i in range(traj.t.size):
        data.qpos[:2] = base.x[2 * i], base.y[2 * i]
        data.qpos[2:] = q[i]
        mujoco.mj_kinematics(model, data)
        out[i] = data.site_xpos[sid, :2]
    return out
