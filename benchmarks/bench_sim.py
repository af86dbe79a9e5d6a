"""Benchmark of the rod simulator against MuJoCo stepping the same chain natively.

Prints ONE JSON object. ``ms_per_cast``: median wall time of one 2 s cast at
1 ms (2000 RK4 steps, the Table 1 rod, n = 5) through ``simulate_rod``, after
warm-up (compile excluded). ``mujoco_ms_per_cast``: the same cast stepped by
MuJoCo itself (integrator RK4, ``mujoco.rollout`` in C, base driven by armature
motors; see ``tests/mujoco_chain.py``). ``batch_ms_per_cast``: ``simulate_rod_batch``
on 64 casts, per cast. ``fresh_process_*``: a new Python process's first call,
showing the numba cache is hit (no recompile).

Run: ``python benchmarks/bench_sim.py``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from closed_form_cast import cast_base  # noqa: E402

from flycast_analysis.config import load_config  # noqa: E402
from flycast_analysis.sim import (  # noqa: E402
    RodParams,
    simulate_rod,
    simulate_rod_batch,
    static_equilibrium,
)

REPEATS = 51

_FRESH = """
import time, numpy as np
t0 = time.perf_counter()
from flycast_analysis.sim import _dynamics as dynamics  # the numba kernel, for its cache stats
from flycast_analysis.sim import BaseMotion, simulate_rod
from flycast_analysis.config import load_config
from flycast_analysis.sim import RodParams
rod = RodParams.from_config(load_config()["rod"])
t1 = time.perf_counter()
simulate_rod(rod, BaseMotion.held(2000, 1e-3), np.zeros(5), np.zeros(5))
t2 = time.perf_counter()
st = dynamics.rk4_run_kernel.stats
print(t2 - t1, sum(st.cache_hits.values()), sum(st.cache_misses.values()))
"""


def _times_ms(fn, repeats=REPEATS):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * np.array(times)


def _median_ms(fn, repeats=REPEATS):
    return float(np.median(_times_ms(fn, repeats)))


def main() -> None:
    rod = RodParams.from_config(load_config()["rod"])
    base = cast_base(2.0, 1e-3)
    th0 = static_equilibrium(rod, 0.0)
    om0 = np.zeros(rod.n_links)
    om0[0] = base.omega[0]
    ours = simulate_rod(rod, base, th0, om0)  # warm-up (compile or cache load)
    times = _times_ms(lambda: simulate_rod(rod, base, th0, om0))
    ms = float(np.median(times))

    bases = [base] * 64
    simulate_rod_batch(rod, bases[:2], th0, om0)
    batch_ms = _median_ms(lambda: simulate_rod_batch(rod, bases, th0, om0), repeats=11) / 64

    out = {
        "ms_per_cast": ms,
        "ms_per_cast_min": float(times.min()),
        "load_average_1min": os.getloadavg()[0],
        "batch_ms_per_cast": batch_ms,
        "n_links": rod.n_links,
        "dt_s": base.dt_s,
        "n_steps": base.n_steps,
        "cpu_count": os.cpu_count(),
    }
    try:
        import mujoco
        from mujoco import rollout
        from mujoco_chain import NATIVE_BASE_ARMATURE, chain_mjcf, native_controls, native_rollout

        model = mujoco.MjModel.from_xml_string(chain_mjcf(rod, base.dt_s, NATIVE_BASE_ARMATURE))
        data = mujoco.MjData(model)
        q0 = np.concatenate([[base.x[0], base.y[0], th0[0]], np.diff(th0)])
        v0 = np.concatenate([[base.vx[0], base.vy[0], om0[0]], np.diff(om0)])
        data.qpos[:], data.qvel[:] = q0, v0
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        state0 = np.empty(mujoco.mj_stateSize(model, spec))
        mujoco.mj_getState(model, data, state0, spec)
        ctrl = native_controls(base)[None]
        nstate = state0.size
        states = np.empty((1, base.n_steps, nstate))
        sens = np.empty((1, base.n_steps, model.nsensordata))
        rollout.rollout(model, data, state0[None], ctrl, state=states, sensordata=sens)
        mj_ms = _median_ms(
            lambda: rollout.rollout(model, data, state0[None], ctrl, state=states, sensordata=sens)
        )

        def py_loop():
            mujoco.mj_setState(model, data, state0, spec)
            for k in range(base.n_steps):
                data.ctrl[:] = ctrl[0, k]
                mujoco.mj_step(model, data)

        mj_loop_ms = _median_ms(py_loop, repeats=11)
        qpos, _ = native_rollout(model, data, base, q0, v0)
        theta = np.cumsum(qpos[:, 2:], axis=1)
        tip_mj = qpos[:, :2] + np.column_stack(
            [np.cos(theta) @ rod.length, np.sin(theta) @ rod.length]
        )
        x, y = ours.joint_positions(rod, base)
        diff = np.max(np.hypot(tip_mj[:, 0] - x[:, -1], tip_mj[:, 1] - y[:, -1]))
        out.update(
            {
                "mujoco_ms_per_cast": mj_ms,
                "ratio_vs_mujoco": ms / mj_ms,
                "mujoco_method": "mujoco.rollout (C loop of mj_step), integrator RK4, dt 1 ms; "
                "base joints (slide x, slide y, hinge) with armature 1e8 and motors "
                "ctrl = armature * base acceleration at the step midpoint",
                "mujoco_python_loop_ms_per_cast": mj_loop_ms,
                "mujoco_version": mujoco.__version__,
                "tip_max_diff_vs_mujoco_m": float(diff),
            }
        )
    except ImportError:
        out.update(
            {
                "mujoco_ms_per_cast": None,
                "ratio_vs_mujoco": None,
                "mujoco_method": "mujoco not installed",
            }
        )

    fresh = subprocess.run(
        [sys.executable, "-c", _FRESH], capture_output=True, text=True, check=True, cwd=ROOT
    )
    first_s, hits, misses = fresh.stdout.split()
    out.update(
        {
            "fresh_process_first_call_s": float(first_s),
            "fresh_process_cache_hits": int(hits),
            "fresh_process_cache_misses": int(misses),
        }
    )
    print(json.dumps(out))


if __name__ == "__main__":
    main()
