"""Tests of flycast_analysis.sim: the simulation front end and its Parquet file."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from flycast_analysis import __version__
from flycast_analysis.config import load_config
from flycast_analysis.errors import ConfigError, SimulationError
from flycast_analysis.sim import (
    ArmParams,
    JointTrajectory,
    RodParams,
    SampledTrajectory,
    SimulationSettings,
    base_motion_from_trajectory,
    cast_from_config,
    from_link_angles,
    hand_kinematics,
    read_sim_parquet,
    simulate_cast,
    simulate_casts,
    static_equilibrium,
)

CFG = load_config()
ROD = RodParams.from_config(CFG["rod"])
ARM = ArmParams.from_config(CFG["arm"])
TABLE1 = cast_from_config(CFG, "table1")
FORWARD = cast_from_config(CFG, "forward")


@pytest.fixture(scope="module")
def table1_result():
    return simulate_cast(ROD, ARM, TABLE1, dt_s=1e-3, duration_s=1.2)


def expected_columns(n: int) -> list[str]:
    """The column convention of flycast_analysis.sim, spelled out independently."""
    cols = ["t"] + [f"theta_{i}" for i in range(1, n + 1)] + [f"omega_{i}" for i in range(1, n + 1)]
    for j in range(n + 1):
        cols += [f"x_J{j}", f"y_J{j}"]
    cols += ["x_elbow", "y_elbow", "handle_angle", "arm_s", "arm_e", "arm_w"]
    cols += ["arm_s_rate", "arm_e_rate", "arm_w_rate", "arm_s_acc", "arm_e_acc", "arm_w_acc"]
    return cols


class TestBaseMotionFromTrajectory:
    def test_half_step_grid(self):
        base = base_motion_from_trajectory(ARM, ROD, TABLE1, 1e-3, 0.5)
        assert base.n_steps == 500
        assert base.theta.size == 1001
        t = np.arange(1001) * 0.5e-3
        hk = hand_kinematics(ARM, *TABLE1.evaluate(t))
        np.testing.assert_allclose(base.theta, hk.handle_angle, rtol=0)
        np.testing.assert_allclose(base.ax, hk.wrist_acc[:, 0], rtol=0)
        np.testing.assert_allclose(base.y, hk.wrist_pos[:, 1], rtol=0)

    @pytest.mark.parametrize(("dt", "dur"), [(0.0, 1.0), (-1e-3, 1.0), (1e-3, 0.0), (1e-3, 1e-4)])
    def test_exceptions(self, dt, dur):
        with pytest.raises(ConfigError, match=r"(dt_s|duration_s)"):
            base_motion_from_trajectory(ARM, ROD, TABLE1, dt, dur)


class TestSimulateCast:
    def test_initial_state(self, table1_result):
        r = table1_result
        np.testing.assert_allclose(r.theta[0], static_equilibrium(ROD, 0.0), atol=1e-12)
        _, qd0, _ = TABLE1.evaluate([0.0])
        np.testing.assert_allclose(r.omega[0], np.full(ROD.n_links, qd0[0, 2]), rtol=1e-15)

    def test_geometry(self, table1_result):
        r = table1_result
        assert r.t.size == 1201 and r.t[-1] == pytest.approx(1.2)
        hk = hand_kinematics(ARM, r.q, r.qd, r.qdd)
        np.testing.assert_allclose(r.joint_x[:, 0], hk.wrist_pos[:, 0], atol=1e-15)
        np.testing.assert_allclose(r.elbow_y, hk.elbow_pos[:, 1], atol=1e-15)
        np.testing.assert_allclose(r.theta[:, 0], hk.handle_angle, atol=1e-15)
        seg = np.hypot(np.diff(r.joint_x, axis=1), np.diff(r.joint_y, axis=1))
        np.testing.assert_allclose(seg, np.broadcast_to(ROD.length, seg.shape), rtol=1e-12)
        # At t = 0 the straight-out arm and the barely drooping rod reach
        # 0.55 m + 2.658 m along +x.
        assert r.tip_x[0] == pytest.approx(0.55 + ROD.total_length, abs=0.01)

    def test_arm_holds_after_t_end(self, table1_result):
        r = table1_result
        after = r.t > TABLE1.t_end
        np.testing.assert_allclose(
            r.q[after], np.broadcast_to(r.q[after][0], r.q[after].shape), rtol=0
        )
        assert np.all(r.qd[after] == 0) and np.all(r.qdd[after] == 0)
        np.testing.assert_allclose(r.theta[after, 0], TABLE1.evaluate([0.8])[0][0, 2], rtol=0)

    def test_sampled_matches_gaussian(self, table1_result):
        # The 1 kHz table reproduces the motion to ~1e-15 rad, so the rod
        # motions agree to rounding (tolerance 1e-9 m on the tip).
        s = SampledTrajectory.from_gaussian(TABLE1, 1e-3)
        r = simulate_cast(ROD, ARM, s, dt_s=1e-3, duration_s=1.2)
        np.testing.assert_allclose(r.tip_x, table1_result.tip_x, atol=1e-9)
        np.testing.assert_allclose(r.tip_y, table1_result.tip_y, atol=1e-9)
        assert r.metadata["cast"]["kind"] == "sampled"

    def test_relative_reading_same_motion(self):
        # The forward cast re-expressed as relative joint angles, under the
        # relative reading, is the same physical motion.
        s = SampledTrajectory.from_gaussian(FORWARD, 1e-3)
        rel = SampledTrajectory(s.t, *(from_link_angles("relative", a) for a in (s.q, s.qd, s.qdd)))
        a = simulate_cast(ROD, ARM, s, duration_s=1.0)
        b = simulate_cast(ROD, replace(ARM, angle_reading="relative"), rel, duration_s=1.0)
        np.testing.assert_allclose(b.joint_x, a.joint_x, atol=1e-9)
        np.testing.assert_allclose(b.joint_y, a.joint_y, atol=1e-9)
        assert b.metadata["arm"]["angle_reading"] == "relative"

    def test_minimal_protocol_object(self):
        # Any object with name, t_end_s and evaluate() is a cast (to_dict optional).
        class Minimal:
            name = "mine"
            t_end_s = 0.8

            def evaluate(self, t):
                return TABLE1.evaluate(t)

        assert isinstance(Minimal(), JointTrajectory)
        r = simulate_cast(ROD, ARM, Minimal(), duration_s=0.1)
        assert r.metadata["cast"] == {"kind": "Minimal", "name": "mine", "t_end_s": 0.8}

    def test_metadata(self, table1_result):
        m = table1_result.metadata
        assert m["version"] == __version__
        assert m["cast"]["name"] == "table1"
        assert m["dt_s"] == 1e-3 and m["duration_s"] == pytest.approx(1.2)
        assert m["rod"]["length_m"][0] == pytest.approx(0.328)
        json.dumps(m, allow_nan=False)

    def test_to_frame_columns(self, table1_result):
        df = table1_result.to_frame()
        assert list(df.columns) == expected_columns(ROD.n_links)
        assert all(df[c].dtype == np.float64 for c in df.columns)
        assert np.all(np.diff(df["t"]) > 0)
        np.testing.assert_allclose(df["handle_angle"], df["theta_1"], rtol=0)


class TestSimulateCasts:
    def test_batch_equals_single(self, table1_result):
        rs = simulate_casts(ROD, ARM, [TABLE1, FORWARD], dt_s=1e-3, duration_s=1.2)
        assert len(rs) == 2
        np.testing.assert_allclose(rs[0].theta, table1_result.theta, atol=1e-12)
        single = simulate_cast(ROD, ARM, FORWARD, dt_s=1e-3, duration_s=1.2)
        np.testing.assert_allclose(rs[1].joint_y, single.joint_y, atol=1e-12)
        assert rs[1].metadata["cast"]["name"] == "forward"

    def test_empty(self):
        assert simulate_casts(ROD, ARM, []) == []


class TestReadSimParquet:
    def test_round_trip(self, table1_result, tmp_path):
        p = tmp_path / "out" / "sim.parquet"
        table1_result.to_parquet(p, {"note": "test"})
        df, meta = read_sim_parquet(p)
        pd.testing.assert_frame_equal(df, table1_result.to_frame())
        assert meta["note"] == "test"
        assert meta["cast"] == table1_result.metadata["cast"]
        assert meta["arm"]["upper_arm_length_m"] == pytest.approx(0.30)
        assert [f.name for f in p.parent.iterdir()] == ["sim.parquet"]  # no temp file left

    def test_not_a_sim_file(self, tmp_path):
        p = tmp_path / "other.parquet"
        pd.DataFrame({"t": [0.0, 1.0]}).to_parquet(p)
        with pytest.raises(SimulationError, match=r"other\.parquet: not a flycast simulation"):
            read_sim_parquet(p)

    def test_not_parquet(self, tmp_path):
        p = tmp_path / "x.parquet"
        p.write_text("hello")
        with pytest.raises(SimulationError, match="not a readable Parquet"):
            read_sim_parquet(p)


class TestSimulationSettings:
    def test_defaults(self):
        s = SimulationSettings.from_config(CFG["simulation"])
        assert (s.dt_s, s.duration_s, s.cast) == (0.001, 2.0, "table1")

    @pytest.mark.parametrize(
        ("key", "value", "match"),
        [
            ("dt_s", 0.0, r"simulation\.dt_s must be > 0"),
            ("duration_s", -2.0, r"simulation\.duration_s must be > 0"),
            ("duration_s", 0.0001, r"simulation\.duration_s must be >= simulation\.dt_s"),
            ("cast", 3, r"simulation\.cast must be a cast name"),
            ("steps", 3, r"unknown config key simulation\.steps"),
        ],
        ids=["zero-dt", "negative-duration", "short", "cast-type", "unknown"],
    )
    def test_exceptions(self, key, value, match):
        with pytest.raises(ConfigError, match=match):
            SimulationSettings.from_config(dict(CFG["simulation"], **{key: value}))
