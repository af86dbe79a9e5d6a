"""Tests of flycast_analysis.sim: arm parameters and closed-form hand kinematics."""

from __future__ import annotations

import numpy as np
import pytest

from flycast_analysis.config import load_config
from flycast_analysis.errors import ConfigError, TrajectoryError
from flycast_analysis.sim import ArmParams, from_link_angles, hand_kinematics, to_link_angles

ARM_ABS = ArmParams(0.30, 0.25, "absolute")
ARM_REL = ArmParams(0.30, 0.25, "relative")


def _smooth_q(t):
    """A smooth test motion (s, e, w) [rad] with closed-form derivatives."""
    a = np.array([0.3, 0.7, 1.1])
    w = np.array([2.0, 3.0, 5.0])
    p = np.array([0.1, 0.5, 1.7])
    tt = np.asarray(t)[..., None]
    q = a * np.sin(w * tt + p)
    qd = a * w * np.cos(w * tt + p)
    qdd = -a * w * w * np.sin(w * tt + p)
    return q, qd, qdd


class TestArmParamsFromConfig:
    def test_defaults(self):
        arm = ArmParams.from_config(load_config()["arm"])
        assert arm.upper_arm_length == pytest.approx(0.30)
        assert arm.forearm_length == pytest.approx(0.25)
        assert arm.angle_reading == "absolute"
        assert arm.to_dict()["forearm_length_m"] == pytest.approx(0.25)

    @pytest.mark.parametrize(
        ("key", "value", "match"),
        [
            ("forearm_length_m", -0.25, r"arm\.forearm_length_m must be > 0, got -0\.25"),
            ("upper_arm_length_m", 0.0, r"arm\.upper_arm_length_m must be > 0, got 0\.0"),
            ("angle_reading", "joint", r"arm\.angle_reading must be one of absolute, relative"),
            ("shoulder_height_m", -1.0, r"arm\.shoulder_height_m must be >= 0"),
            ("forearm_length_m", "long", r"arm\.forearm_length_m must be a number"),
        ],
        ids=["negative-forearm", "zero-upper", "bad-reading", "negative-height", "text"],
    )
    def test_exceptions(self, key, value, match):
        arm = dict(load_config()["arm"], **{key: value})
        with pytest.raises(ConfigError, match=match):
            ArmParams.from_config(arm)

    def test_unknown_key(self):
        arm = dict(load_config()["arm"], hand_length_m=0.1)
        with pytest.raises(ConfigError, match=r"unknown config key arm\.hand_length_m"):
            ArmParams.from_config(arm)

    def test_missing_key(self):
        arm = dict(load_config()["arm"])
        del arm["forearm_length_m"]
        with pytest.raises(ConfigError, match=r"missing config key arm\.forearm_length_m"):
            ArmParams.from_config(arm)


class TestToLinkAngles:
    def test_relative_is_cumulative(self):
        q = np.array([0.1, 0.2, 0.3])
        np.testing.assert_allclose(to_link_angles("relative", q), [0.1, 0.3, 0.6], rtol=1e-15)
        np.testing.assert_allclose(to_link_angles("absolute", q), q, rtol=0)

    @pytest.mark.parametrize("reading", ["absolute", "relative"])
    def test_inverse(self, reading):
        q = np.random.default_rng(1).normal(size=(7, 3))
        np.testing.assert_allclose(
            from_link_angles(reading, to_link_angles(reading, q)), q, atol=1e-15
        )

    def test_section61_readings(self):
        # The docstring's argument for the absolute default, as numbers [deg].
        start, end = np.array([10.0, 60.0, 95.0]), np.array([30.0, 90.0, 130.0])
        assert to_link_angles("absolute", start)[2] == 95.0
        assert to_link_angles("absolute", end)[2] == 130.0
        assert to_link_angles("relative", start)[2] == 165.0
        assert to_link_angles("relative", end)[2] == 250.0


class TestHandKinematics:
    def test_straight_arm(self):
        hk = hand_kinematics(ARM_ABS, np.zeros(3), np.zeros(3), np.zeros(3))
        np.testing.assert_allclose(hk.elbow_pos, [0.30, 0.0], atol=1e-15)
        np.testing.assert_allclose(hk.wrist_pos, [0.55, 0.0], atol=1e-15)
        np.testing.assert_allclose(hk.wrist_vel, [0.0, 0.0], atol=0)
        assert hk.handle_angle == 0.0

    def test_right_angles(self):
        # Upper arm along +x, forearm straight up, hand pointing back (-x).
        q_abs = np.radians([0.0, 90.0, 180.0])
        q_rel = np.radians([0.0, 90.0, 90.0])
        for arm, q in ((ARM_ABS, q_abs), (ARM_REL, q_rel)):
            hk = hand_kinematics(arm, q, np.zeros(3), np.zeros(3))
            np.testing.assert_allclose(hk.elbow_pos, [0.30, 0.0], atol=1e-15)
            np.testing.assert_allclose(hk.wrist_pos, [0.30, 0.25], atol=1e-15)
            assert hk.handle_angle == pytest.approx(np.pi)

    def test_rigid_rotation_known_answer(self):
        # The whole straight arm spinning at w about the shoulder: the wrist at
        # radius R moves at R w and accelerates centripetally at R w^2.
        w, r = 2.0, 0.55
        hk = hand_kinematics(ARM_ABS, np.zeros(3), np.full(3, w), np.zeros(3))
        np.testing.assert_allclose(hk.wrist_vel, [0.0, r * w], rtol=1e-14)
        np.testing.assert_allclose(hk.wrist_acc, [-r * w * w, 0.0], rtol=1e-14, atol=1e-15)
        # Relative reading: only the shoulder joint turns.
        hk_rel = hand_kinematics(ARM_REL, np.zeros(3), [w, 0.0, 0.0], np.zeros(3))
        np.testing.assert_allclose(hk_rel.wrist_acc, hk.wrist_acc, rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(hk_rel.link_rate, hk.link_rate, rtol=0)

    @pytest.mark.parametrize("arm", [ARM_ABS, ARM_REL], ids=["absolute", "relative"])
    def test_derivatives_match_finite_differences(self, arm):
        # Central differences, step h = 1e-5 s: truncation error ~ h^2 |x'''| / 6
        # ~ 1e-9 for these motions (|x'''| < 100 m/s^3), rounding ~ 1e-16 / h
        # ~ 1e-11; tolerance 1e-7 [m/s, m/s^2] leaves a wide margin.
        h = 1e-5
        t = np.linspace(0.0, 2.0, 41)

        def kin(tt):
            return hand_kinematics(arm, *_smooth_q(tt))

        k0, kp, km = kin(t), kin(t + h), kin(t - h)
        for pos, vel, acc in (
            ("elbow_pos", "elbow_vel", "elbow_acc"),
            ("wrist_pos", "wrist_vel", "wrist_acc"),
            ("link_angle", "link_rate", "link_acc"),
        ):
            fd_v = (getattr(kp, pos) - getattr(km, pos)) / (2 * h)
            fd_a = (getattr(kp, vel) - getattr(km, vel)) / (2 * h)
            np.testing.assert_allclose(getattr(k0, vel), fd_v, atol=1e-7, err_msg=vel)
            np.testing.assert_allclose(getattr(k0, acc), fd_a, atol=1e-7, err_msg=acc)

    def test_readings_agree_on_same_link_angles(self):
        q, qd, qdd = _smooth_q(np.linspace(0, 1, 11))
        a = hand_kinematics(ARM_ABS, q, qd, qdd)
        r = hand_kinematics(
            ARM_REL,
            from_link_angles("relative", q),
            from_link_angles("relative", qd),
            from_link_angles("relative", qdd),
        )
        for name in ("wrist_pos", "wrist_vel", "wrist_acc", "elbow_acc", "link_angle"):
            np.testing.assert_allclose(getattr(r, name), getattr(a, name), atol=1e-14)

    def test_batch_shape(self):
        q = np.zeros((4, 5, 3))
        hk = hand_kinematics(ARM_ABS, q, q, q)
        assert hk.wrist_pos.shape == (4, 5, 2)
        assert hk.handle_angle.shape == (4, 5)

    def test_exceptions(self):
        with pytest.raises(TrajectoryError, match="last axis of 3"):
            hand_kinematics(ARM_ABS, np.zeros(2), np.zeros(2), np.zeros(2))
        with pytest.raises(TrajectoryError, match="share a shape"):
            hand_kinematics(ARM_ABS, np.zeros((2, 3)), np.zeros(3), np.zeros(3))
