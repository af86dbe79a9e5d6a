"""An independent lab for the loop's tests: a rod the package does not describe, played in MuJoCo.

The lab's rig plays a robot file as the robot would and records the take as a
Motive 1.25 export at 120 Hz, as the lab's cameras would. Everything that
makes the physics is independent of the package's simulator:

* the arm's forward kinematics (the wrist's position, velocity and acceleration
  from the file's link angles) are written here from the planar geometry;
* the rod is the MuJoCo chain of ``tests/mujoco_chain.py`` stepped natively
  (``mujoco.rollout``, RK4 at 1 ms), started in the static equilibrium MuJoCo's
  own forces give (found here by a root search, not by the package);
* the tip's peak-to-peak (the point-set diameter of its path over W from the
  end of the file) is computed here by brute force.

Only the file format goes through the package: the takes are written with its
Motive exporter (the reader was checked against real Motive exports), and the
robot files are read with its trajectory reader.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd
from mujoco_chain import chain_mjcf
from numpy.typing import NDArray

from flycast_analysis.config import load_config
from flycast_analysis.io import export_motive_csv, read_trajectory_csv
from flycast_analysis.sim import BaseMotion, RodParams

_F64 = NDArray[np.float64]

#: Armature of the base joints [kg, kg m^2]: large against the rod's reaction (the
#: base follows its acceleration to ~1e-6), small enough that armature x the
#: wrist's acceleration (~110 rad/s^2 on a shaped file's fast probe) stays under
#: MuJoCo's 1e10 bound on a control (1e8 passes it there and MuJoCo resets).
BASE_ARMATURE = 1e6


def hidden_rod(kind: str, base: RodParams | None = None) -> RodParams:
    """A hidden rod (off the config by 10-25 %); none is the Table 1 rod except "table1"."""
    r = base or RodParams.from_config(load_config()["rod"])
    if kind == "table1":
        return r
    if kind == "k125":
        return replace(r, stiffness=r.stiffness * 1.25)
    if kind == "k08c2":
        return replace(r, stiffness=r.stiffness * 0.8, damping=r.damping * 2.0)
    if kind == "m115":
        return replace(r, mass=r.mass * 1.15, inertia=r.inertia * 1.15)
    if kind == "tip8":
        length = r.length.copy()
        length[-1] *= 1.08
        com = r.com_from_base.copy()
        com[-1] *= 1.08
        return replace(r, length=length, com_from_base=com)
    raise KeyError(kind)


HIDDEN_RODS = ("table1", "k125", "k08c2", "m115", "tip8")


def _seed(*parts: object) -> int:
    """A seed from ``parts``, the same in every process (Python's str hash is salted)."""
    return int.from_bytes(hashlib.sha256(repr(parts).encode()).digest()[:4], "big")


def _wrist(q: _F64, qd: _F64, qdd: _F64, upper: float, fore: float) -> tuple[_F64, ...]:
    """Wrist position, velocity, acceleration from absolute link angles (planar two-link arm)."""
    pos = np.zeros((q.shape[0], 2))
    vel = np.zeros_like(pos)
    acc = np.zeros_like(pos)
    elbow = None
    for j, length in ((0, upper), (1, fore)):
        c, s = np.cos(q[:, j]), np.sin(q[:, j])
        w, a = qd[:, j], qdd[:, j]
        pos += length * np.column_stack([c, s])
        vel += length * np.column_stack([-s * w, c * w])
        acc += length * np.column_stack([-s * a - c * w * w, c * a - s * w * w])
        if j == 0:
            elbow = pos.copy()
    return pos, vel, acc, elbow  # type: ignore[return-value]


def _interp_file(t_file: _F64, y: _F64, t: _F64) -> _F64:
    """The file's table at times t (linear between its 1 kHz rows; held outside)."""
    return np.column_stack([np.interp(t, t_file, y[:, j]) for j in range(y.shape[1])])


@dataclass
class LabRig:
    """The lab (module docstring).

    Attributes
    ----------
    rod : RodParams
        The lab's real rod (not the config's).
    jitter : float
        Take-to-take relative variation of every k, c and m (uniform +-) [1].
    noise_mm : float
        Marker noise sd [mm].
    lead_s : float
        The recording starts this long before the robot moves [s].
    record_after_s : float
        The recording goes on this long after the file ends [s].
    seed : int
    """

    rod: RodParams
    jitter: float = 0.01
    noise_mm: float = 0.1
    lead_s: float = 0.25
    record_after_s: float = 2.5
    seed: int = 0
    upper_arm_m: float = 0.30
    forearm_m: float = 0.25
    shoulder_height_m: float = 1.40
    dt_s: float = 1e-3
    played: list[str] = field(default_factory=list)

    def _take_rod(self, name: str) -> RodParams:
        rng = np.random.default_rng(_seed(self.seed, name))
        r = self.rod

        def f(n: int) -> _F64:
            return 1.0 + self.jitter * rng.uniform(-1.0, 1.0, n)

        fm = f(r.mass.size)
        return replace(
            r,
            stiffness=r.stiffness * f(r.stiffness.size),
            damping=r.damping * f(r.damping.size),
            mass=r.mass * fm,
            inertia=r.inertia * fm,
        )

    def simulate(self, trajectory_csv: str | Path, rod: RodParams | None = None) -> dict[str, _F64]:
        """Play a robot file on the rod: t (the file's clock), joints, angles, arm state."""
        import mujoco
        import scipy.optimize
        from mujoco import rollout

        rod = rod or self.rod
        t_file, q_f, qd_f, qdd_f, side = read_trajectory_csv(trajectory_csv)
        if side.get("angle_reading", "absolute") == "relative":
            q_f, qd_f, qdd_f = (np.cumsum(a, axis=1) for a in (q_f, qd_f, qdd_f))
        dt = self.dt_s
        t_end = float(t_file[-1])
        n = round((t_end + self.record_after_s + self.lead_s) / dt)
        t = np.arange(n + 1) * dt - self.lead_s
        th = np.arange(2 * n + 1) * (0.5 * dt) - self.lead_s
        q, qd, qdd = (_interp_file(t_file, a, th) for a in (q_f, qd_f, qdd_f))
        moving = (th >= t_file[0]) & (th <= t_end)
        qd[~moving], qdd[~moving] = 0.0, 0.0
        wp, wv, wa, _ = _wrist(q, qd, qdd, self.upper_arm_m, self.forearm_m)
        base = BaseMotion(
            dt_s=dt, x=wp[:, 0].copy(), y=wp[:, 1].copy(), vx=wv[:, 0].copy(), vy=wv[:, 1].copy(),
            ax=wa[:, 0].copy(), ay=wa[:, 1].copy(), theta=q[:, 2].copy(), omega=qd[:, 2].copy(),
            alpha=qdd[:, 2].copy(),
        )  # fmt: skip
        model = mujoco.MjModel.from_xml_string(chain_mjcf(rod, dt, BASE_ARMATURE))
        data = mujoco.MjData(model)

        def torque(rel: _F64) -> _F64:
            data.qpos[:] = np.concatenate([[wp[0, 0], wp[0, 1], q[0, 2]], rel])
            data.qvel[:] = 0.0
            mujoco.mj_forward(model, data)
            return (data.qfrc_passive - data.qfrc_bias)[3:]

        rel0 = scipy.optimize.fsolve(torque, np.zeros(rod.n_links - 1), xtol=1e-13)
        q0 = np.concatenate([[wp[0, 0], wp[0, 1], q[0, 2]], rel0])
        data.qpos[:] = q0
        data.qvel[:] = 0.0
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        state0 = np.empty(mujoco.mj_stateSize(model, spec))
        mujoco.mj_getState(model, data, state0, spec)
        mid = slice(1, 2 * n, 2)
        ctrl = BASE_ARMATURE * np.column_stack([base.ax[mid], base.ay[mid], base.alpha[mid]])
        states, _ = rollout.rollout(model, data, state0[None], ctrl[None])
        qpos = np.vstack([q0, states[0, :, 1 : 1 + model.nq]])
        # forward kinematics of every joint and the tip (MuJoCo's own)
        names = [f"link{i + 1}" for i in range(rod.n_links)]
        body = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, nm) for nm in names]
        tip = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "tip")
        jx = np.empty((n + 1, rod.n_links + 1))
        jy = np.empty_like(jx)
        for i in range(n + 1):
            data.qpos[:] = qpos[i]
            mujoco.mj_kinematics(model, data)
            for b, bid in enumerate(body):
                jx[i, b], jy[i, b] = data.xpos[bid, 0], data.xpos[bid, 1]
            jx[i, -1], jy[i, -1] = data.site_xpos[tip, 0], data.site_xpos[tip, 1]
        full = slice(0, 2 * n + 1, 2)
        _, _, _, elbow = _wrist(q[full], qd[full], qdd[full], self.upper_arm_m, self.forearm_m)
        theta = np.cumsum(qpos[:, 2:], axis=1)
        return {
            "t": t, "jx": jx, "jy": jy, "theta": theta, "elbow": elbow,
            "q": q[full], "qd": qd[full], "qdd": qdd[full], "t_end": np.array([t_end]),
        }  # fmt: skip

    def record(self, trajectory_csv: str | Path, out_csv: str | Path, name: str) -> dict[str, _F64]:
        """One take: the file played on this take's rod, written as a Motive export."""
        sim = self.simulate(trajectory_csv, self._take_rod(name))
        n = sim["theta"].shape[1]
        cols: dict[str, _F64] = {"t": sim["t"] + self.lead_s}
        for i in range(n):
            cols[f"theta_{i + 1}"] = sim["theta"][:, i]
        for i in range(n):
            cols[f"omega_{i + 1}"] = np.gradient(sim["theta"][:, i], sim["t"])
        for j in range(n + 1):
            cols[f"x_J{j}"] = sim["jx"][:, j]
            cols[f"y_J{j}"] = sim["jy"][:, j]
        cols["x_elbow"], cols["y_elbow"] = sim["elbow"][:, 0], sim["elbow"][:, 1]
        cols["handle_angle"] = sim["theta"][:, 0]
        for k, s in enumerate("sew"):
            cols[f"arm_{s}"] = sim["q"][:, k]
            cols[f"arm_{s}_rate"] = sim["qd"][:, k]
            cols[f"arm_{s}_acc"] = sim["qdd"][:, k]
        frame = pd.DataFrame(cols)
        meta = {"arm": {"shoulder_height_m": self.shoulder_height_m}}
        seed = _seed(self.seed, name, "noise") % (2**31)
        export_motive_csv(
            frame, out_csv, noise_mm=self.noise_mm, seed=seed, meta=meta, take_name=name
        )
        self.played.append(name)
        return sim

    def peak_to_peak(self, sim: dict[str, _F64], window_s: float = 1.2) -> float:
        """The tip's point-set diameter over W from the file's end [m] (brute force)."""
        t, t_end = sim["t"], float(sim["t_end"][0])
        m = (t >= t_end - 1e-9) & (t <= t_end + window_s + 1e-9)
        p = np.column_stack([sim["jx"][m, -1], sim["jy"][m, -1]])
        d = np.sqrt(((p[:, None, :] - p[None, :, :]) ** 2).sum(axis=2))
        return float(d.max())

    def tip_speed_at(self, sim: dict[str, _F64], t_s: float) -> float:
        """Tip speed at ``t_s`` (the file's clock) [m/s]."""
        t = sim["t"]
        vx = np.gradient(sim["jx"][:, -1], t)
        vy = np.gradient(sim["jy"][:, -1], t)
        return float(math.hypot(np.interp(t_s, t, vx), np.interp(t_s, t, vy)))
