"""Benchmark of the rod simulator: single casts, the batch simulator, and MuJoCo on the same chain.

Prints ONE JSON object:

* ``ms_per_cast_single``: mean wall time of one 2 s cast at 1 ms through
  ``simulate_cast``, over the 256 casts below (after warm-up).
* ``ms_per_cast_batch``: the same 256 casts through one ``simulate_batch``
  call, per cast (median of 15 calls after two untimed ones; ``cpu_ms_per_cast_batch``
  is the process CPU time, both cores, per cast); ``batch_speedup`` the ratio.
  ``ms_per_cast_batch_sampled`` / ``_gaussian``: 256 casts of one kind.
  ``small_batch_ms_wide`` / ``_narrow``: the first 16 of them (a design's
  batch) in one call, as one chunk of 16 lanes or two of 8 (median of 15
  calls); ``small_batch_width`` is the width ``simulate_batch`` picks.
* The casts: 4 rods (Table 1; stiffness x0.9, x1.1; damping x2) x 64
  trajectories (16 time scales 0.85 ... 1.15 of the table1, forward and back
  casts as 1 ms tables, as shaped and time-scaled probes are, and of the
  forward cast in closed form): a quarter Gaussian, as a study that starts from
  the nominal casts.
* ``ms_per_cast``: the RK4 kernel alone (``simulate_rod``, the Table 1 rod,
  n = 5, 2000 steps) on a smooth closed-form handle motion (:func:`cast_fn`,
  the cast of ``tests/closed_form_cast.py``); ``batch_ms_per_cast``:
  ``simulate_rod_batch`` (one rod, 64 cases) per case.
* ``mujoco_ms_per_cast``: the same chain and base motion stepped by MuJoCo
  itself (integrator RK4, ``mujoco.rollout`` in C, base driven by armature
  motors, as ``tests/mujoco_chain.py``'s ``method="native"``, which the tests
  check; the model is rebuilt here because benchmarks import nothing from
  ``tests/``).
* ``fresh_process_*``: a new Python process's first calls, showing that the
  numba caches of the single and the batch kernels are hit (no recompile).
* ``load_average_1min``, ``cpu_count``: this is a shared 2-core machine; a
  loaded machine slows the batch (it wants both cores) more than one cast.

Run: ``python benchmarks/bench_sim.py``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy.special import ndtr

import flycast_analysis.sim._batch as batch_front
from flycast_analysis.config import load_config
from flycast_analysis.sim import (
    ArmParams,
    BaseMotion,
    GaussianCast,
    RodParams,
    SampledTrajectory,
    cast_from_config,
    simulate_batch,
    simulate_cast,
    simulate_rod,
    simulate_rod_batch,
    static_equilibrium,
)
from flycast_analysis.sim._batch_kernel import LANES, NARROW_LANES

ROOT = Path(__file__).resolve().parents[1]
REPEATS = 51
DT_S = 1e-3
DURATION_S = 2.0
N_BATCH = 256
#: Timed calls of the batch (its median is reported): the machine's own
#: noise moves single calls by up to 2x, a median of 5 by +-20 %.
BATCH_CALLS = 15
#: Casts of a design's batch (a finite-difference Jacobian of the twin design).
N_SMALL = 16

_FRESH = """
import time, numpy as np
t0 = time.perf_counter()
from flycast_analysis.sim import _dynamics as dynamics  # the numba kernel, for its cache stats
from flycast_analysis.sim import _batch_kernel as batch_kernels
from flycast_analysis.sim import _batch as batch_front
import numba
from flycast_analysis.sim import ArmParams, BaseMotion, RodParams, simulate_batch, simulate_rod
from flycast_analysis.sim import cast_from_config
from flycast_analysis.config import load_config
cfg = load_config()
rod = RodParams.from_config(cfg["rod"])
t1 = time.perf_counter()
simulate_rod(rod, BaseMotion.held(2000, 1e-3), np.zeros(5), np.zeros(5))
t2 = time.perf_counter()
simulate_batch(rod, ArmParams.from_config(cfg["arm"]), [cast_from_config(cfg, "table1")], 1e-3, 2.0)
t3 = time.perf_counter()
st = dynamics.rk4_run_kernel.stats
# the build simulate_batch picked for its one cast
lanes = batch_front.chunk_width(1, True, numba.get_num_threads())
bt = batch_kernels.batch_kernel(5, True, lanes).stats
print(t2 - t1, sum(st.cache_hits.values()), sum(st.cache_misses.values()),
      t3 - t2, sum(bt.cache_hits.values()), sum(bt.cache_misses.values()))
"""

#: Base joints' armature [kg] / [kg·m²] of the MuJoCo model (tests/mujoco_chain.py).
NATIVE_BASE_ARMATURE = 1e8


def _profile(t: np.ndarray, p0: float, scale: float, mu: float, sigma: float) -> tuple:
    z = (t - mu) / sigma
    phi = np.exp(-0.5 * z**2) / np.sqrt(2 * np.pi)
    return (
        p0 + scale * (ndtr(z) - ndtr(-mu / sigma)),
        scale * phi / sigma,
        -scale * z * phi / sigma**2,
    )


def cast_fn(t: np.ndarray) -> tuple:
    """A closed-form cast: (x, y, vx, vy, ax, ay, theta, omega, alpha) of J0 and the handle.

    The handle turns 90 deg (Gaussian rate, mu 0.48 s, sigma 0.08 s) while J0
    swings 30 deg on a circle of 0.55 m about the shoulder (mu 0.45 s).
    """
    th, om, al = _profile(t, 0.0, np.deg2rad(90.0), 0.48, 0.08)
    psi, dpsi, ddpsi = _profile(t, 0.0, np.deg2rad(30.0), 0.45, 0.08)
    r, c, s = 0.55, np.cos(psi), np.sin(psi)
    ax = -r * s * ddpsi - r * c * dpsi**2
    ay = r * c * ddpsi - r * s * dpsi**2
    return r * c, r * s, -r * s * dpsi, r * c * dpsi, ax, ay, th, om, al


def _times_ms(fn: Any, repeats: int = REPEATS) -> np.ndarray:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * np.array(times)


def _median_ms(fn: Any, repeats: int = REPEATS) -> float:
    return float(np.median(_times_ms(fn, repeats)))


def bench_casts(cfg: dict[str, Any]) -> tuple[list[RodParams], list[Any]]:
    """The 256 casts (module docstring): 4 rods x 64 trajectories."""
    rod = RodParams.from_config(cfg["rod"])
    rods = [
        rod,
        replace(rod, stiffness=rod.stiffness * 0.9),
        replace(rod, stiffness=rod.stiffness * 1.1),
        rod.with_damping_scale(2.0),
    ]
    trajs: list[Any] = []
    for c in np.linspace(0.85, 1.15, 16):
        for name in ("table1", "forward", "back"):
            s = SampledTrajectory.from_gaussian(cast_from_config(cfg, name), DT_S)
            trajs.append(SampledTrajectory(s.t * c, s.q, s.qd / c, s.qdd / c**2))
        f = cast_from_config(cfg, "forward")
        trajs.append(GaussianCast(f.theta0, f.theta_scale, f.mu * c, f.sigma * c, f.t_end * c))
    return [r for r in rods for _ in trajs], trajs * len(rods)


def bench_batch(rod: RodParams, arm: ArmParams, cfg: dict[str, Any]) -> dict[str, Any]:
    rods, trajs = bench_casts(cfg)
    # warm-up: the cache load, then two full-size calls (the first calls of a
    # size also pay for fresh output pages)
    for _ in range(2):
        simulate_batch(rods, arm, trajs, DT_S, DURATION_S)
    batch, cpu = [], []
    for _ in range(BATCH_CALLS):
        t0, c0 = time.perf_counter(), time.process_time()
        res = simulate_batch(rods, arm, trajs, DT_S, DURATION_S)
        batch.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    assert res.ok.all()
    single = []
    for _ in range(3):
        t0 = time.perf_counter()
        for r, tr in zip(rods, trajs, strict=True):
            simulate_cast(r, arm, tr, DT_S, DURATION_S)
        single.append(time.perf_counter() - t0)
    ref = simulate_cast(rods[-1], arm, trajs[-1], DT_S, DURATION_S)
    tip_diff = np.hypot(res.tip_x[-1] - ref.tip_x, res.tip_y[-1] - ref.tip_y).max()
    out = {
        "ms_per_cast_single": 1e3 * float(np.median(single)) / N_BATCH,
        "ms_per_cast_batch": 1e3 * float(np.median(batch)) / N_BATCH,
        "cpu_ms_per_cast_batch": 1e3 * float(np.median(cpu)) / N_BATCH,
        "n_batch": N_BATCH,
        "batch_tip_max_diff_vs_single_m": float(tip_diff),
    }
    out["batch_speedup"] = out["ms_per_cast_single"] / out["ms_per_cast_batch"]
    for kind in ("sampled", "gaussian"):
        tr = trajs[0] if kind == "sampled" else trajs[3]
        times = _times_ms(
            lambda tr=tr: simulate_batch(rod, arm, [tr] * N_BATCH, DT_S, 2.0), BATCH_CALLS
        )
        out[f"ms_per_cast_batch_{kind}"] = float(np.median(times)) / N_BATCH
    out.update(bench_small_batch(rods[:N_SMALL], arm, trajs[:N_SMALL]))
    return out


def bench_small_batch(rods: list[RodParams], arm: ArmParams, trajs: list[Any]) -> dict[str, Any]:
    """A design's batch (N_SMALL casts) at both chunk widths: wall [ms], median of BATCH_CALLS."""
    width = batch_front.chunk_width
    out: dict[str, Any] = {
        "n_small_batch": len(rods),
        "small_batch_width": width(len(rods), True, 2),
    }
    try:
        for name, lanes in (("wide", LANES), ("narrow", NARROW_LANES)):
            batch_front.chunk_width = lambda *args, lanes=lanes: lanes
            simulate_batch(rods, arm, trajs, DT_S, DURATION_S)  # the kernel of this width
            times = _times_ms(
                lambda: simulate_batch(rods, arm, trajs, DT_S, DURATION_S), BATCH_CALLS
            )
            out[f"small_batch_ms_{name}"] = float(np.median(times))
    finally:
        batch_front.chunk_width = width
    return out


def _chain_mjcf(rod: RodParams, dt_s: float, base_armature: float) -> str:
    """The chain as MJCF (the model of tests/mujoco_chain.py, base motors on)."""

    def f(v: float) -> str:
        return repr(float(v))

    def body(i: int) -> str:
        inertia = f(rod.inertia[i])
        inertial = (
            f'<inertial pos="{f(rod.com_from_base[i])} 0 0" mass="{f(rod.mass[i])}" '
            f'diaginertia="{inertia} {inertia} {inertia}"/>'
        )
        if i == 0:
            arm = f' armature="{f(base_armature)}"'
            joints = "".join(
                f'<joint name="{name}" type="{kind}" axis="{axis}"{arm}/>'
                for name, kind, axis in (
                    ("base_x", "slide", "1 0 0"),
                    ("base_y", "slide", "0 1 0"),
                    ("base_th", "hinge", "0 0 1"),
                )
            )
            pos = "0 0 0"
        else:
            joints = (
                f'<joint name="j{i}" type="hinge" axis="0 0 1" '
                f'stiffness="{f(rod.stiffness[i - 1])}" '
                f'damping="{f(rod.damping[i - 1])}" springref="0"/>'
            )
            pos = f"{f(rod.length[i - 1])} 0 0"
        inner = body(i + 1) if i + 1 < rod.n_links else ""
        return f'<body name="link{i + 1}" pos="{pos}">{joints}{inertial}{inner}</body>'

    motors = "".join(
        f'<motor joint="{j}" gear="1" ctrllimited="false"/>'
        for j in ("base_x", "base_y", "base_th")
    )
    return (
        f'<mujoco model="rod"><option timestep="{f(dt_s)}" integrator="RK4" '
        f'gravity="0 {f(-rod.gravity)} 0"><flag contact="disable"/></option>'
        f"<worldbody>{body(0)}</worldbody><actuator>{motors}</actuator></mujoco>"
    )


def bench_mujoco(
    rod: RodParams, base: BaseMotion, th0: np.ndarray, om0: np.ndarray, ms: float, ours: Any
) -> dict[str, Any]:
    try:
        import mujoco
        from mujoco import rollout
    except ImportError:
        return {
            "mujoco_ms_per_cast": None,
            "ratio_vs_mujoco": None,
            "mujoco_method": "mujoco not installed",
        }
    model = mujoco.MjModel.from_xml_string(_chain_mjcf(rod, base.dt_s, NATIVE_BASE_ARMATURE))
    data = mujoco.MjData(model)
    q0 = np.concatenate([[base.x[0], base.y[0], th0[0]], np.diff(th0)])
    v0 = np.concatenate([[base.vx[0], base.vy[0], om0[0]], np.diff(om0)])
    data.qpos[:], data.qvel[:] = q0, v0
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state0, spec)
    # motor controls: armature x base acceleration at each step's midpoint
    mid = slice(1, 2 * base.n_steps, 2)
    ctrl = NATIVE_BASE_ARMATURE * np.column_stack([base.ax[mid], base.ay[mid], base.alpha[mid]])
    states = np.empty((1, base.n_steps, state0.size))
    sens = np.empty((1, base.n_steps, model.nsensordata))
    run = lambda: rollout.rollout(  # noqa: E731
        model, data, state0[None], ctrl[None], state=states, sensordata=sens
    )
    run()
    mj_ms = _median_ms(run)

    def py_loop() -> None:
        mujoco.mj_setState(model, data, state0, spec)
        for k in range(base.n_steps):
            data.ctrl[:] = ctrl[k]
            mujoco.mj_step(model, data)

    mj_loop_ms = _median_ms(py_loop, repeats=11)
    run()
    nq = model.nq
    qpos = np.vstack([q0, states[0, :, 1 : 1 + nq]])  # FULLPHYSICS: time, qpos, qvel, ...
    theta = np.cumsum(qpos[:, 2:], axis=1)
    tip_mj = qpos[:, :2] + np.column_stack([np.cos(theta) @ rod.length, np.sin(theta) @ rod.length])
    x, y = ours.joint_positions(rod, base)
    diff = np.max(np.hypot(tip_mj[:, 0] - x[:, -1], tip_mj[:, 1] - y[:, -1]))
    return {
        "mujoco_ms_per_cast": mj_ms,
        "ratio_vs_mujoco": ms / mj_ms,
        "mujoco_method": "mujoco.rollout (C loop of mj_step), integrator RK4, dt 1 ms; "
        "base joints (slide x, slide y, hinge) with armature 1e8 and motors "
        "ctrl = armature * base acceleration at the step midpoint",
        "mujoco_python_loop_ms_per_cast": mj_loop_ms,
        "mujoco_version": mujoco.__version__,
        "tip_max_diff_vs_mujoco_m": float(diff),
    }


def main() -> None:
    cfg = load_config()
    rod = RodParams.from_config(cfg["rod"])
    arm = ArmParams.from_config(cfg["arm"])
    base = BaseMotion.sample(cast_fn, round(DURATION_S / DT_S), DT_S)
    th0 = static_equilibrium(rod, 0.0)
    om0 = np.zeros(rod.n_links)
    om0[0] = base.omega[0]
    ours = simulate_rod(rod, base, th0, om0)  # warm-up (compile or cache load)
    times = _times_ms(lambda: simulate_rod(rod, base, th0, om0))
    ms = float(np.median(times))
    bases = [base] * 64
    simulate_rod_batch(rod, bases[:2], th0, om0)
    rod_batch_ms = _median_ms(lambda: simulate_rod_batch(rod, bases, th0, om0), repeats=11) / 64

    out: dict[str, Any] = {"load_average_1min": os.getloadavg()[0], "cpu_count": os.cpu_count()}
    out.update(bench_batch(rod, arm, cfg))
    out.update(
        {
            "ms_per_cast": ms,
            "ms_per_cast_min": float(times.min()),
            "batch_ms_per_cast": rod_batch_ms,
            "n_links": rod.n_links,
            "dt_s": base.dt_s,
            "n_steps": base.n_steps,
        }
    )
    out.update(bench_mujoco(rod, base, th0, om0, ms, ours))
    fresh = subprocess.run(
        [sys.executable, "-c", _FRESH], capture_output=True, text=True, check=True, cwd=ROOT
    )
    first_s, hits, misses, batch_first_s, batch_hits, batch_misses = fresh.stdout.split()
    out.update(
        {
            "fresh_process_first_call_s": float(first_s),
            "fresh_process_cache_hits": int(hits),
            "fresh_process_cache_misses": int(misses),
            "fresh_process_batch_first_call_s": float(batch_first_s),
            "fresh_process_batch_cache_hits": int(batch_hits),
            "fresh_process_batch_cache_misses": int(batch_misses),
            "load_average_1min_end": os.getloadavg()[0],
        }
    )
    print(json.dumps(out))


if __name__ == "__main__":
    main()
