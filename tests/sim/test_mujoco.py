"""Independent check of the rod dynamics: the same chain built in MuJoCo (tests/mujoco_chain.py)."""

from __future__ import annotations

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from mujoco_chain import (  # noqa: E402
    NATIVE_BASE_ARMATURE,
    chain_mjcf,
    native_rollout,
    simulate_rod_mujoco,
    tip_positions_mujoco,
)

from flycast_analysis.errors import SimulationError  # noqa: E402
from flycast_analysis.sim import (  # noqa: E402
    full_system,
    simulate_rod,
)

pytestmark = pytest.mark.mujoco


@pytest.fixture(scope="module")
def cast_run(rod, cast):
    """The shared cast and our integrator's run of it."""
    base, th0, om0 = cast
    return base, th0, om0, simulate_rod(rod, base, th0, om0)


def _tip(rod, traj, base):
    x, y = traj.joint_positions(rod, base)
    return np.column_stack([x[:, -1], y[:, -1]])


class TestChainMjcf:
    def test_mass_matrix_and_forces(self, rod):
        """MuJoCo's M and forces equal ours after the change to relative angles.

        With theta = L q (L lower-triangular ones), M_q = L^T M_theta L and
        Q_q = L^T Q_theta for the angle block; the force check uses zero base
        acceleration, where our Q is MuJoCo's qfrc_passive - qfrc_bias.
        """
        model = mujoco.MjModel.from_xml_string(chain_mjcf(rod))
        data = mujoco.MjData(model)
        n = rod.n_links
        L = np.tril(np.ones((n, n)))
        rng = np.random.default_rng(3)
        for _ in range(5):
            th, om = rng.normal(size=n), rng.normal(size=n) * 3
            data.qpos[:] = np.concatenate([[0.3, -0.2], np.linalg.solve(L, th)])
            data.qvel[:] = np.concatenate([[0.0, 0.0], np.linalg.solve(L, om)])
            mujoco.mj_forward(model, data)
            M = np.empty((n + 2, n + 2))
            mujoco.mj_fullM(model, data, M)
            M_ours, Q_ours = full_system(rod, th, om, 0.0, 0.0)
            np.testing.assert_allclose(M[2:, 2:], L.T @ M_ours @ L, rtol=1e-12, atol=1e-15)
            # the translation block is the total mass
            np.testing.assert_allclose(M[0, 0], rod.mass.sum(), rtol=1e-12)
            np.testing.assert_allclose(
                (data.qfrc_passive - data.qfrc_bias)[2:], L.T @ Q_ours, rtol=1e-10, atol=1e-12
            )


class TestSimulateRodMujoco:
    def test_dynamics_same_integrator(self, rod, cast_run):
        """MuJoCo's dynamics, our RK4 on the same samples: tip within 1 µm over the 2 s cast.

        Same integrator and step, so only the model (and rounding) can differ;
        rounding differences in a 2000-step run of a chain whose tip reaches
        ~10 m/s amount to nanometres (measured 2e-9 m). 1 µm is far below any
        model mistake (a wrong sign or a missing term moves the tip by
        centimetres) and far above rounding.
        """
        base, th0, om0, ours = cast_run
        mj = simulate_rod_mujoco(rod, base, th0, om0, method="dynamics")
        tip_mj = tip_positions_mujoco(rod, mj, base)  # MuJoCo's own kinematics
        assert np.max(np.linalg.norm(tip_mj - _tip(rod, ours, base), axis=1)) < 1e-6

    def test_native_stepping(self, rod, cast_run):
        """MuJoCo's own RK4 (mj_step via rollout), base driven by armature motors: within 0.1 mm.

        MuJoCo holds ctrl over a step, so the prescribed base acceleration is
        piecewise constant at the midpoint value: the base motion and hence the
        rod differ from ours at O(dt^2) (the base tracking error is checked to
        be < 10 µm here; the tip difference measured 30 µm). 0.1 mm is the
        accuracy asked of the simulator for a cast.
        """
        base, th0, om0, ours = cast_run
        model = mujoco.MjModel.from_xml_string(chain_mjcf(rod, base.dt_s, NATIVE_BASE_ARMATURE))
        data = mujoco.MjData(model)
        q0 = np.concatenate([[base.x[0], base.y[0], th0[0]], np.diff(th0)])
        v0 = np.concatenate([[base.vx[0], base.vy[0], om0[0]], np.diff(om0)])
        qpos, _ = native_rollout(model, data, base, q0, v0)
        assert np.max(np.abs(qpos[:, 0] - base.x[::2])) < 1e-5
        assert np.max(np.abs(qpos[:, 1] - base.y[::2])) < 1e-5
        assert np.max(np.abs(qpos[:, 2] - base.theta[::2])) < 1e-5
        mj = simulate_rod_mujoco(rod, base, th0, om0, method="native")
        assert np.max(np.linalg.norm(_tip(rod, mj, base) - _tip(rod, ours, base), axis=1)) < 1e-4

    def test_exceptions(self, rod, cast_run):
        base, th0, om0, _ = cast_run
        with pytest.raises(SimulationError, match="method must be 'dynamics' or 'native'"):
            simulate_rod_mujoco(rod, base, th0, om0, method="euler")  # type: ignore[arg-type]
        with pytest.raises(SimulationError, match=r"theta0 must have shape \(5,\)"):
            simulate_rod_mujoco(rod, base, th0[:3], om0)
