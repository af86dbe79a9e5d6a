"""Tests of flycast_analysis.io robot controller files: settings, the map, resampling,
the move-to-start segment, the CSV and ROS 2 YAML formats, the round trip and the command."""

from __future__ import annotations

import copy
import json
import math
import re

import numpy as np
import pytest
import yaml

from flycast_analysis.cli import main
from flycast_analysis.config import default_config, load_config
from flycast_analysis.errors import ConfigError, TrajectoryError
from flycast_analysis.io import (
    MAX_ROS2_POINTS,
    MAX_TRAJECTORY_ROWS,
    ROUND_TRIP_TOL,
    JointLimits,
    RobotSettings,
    RobotTrajectory,
    check_robot_trajectory,
    check_trajectory,
    controller_limits,
    convention_matrix,
    csv_columns,
    export_robot_trajectory,
    from_controller,
    move_to_start,
    parse_robot_trajectory,
    read_robot_trajectory,
    render_robot_trajectory,
    round_trip_error,
    to_controller,
    write_robot_trajectory,
    write_trajectory_csv,
)
from flycast_analysis.io._robot_formats import _yaml_float
from flycast_analysis.sim import SampledTrajectory, cast_from_config, from_link_angles
from flycast_analysis.sim import to_link_angles as sim_to_link

D = np.deg2rad
#: Test limits in the config's layout (as tests/test_io_trajectory.py), link angles.
LIMITS_CFG = {
    "controller_rate_hz": 1000,
    **{
        joint: {
            "angle_min_deg": -30.0,
            "angle_max_deg": 200.0,
            "velocity_max_deg_s": 720.0,
            "acceleration_max_deg_s2": 20000.0,
            "jerk_max_deg_s3": 1.0e5,
        }
        for joint in ("shoulder", "elbow")
    },
    "wrist": {
        "angle_min_deg": -90.0,
        "angle_max_deg": 270.0,
        "velocity_max_deg_s": 1080.0,
        "acceleration_max_deg_s2": 36000.0,
        "jerk_max_deg_s3": 1.0e6,
    },
}
ROBOT_CFG = default_config()["robot"]


@pytest.fixture
def limits():
    return JointLimits.from_config(LIMITS_CFG)


def _settings(**kw):
    section = dict(copy.deepcopy(ROBOT_CFG), **kw)
    return RobotSettings.from_config(section)


def _move(n=801, rate=1000.0):
    """A rest-to-rest move in link angles: q0 + A s(t / T), s = 10u^3 - 15u^4 + 6u^5 [rad]."""
    t = np.arange(n) / rate
    T = t[-1]
    amp = np.array([0.2, 0.5, 1.0]) * (T / 0.8) ** 3
    q0 = np.array([0.1, 0.8, 1.2])
    u = (t / T)[:, None]
    q = q0 + amp * (10 * u**3 - 15 * u**4 + 6 * u**5)
    qd = amp * (30 * u**2 - 60 * u**3 + 30 * u**4) / T
    qdd = amp * (60 * u - 180 * u**2 + 120 * u**3) / T**2
    return SampledTrajectory(t, q, qd, qdd, name="move")


# --------------------------------------------------------------------- settings
class TestRobotSettings:
    def test_defaults(self):
        st = RobotSettings.from_config(ROBOT_CFG)
        assert st.joint_names == ("shoulder", "elbow", "wrist")
        assert st.convention == "joint" and st.rate_hz is None and st.move_to_start_s == 0.0
        np.testing.assert_array_equal(st.signs, [1.0, 1.0, 1.0])
        np.testing.assert_array_equal(st.zero_offsets_rad, np.zeros(3))
        assert st.to_dict() == RobotSettings().to_dict()  # the dataclass defaults: the config

    def test_units_and_round_trip(self):
        st = _settings(
            zero_offsets_deg=[90, -10, 5.5],
            home_deg=[30, 0, -45],
            signs=[-1, 1, -1],
            rate_hz=500,
            move_to_start_s=1.5,
        )
        np.testing.assert_allclose(st.zero_offsets_rad, D([90, -10, 5.5]), rtol=1e-15)
        np.testing.assert_allclose(st.home_rad, D([30, 0, -45]), rtol=1e-15)
        back = RobotSettings.from_config(st.to_dict())
        assert back.to_dict() == st.to_dict()
        assert st.rate_for(JointLimits.from_config(LIMITS_CFG)) == 500.0
        assert _settings().rate_for(JointLimits.from_config(LIMITS_CFG)) == 1000.0

    def test_frozen(self):
        st = _settings()
        with pytest.raises(AttributeError):
            st.convention = "link"  # type: ignore[misc]
        with pytest.raises(ValueError, match="read-only"):
            st.signs[0] = -1.0

    @pytest.mark.parametrize(
        ("change", "match"),
        [
            ({"joint_names": ["a", "b"]}, r"robot\.joint_names must be 3 distinct"),
            ({"joint_names": ["a", "a", "b"]}, r"robot\.joint_names"),
            ({"joint_names": ["a", "b c", "d"]}, r"robot\.joint_names.*'b c'"),
            ({"joint_names": ["a", "b", 3]}, r"robot\.joint_names"),
            ({"convention": "polar"}, r"robot\.convention must be one of link, joint.*polar"),
            ({"signs": [1, 0, 1]}, r"robot\.signs\[1\] must be 1 or -1, got 0"),
            ({"signs": [1, 1, 2]}, r"robot\.signs\[2\].*got 2"),
            ({"signs": [True, 1, 1]}, r"robot\.signs\[0\].*True"),
            ({"signs": [1, 1]}, r"robot\.signs must be a list of 3"),
            ({"zero_offsets_deg": [0, 400, 0]}, r"robot\.zero_offsets_deg\[1\].*400"),
            ({"zero_offsets_deg": [0, 0, math.nan]}, r"robot\.zero_offsets_deg\[2\].*nan"),
            ({"home_deg": [0, "up", 0]}, r"robot\.home_deg\[1\].*'up'"),
            ({"rate_hz": 0}, r"robot\.rate_hz must be a number > 0.*got 0"),
            ({"rate_hz": -1000.0}, r"robot\.rate_hz.*-1000"),
            ({"rate_hz": "fast"}, r"robot\.rate_hz.*'fast'"),
            ({"move_to_start_s": -1.0}, r"robot\.move_to_start_s must be a number >= 0.*-1"),
            ({"move_to_start_s": math.inf}, r"robot\.move_to_start_s.*inf"),
            ({"colour": "red"}, r"unknown config key robot\.colour"),
        ],
        ids=[
            "names-2",
            "names-dup",
            "names-space",
            "names-int",
            "convention",
            "sign-0",
            "sign-2",
            "sign-bool",
            "signs-2",
            "offset-400",
            "offset-nan",
            "home-text",
            "rate-0",
            "rate-neg",
            "rate-text",
            "move-neg",
            "move-inf",
            "unknown",
        ],
    )
    def test_exceptions(self, change, match):
        with pytest.raises(ConfigError, match=match) as info:
            RobotSettings.from_config(dict(ROBOT_CFG, **change))
        assert "\n" not in str(info.value)

    def test_missing_key(self):
        section = dict(ROBOT_CFG)
        del section["signs"]
        with pytest.raises(ConfigError, match=r"missing config key robot\.signs"):
            RobotSettings.from_config(section)


# ----------------------------------------------------------------------- the map
class TestConventionMap:
    def test_known_answers(self):
        """Hand-computed: link angles 10, 40, 100 deg are joint angles 10, 30, 60 deg."""
        link = D([10.0, 40.0, 100.0])
        np.testing.assert_allclose(convention_matrix("link", "joint") @ link, D([10, 30, 60]))
        np.testing.assert_allclose(convention_matrix("joint", "link") @ D([10, 30, 60]), link)
        np.testing.assert_array_equal(convention_matrix("link", "link"), np.eye(3))
        m = convention_matrix("joint", "link") @ convention_matrix("link", "joint")
        np.testing.assert_array_equal(m, np.eye(3))

    def test_agrees_with_the_simulator(self):
        rng = np.random.default_rng(1)
        a = rng.uniform(-3, 3, (50, 3))
        np.testing.assert_allclose(
            a @ convention_matrix("joint", "link").T, sim_to_link("relative", a), rtol=0, atol=1e-15
        )
        np.testing.assert_allclose(
            a @ convention_matrix("link", "joint").T,
            from_link_angles("relative", a),
            rtol=0,
            atol=1e-15,
        )

    def test_offsets_and_signs(self):
        """controller = sign (angle - offset): joint (10, 30, 60) deg with offsets (90, -10, 5),
        signs (-1, 1, -1) reads (80, 40, -55) deg; rates (1, 1, 1) read (-1, 1, -1)."""
        st = _settings(zero_offsets_deg=[90, -10, 5], signs=[-1, 1, -1])
        c, cd, cdd = to_controller(st, "link", D([10, 40, 100]), D([1, 2, 3]), D([0, 5, 5]))
        np.testing.assert_allclose(np.rad2deg(c), [80.0, 40.0, -55.0], atol=1e-12)
        np.testing.assert_allclose(np.rad2deg(cd), [-1.0, 1.0, -1.0], atol=1e-12)
        np.testing.assert_allclose(np.rad2deg(cdd), [0.0, 5.0, 0.0], atol=1e-12)
        q, qd, _ = from_controller(st, "link", c, cd, cdd)
        np.testing.assert_allclose(np.rad2deg(q), [10, 40, 100], atol=1e-12)
        np.testing.assert_allclose(np.rad2deg(qd), [1, 2, 3], atol=1e-12)

    @pytest.mark.parametrize("source", ["link", "joint"])
    @pytest.mark.parametrize("target", ["link", "joint"])
    def test_inverse(self, source, target):
        st = _settings(convention=target, zero_offsets_deg=[12, -170, 33], signs=[1, -1, -1])
        rng = np.random.default_rng(2)
        q, qd, qdd = rng.uniform(-4, 4, (3, 40, 3))
        back = from_controller(st, source, *to_controller(st, source, q, qd, qdd))
        for b, a in zip(back, (q, qd, qdd), strict=True):
            np.testing.assert_allclose(b, a, rtol=0, atol=1e-14)


class TestControllerLimits:
    def test_offset_and_sign_exact(self, limits):
        """shoulder [-30, 200] deg, offset 90, sign -1: -(a - 90) spans [-110, 120] deg."""
        st = _settings(convention="link", zero_offsets_deg=[90, 0, 0], signs=[-1, 1, 1])
        c = controller_limits(limits, st, "link")
        np.testing.assert_allclose(np.rad2deg(c.angle_min_rad), [-110, -30, -90], atol=1e-12)
        np.testing.assert_allclose(np.rad2deg(c.angle_max_rad), [120, 200, 270], atol=1e-12)
        np.testing.assert_allclose(c.velocity_max_rad_s, limits.velocity_max_rad_s, rtol=1e-15)
        assert c.controller_rate_hz == 1000.0

    def test_link_to_joint_bounding_box(self, limits):
        """elbow joint = link_e - link_s in [-30 - 200, 200 + 30] deg, at most 720 + 720 deg/s."""
        c = controller_limits(limits, _settings(convention="joint"), "link")
        np.testing.assert_allclose(np.rad2deg(c.angle_min_rad), [-30, -230, -290], atol=1e-12)
        np.testing.assert_allclose(np.rad2deg(c.angle_max_rad), [200, 230, 300], atol=1e-12)
        np.testing.assert_allclose(np.rad2deg(c.velocity_max_rad_s), [720, 1440, 1800])
        np.testing.assert_allclose(np.rad2deg(c.jerk_max_rad_s3), [1e5, 2e5, 1.1e6])

    def test_joint_to_link_bounding_box(self, limits):
        c = controller_limits(limits, _settings(convention="link", rate_hz=250), "joint")
        np.testing.assert_allclose(np.rad2deg(c.angle_min_rad), [-30, -60, -150], atol=1e-12)
        np.testing.assert_allclose(np.rad2deg(c.angle_max_rad), [200, 400, 670], atol=1e-12)
        assert c.controller_rate_hz == 250.0


# ------------------------------------------------------------------ resampling
@pytest.fixture(scope="module")
def gaussian():
    """The Table 1 cast and its 1 kHz samples."""
    cast = cast_from_config(load_config(), "table1")
    return cast, SampledTrajectory.from_gaussian(cast, 1e-3)


class TestResampling:
    def test_same_rate_rows_are_the_source_rows(self, limits):
        src = _move()
        ex = export_robot_trajectory(src, _settings(convention="link"), limits, "link")
        assert ex.trajectory.time_ns.size == src.t.size + 1  # and the hold
        np.testing.assert_array_equal(ex.trajectory.time_ns, np.arange(802) * 1_000_000)
        np.testing.assert_allclose(ex.q[:-1], src.q, rtol=0, atol=1e-15)
        np.testing.assert_allclose(ex.qd[:-1], src.qd, rtol=0, atol=1e-12)
        np.testing.assert_allclose(ex.qdd[:-1], src.qdd, rtol=0, atol=1e-9)
        # the hold: the last angles, velocity and acceleration exactly 0
        np.testing.assert_array_equal(ex.q[-1], src.q[-1])
        assert not ex.qd[-1].any() and not ex.qdd[-1].any()

    @pytest.mark.parametrize("rate", [800.0, 1250.0, 2000.0])
    def test_other_rate_matches_the_closed_form(self, gaussian, limits, rate):
        """The 1 kHz samples of the Table 1 cast resampled: the closed form within the Hermite
        bound (measured 7e-16 rad, 1.3e-12 rad/s, 7e-9 rad/s^2)."""
        cast, src = gaussian
        ex = export_robot_trajectory(
            src, _settings(convention="link", rate_hz=rate), limits, "link"
        )
        t = ex.trajectory.t_s
        inside = t <= cast.t_end
        q, qd, qdd = cast.evaluate(t[inside])
        assert np.abs(ex.q[inside] - q).max() < 1e-14
        assert np.abs(ex.qd[inside] - qd).max() < 1e-10
        assert np.abs(ex.qdd[inside] - qdd).max() < 1e-6
        np.testing.assert_allclose(np.diff(ex.trajectory.time_ns), 1e9 / rate)

    @pytest.mark.parametrize("rate", [800.0, 1250.0])
    def test_velocity_is_the_derivative_of_the_angle(self, gaussian, limits, rate):
        """Central differences of the resampled angle match its velocity within J h^2 / 6 (J the
        largest |jerk|, from the resampled acceleration), and of the velocity the acceleration
        within J h / 2: theta, theta-dot and theta-ddot stay one consistent motion."""
        cast, src = gaussian
        ex = export_robot_trajectory(
            src, _settings(convention="link", rate_hz=rate), limits, "link"
        )
        h = 1.0 / rate
        k = ex.trajectory.t_s[1:-1] < cast.t_end - h  # the interior rows of the cast
        jerk = np.abs(np.diff(ex.qdd, axis=0)).max(axis=0) / h
        dq = (ex.q[2:] - ex.q[:-2]) / (2 * h)
        dqd = (ex.qd[2:] - ex.qd[:-2]) / (2 * h)
        assert np.all(np.abs(dq - ex.qd[1:-1])[k] <= jerk * h**2 / 6 * 1.01 + 1e-12)
        assert np.all(np.abs(dqd - ex.qdd[1:-1])[k] <= jerk * h / 2 * 1.01 + 1e-9)


# ---------------------------------------------------------------- move to start
class TestMoveToStart:
    def test_none(self, limits):
        first = (np.zeros(3), np.zeros(3), np.zeros(3))
        assert move_to_start(_settings(), limits, "link", first, 1000.0) is None

    def test_rest_to_rest_known_answer(self, limits):
        """From home at rest to a first row at rest over 2 s: the quintic 10u^3 - 15u^4 + 6u^5,
        halfway at velocity 15/8 D/T, peak acceleration 10/sqrt(3) D/T^2, jerk 60 D/T^3."""
        st = _settings(convention="link", home_deg=[0, 10, 20], move_to_start_s=2.0)
        q0 = D([30.0, 40.0, 110.0])
        seg = move_to_start(st, limits, "link", (q0, np.zeros(3), np.zeros(3)), 1000.0)
        assert seg.duration_s == 2.0 and not seg.lengthened
        dist = q0 - D([0, 10, 20])
        q, qd, qdd = seg.evaluate([0.0, 1.0, 2.0])
        np.testing.assert_allclose(q, [D([0, 10, 20]), D([0, 10, 20]) + dist / 2, q0], atol=1e-15)
        np.testing.assert_allclose(qd[1], 15 / 8 * dist / 2.0, rtol=1e-12)
        np.testing.assert_allclose(qd[[0, 2]], 0.0, atol=1e-15)
        np.testing.assert_allclose(qdd[[0, 2]], 0.0, atol=1e-14)
        ext = seg.extrema()
        np.testing.assert_allclose(ext["acceleration"][1], 10 / math.sqrt(3) * dist / 4, rtol=1e-9)
        np.testing.assert_allclose(ext["jerk"][1], 60 * dist / 8, rtol=1e-9)
        np.testing.assert_allclose(ext["angle"][0], D([0, 10, 20]), atol=1e-15)

    def test_lengthened_to_the_limits(self, limits):
        """0.05 s for 180 deg is far too short: the segment is lengthened, within every limit."""
        st = _settings(convention="link", home_deg=[180, 0, 0], move_to_start_s=0.05)
        q0 = D([0.0, 0.0, 0.0])
        seg = move_to_start(st, limits, "link", (q0, np.zeros(3), np.zeros(3)), 1000.0)
        assert seg.lengthened and seg.configured_s == 0.05
        d = math.pi
        lower = max(
            15 / 8 * d / D(720),
            math.sqrt(10 / math.sqrt(3) * d / D(20000)),
            (60 * d / D(1e5)) ** (1 / 3),
        )
        assert lower <= seg.duration_s <= 1.03 * lower + 1e-3  # the 2 % steps
        ext = seg.extrema()
        assert np.all(
            np.maximum(-ext["velocity"][0], ext["velocity"][1])
            <= limits.velocity_max_rad_s * (1 + 1e-12)
        )
        assert np.all(
            np.maximum(-ext["jerk"][0], ext["jerk"][1]) <= limits.jerk_max_rad_s3 * (1 + 1e-12)
        )
        assert round(seg.duration_s * 1000) == seg.duration_s * 1000  # on the controller's grid

    def test_join_is_c2_with_a_moving_first_row(self, limits):
        """A first row not quite at rest (0.3 deg/s, 50 deg/s^2): the segment ends in it."""
        st = _settings(convention="link", home_deg=[5, 5, 5], move_to_start_s=1.0)
        first = (D([10.0, 20.0, 30.0]), D([0.3, -0.2, 0.1]), D([50.0, 0.0, -20.0]))
        seg = move_to_start(st, limits, "link", first, 1000.0)
        q, qd, qdd = seg.evaluate([0.0, seg.duration_s])
        for got, want in zip((q[1], qd[1], qdd[1]), first, strict=True):
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(q[0], D([5, 5, 5]), atol=1e-15)
        assert not qd[0].any() and not qdd[0].any()

    def test_home_outside_the_limits(self, limits):
        """Home 250 deg of shoulder is outside limits.shoulder [-30, 200] deg."""
        st = _settings(convention="link", home_deg=[250, 0, 0], move_to_start_s=1.0)
        with pytest.raises(
            ConfigError,
            match=r"robot\.home_deg .*shoulder at 250 deg.*outside "
            r"limits\.shoulder \[-30, 200\] deg",
        ):
            move_to_start(st, limits, "link", (np.zeros(3),) * 3, 1000.0)

    def test_in_the_export_within_limits_and_at_rest(self, limits):
        """The whole exported file, segment included, passes check_trajectory in both
        conventions: the segment starts at home at rest and the file ends at rest."""
        st = _settings(
            home_deg=[20, -10, 30],
            move_to_start_s=0.5,
            zero_offsets_deg=[0, 0, 90],
            signs=[1, -1, 1],
        )
        ex = export_robot_trajectory(_move(), st, limits, "link")
        m = ex.first_source_row
        assert m == round(ex.move_to_start.duration_s * 1000) > 0
        tr = ex.trajectory
        np.testing.assert_allclose(tr.positions[0], D([20, -10, 30]), atol=1e-15)
        assert not tr.velocities[0].any() and not tr.accelerations[0].any()
        assert not tr.velocities[-1].any() and not tr.accelerations[-1].any()
        own = controller_limits(limits, st, "link")
        assert (
            check_trajectory(tr.t_s, tr.positions, tr.velocities, tr.accelerations, own, 1000.0)
            == []
        )
        assert (
            check_trajectory(
                tr.t_s[: m + 1], ex.q[: m + 1], ex.qd[: m + 1], ex.qdd[: m + 1], limits, 1000.0
            )
            == []
        )


# ---------------------------------------------------------------------- formats
class TestFormats:
    @pytest.fixture
    def export(self, limits):
        st = _settings(
            joint_names=["j_1", "on", "null"],
            home_deg=[20, -10, 30],
            move_to_start_s=0.3,
            zero_offsets_deg=[10, 0, -20],
            signs=[-1, 1, 1],
        )
        return export_robot_trajectory(_move(401), st, limits, "link")

    def test_ros2_yaml_fields_and_types(self, export):
        """yaml.safe_load (what ros2 topic pub reads the message with) gives a JointTrajectory."""
        doc = yaml.safe_load(render_robot_trajectory(export, "ros2", source="move.csv"))
        assert list(doc) == ["header", "joint_names", "points"]
        assert doc["header"] == {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""}
        assert doc["joint_names"] == ["j_1", "on", "null"]  # quoted: not True, not None
        assert len(doc["points"]) == export.trajectory.time_ns.size
        prev = -1
        for point in doc["points"]:
            assert list(point) == ["positions", "velocities", "accelerations", "time_from_start"]
            for key in ("positions", "velocities", "accelerations"):
                assert len(point[key]) == 3 and all(type(x) is float for x in point[key])
            d = point["time_from_start"]
            assert set(d) == {"sec", "nanosec"}
            assert type(d["sec"]) is int and type(d["nanosec"]) is int
            assert d["sec"] >= 0 and 0 <= d["nanosec"] < 1_000_000_000
            now = d["sec"] * 1_000_000_000 + d["nanosec"]
            assert now > prev
            prev = now
        # joint_trajectory_controller refuses a last point whose velocity is not 0
        assert doc["points"][-1]["velocities"] == [0.0, 0.0, 0.0]
        # a FollowJointTrajectory goal takes the same mapping as its `trajectory`
        assert {"trajectory": doc}["trajectory"]["points"][0]["time_from_start"] == {
            "sec": 0,
            "nanosec": 0,
        }

    @pytest.mark.parametrize(
        ("x", "text"),
        [
            (1e-05, "1.0e-05"),
            (1.5e-07, "1.5e-07"),
            (1e20, "1.0e+20"),
            (-0.0, "-0.0"),
            (5e-324, "5.0e-324"),
            (0.1, "0.1"),
            (-123.456, "-123.456"),
        ],
    )
    def test_yaml_floats_stay_floats(self, x, text):
        assert _yaml_float(x) == text
        back = yaml.safe_load(f"[{text}]")[0]
        assert type(back) is float and back == x and math.copysign(1, back) == math.copysign(1, x)

    def test_csv_header(self, export):
        text = render_robot_trajectory(export, "csv", source="move.csv")
        assert text.splitlines()[0].split(",") == csv_columns(["j_1", "on", "null"], "joint")
        assert csv_columns(["a", "b", "c"], "link")[1:4:2] == [
            "a_link_angle_rad",
            "c_link_angle_rad",
        ]
        assert text.splitlines()[0].endswith(",null_joint_acceleration_rad_s2")

    @pytest.mark.parametrize("fmt", ["csv", "ros2"])
    def test_round_trip(self, export, fmt, tmp_path):
        """Written, read back, mapped back: the source rows within 1e-9 rad (measured ~1e-16)."""
        out = tmp_path / f"robot.{fmt}"
        back = write_robot_trajectory(out, export, fmt, source="move.csv")
        read = read_robot_trajectory(out, fmt)
        np.testing.assert_array_equal(read.time_ns, back.time_ns)
        np.testing.assert_array_equal(read.positions, export.trajectory.positions)  # exact
        err = round_trip_error(read, export)
        assert max(err.values()) <= ROUND_TRIP_TOL
        assert err["angle_rad"] < 1e-14
        assert check_robot_trajectory(read, export) == []
        # the source part maps back to the source's own rows (same rate)
        src = _move(401)
        m = export.first_source_row
        q, qd, _ = from_controller(
            export.settings, "link", read.positions, read.velocities, read.accelerations
        )
        assert np.abs(q[m : m + 401] - src.q).max() <= 1e-9
        assert np.abs(qd[m : m + 401] - src.qd).max() <= 1e-9
        assert read.convention == "joint" and read.joint_names == ("j_1", "on", "null")

    @pytest.mark.parametrize("fmt", ["csv", "ros2"])
    def test_edited_file_refused(self, export, fmt, tmp_path):
        out = tmp_path / f"robot.{fmt}"
        write_robot_trajectory(out, export, fmt, source="move.csv")
        read = read_robot_trajectory(out, fmt)
        nudged = read.positions.copy()
        nudged[100, 1] += 1e-6
        bad = RobotTrajectory(
            read.time_ns,
            nudged,
            read.velocities,
            read.accelerations,
            read.joint_names,
            read.convention,
        )
        problems = check_robot_trajectory(bad, export)
        assert any("round trip" in p and "angles" in p and "1e-06" in p for p in problems)
        renamed = RobotTrajectory(
            read.time_ns,
            read.positions,
            read.velocities,
            read.accelerations,
            ("a", "b", "c"),
            "link",
        )
        problems = check_robot_trajectory(renamed, export)
        assert "robot.joint_names" in problems[0] and "robot.convention is 'joint'" in problems[1]
        short = RobotTrajectory(
            read.time_ns[:-1],
            read.positions[:-1],
            read.velocities[:-1],
            read.accelerations[:-1],
            read.joint_names,
            "joint",
        )
        assert check_robot_trajectory(short, export) == [
            f"{read.time_ns.size - 1} rows, the export has {read.time_ns.size}"
        ]

    @pytest.mark.parametrize(
        ("edit", "match"),
        [
            (
                lambda s: s.replace("nanosec: 2000000}", "nanosec: 2000000.5}", 1),
                r"points\[2\]\.time_from_start\.nanosec must be an integer",
            ),
            (
                lambda s: s.replace("nanosec: 1000000}", "nanosec: 1000000000}", 1),
                r"points\[1\]\.time_from_start\.nanosec must be an integer in \[0, 1e9\)",
            ),
            (
                lambda s: s.replace("- positions: [", "- positions: [1.0, ", 1),
                r"points\[0\]\.positions must be 3 finite numbers",
            ),
            (
                lambda s: re.sub(
                    r"velocities: \[[^\]]*\]", "velocities: [.nan, 0.0, 0.0]", s, count=1
                ),
                r"points\[0\]\.velocities must be 3 finite numbers, got \[nan, 0\.0, 0\.0\]",
            ),
            (
                lambda s: s.replace("accelerations: [", "accelerations: [yes, ", 1),
                r"points\[0\]\.accelerations must be 3 finite numbers",
            ),
            (
                lambda s: s.replace("  velocities:", "  speeds:", 1),
                r"points\[0\]: unknown field 'speeds'",
            ),
            (lambda s: s.replace('frame_id: ""', "frame_id: 3"), r"header\.frame_id"),
            (lambda s: s.replace("points:\n", "points:\n  bad: [\n"), r"not valid YAML"),
            (
                lambda s: s.replace("joint_names: [", 'joint_names: ["x", '),
                r"points\[0\]\.positions must be 4 finite numbers",
            ),
            (
                lambda s: s.replace("# angle convention: joint", "# angle convention: polar"),
                r"angle convention 'polar'",
            ),
        ],
        ids=[
            "nanosec-float",
            "nanosec-1e9",
            "positions-4",
            "velocity-nan",
            "acc-bool",
            "unknown-field",
            "frame-id",
            "bad-yaml",
            "names-4",
            "convention",
        ],
    )
    def test_ros2_reader_refusals(self, export, edit, match):
        text = edit(render_robot_trajectory(export, "ros2", source="move.csv"))
        with pytest.raises(TrajectoryError, match=match) as info:
            parse_robot_trajectory(text.encode(), "ros2", "r.yaml")
        assert str(info.value).startswith("r.yaml: ") and "\n" not in str(info.value)

    def test_ros2_without_convention_comment(self, export):
        text = render_robot_trajectory(export, "ros2", source="move.csv")
        bare = "\n".join(ln for ln in text.splitlines() if not ln.startswith("#")) + "\n"
        read = parse_robot_trajectory(bare.encode(), "ros2", "r.yaml")
        assert read.convention is None
        assert "states no angle convention" in check_robot_trajectory(read, export)[0]

    @pytest.mark.parametrize(
        ("edit", "match"),
        [
            (lambda h: h.replace("on_joint_angle_rad", "on_link_angle_rad"), r"both conventions"),
            (
                lambda h: h.replace("j_1_joint_velocity", "j_2_joint_velocity"),
                r"column 5: joint 'j_2' where the angle columns name 'j_1'",
            ),
            (
                lambda h: h.replace("_velocity_rad_s", "_velocity_deg_s", 1),
                r"column 5: expected <joint>_<joint\|link>_velocity_rad_s",
            ),
            (lambda h: h.replace("t_s,", "time,"), r"line 1: expected t_s and 9 columns"),
        ],
        ids=["mixed-conventions", "names-differ", "units", "time-column"],
    )
    def test_csv_reader_refusals(self, export, edit, match):
        lines = render_robot_trajectory(export, "csv", source="move.csv").splitlines()
        lines[0] = edit(lines[0])
        with pytest.raises(TrajectoryError, match=match):
            parse_robot_trajectory(("\n".join(lines) + "\n").encode(), "csv", "r.csv")

    def test_ros2_points_bound(self, limits):
        """A ROS 2 export above MAX_ROS2_POINTS is refused (a CSV of the same is written)."""
        st = _settings(convention="link", rate_hz=MAX_ROS2_POINTS / 0.8)  # 0.8 s: 20,002 rows
        ex = export_robot_trajectory(_move(), st, limits, "link")
        assert ex.trajectory.time_ns.size == MAX_ROS2_POINTS + 2
        with pytest.raises(TrajectoryError, match=r"above the bound of 20000 of a ROS 2 file"):
            write_robot_trajectory("x.yaml", ex, "ros2", source="m.csv")


@pytest.mark.parametrize("source", ["link", "joint"])
@pytest.mark.parametrize("target", ["link", "joint"])
@pytest.mark.parametrize("fmt", ["csv", "ros2"])
def test_every_convention_pair_round_trips(tmp_path, source, target, fmt):
    """Sources in either convention (arm.angle_reading), controllers in either: within 1e-9 rad.

    The joint-angle source's limits are the link limits' (a small move well inside both)."""
    lim = JointLimits.from_config(LIMITS_CFG)
    src = _move(301)
    kw = {"convention": target, "zero_offsets_deg": [5, -5, 10], "signs": [-1, -1, 1]}
    # home: the controller's reading 3 deg (per joint, source convention) from the first row
    home, _, _ = to_controller(_settings(**kw), source, src.q[0] + D(3.0), src.q[0], src.q[0])
    st = _settings(**kw, home_deg=np.rad2deg(home).tolist(), move_to_start_s=0.1)
    ex = export_robot_trajectory(src, st, lim, source)
    back = write_robot_trajectory(tmp_path / "r", ex, fmt, source="m.csv")
    assert check_robot_trajectory(read_robot_trajectory(tmp_path / "r", fmt), ex) == []
    assert max(round_trip_error(back, ex).values()) <= ROUND_TRIP_TOL
    q, *_ = from_controller(st, source, back.positions, back.velocities, back.accelerations)
    m = ex.first_source_row
    assert np.abs(q[m : m + 301] - src.q).max() <= 1e-9


class TestExportRefusals:
    def test_rows_bound(self, limits):
        src = _move(2501)  # 2.5 s at 100 kHz: 250,001 rows
        st = _settings(convention="link", rate_hz=100_000)
        with pytest.raises(TrajectoryError, match=rf"above the bound of {MAX_TRAJECTORY_ROWS} "):
            export_robot_trajectory(src, st, limits, "link")

    def test_too_coarse_a_rate_fails_the_checks(self, limits):
        """At 20 Hz the trapezoid and central differences no longer follow the motion."""
        st = _settings(convention="link", rate_hz=20)
        with pytest.raises(TrajectoryError, match=r"^export refused: in the controller's link "):
            export_robot_trajectory(_move(), st, limits, "link")


# ---------------------------------------------------------------------- command
class TestCli:
    @pytest.fixture
    def source(self, tmp_path, limits):
        src = _move()
        p = tmp_path / "cast.csv"
        write_trajectory_csv(p, src.t, src.q, src.qd, src.qdd, {}, limits, angle_convention="link")
        cfg = tmp_path / "c.yaml"
        cfg.write_text(
            yaml.safe_dump(
                {
                    "limits": LIMITS_CFG,
                    "robot": {
                        "home_deg": [10.0, 20.0, 30.0],
                        "move_to_start_s": 0.4,
                        "signs": [1, -1, 1],
                    },
                }
            )
        )
        return p, cfg

    @pytest.mark.parametrize("fmt", ["csv", "ros2"])
    def test_write_then_check(self, source, tmp_path, fmt, capsys):
        p, cfg = source
        out = tmp_path / f"robot_{fmt}"
        args = ["export-trajectory", str(p), "--format", fmt, "--config", str(cfg)]
        assert main([*args, "-o", str(out)]) == 0
        line = capsys.readouterr().out
        assert line.startswith(
            f"{out}: 1202 points at 1000 Hz (1.201 s), joint angles of "
            "shoulder, elbow, wrist [rad]; move to start 0.4 s"
        )
        assert main([*args, "--check", str(out)]) == 0
        assert f"{out}: OK, 1202 points" in capsys.readouterr().out
        assert main([*args, "--check", str(out), "--json"]) == 0
        summary = json.loads(capsys.readouterr().out)
        assert summary["checks"] == "passed" and summary["first_source_row"] == 401
        assert summary["round_trip_max_error"]["angle_rad"] <= 1e-9
        # an edited file is refused, one line per problem naming the file
        text = out.read_text()
        out.write_text(text.replace("0.0", "0.001", 40) if fmt == "ros2" else text[:-200])
        assert main([*args, "--check", str(out)]) == 1
        err = capsys.readouterr().err.splitlines()
        if fmt == "csv":  # a cut file: the reader's one line
            assert len(err) == 1 and err[0].startswith(f"flycast export-trajectory: error: {out}: ")
        else:  # edited values: the checks, one line per problem
            assert err and all(ln.startswith(f"{out}: ") for ln in err)

    def test_stdout(self, source, capsys):
        p, cfg = source
        assert (
            main(["export-trajectory", str(p), "--format", "ros2", "--config", str(cfg), "-o", "-"])
            == 0
        )
        cap = capsys.readouterr()
        doc = yaml.safe_load(cap.out)
        assert len(doc["points"]) == 1202 and cap.err.startswith("-: 1202 points")
        assert main(["export-trajectory", str(p), "--format", "ros2", "-o", "-", "--json"]) == 1
        assert "--json prints to standard output" in capsys.readouterr().err

    def test_source_not_a_cast(self, tmp_path, capsys):
        """A source that does not end at rest is refused naming the file, row and value."""
        src = _move()
        p = tmp_path / "half.csv"
        lim = JointLimits.from_config(LIMITS_CFG)
        write_trajectory_csv(p, src.t, src.q, src.qd, src.qdd, {}, lim, angle_convention="link")
        lines = p.read_text().splitlines()
        p.write_text("\n".join(lines[:400]) + "\n")  # cut mid-move (the sidecar goes stale)
        p.with_suffix(".json").unlink()
        cfg = tmp_path / "c.yaml"
        cfg.write_text(yaml.safe_dump({"limits": LIMITS_CFG}))
        assert (
            main(
                [
                    "export-trajectory",
                    str(p),
                    "--format",
                    "csv",
                    "--config",
                    str(cfg),
                    "-o",
                    str(tmp_path / "o.csv"),
                ]
            )
            == 1
        )
        err = capsys.readouterr().err
        assert f"{p}: not a commanded cast" in err and "row 399 (t = 0.398 s)" in err
        assert "at the last row, not at rest" in err and not (tmp_path / "o.csv").exists()

    @pytest.mark.parametrize(
        ("robot", "match"),
        [
            ({"home_deg": [-90, 0, 0], "move_to_start_s": 1.0},
             r"robot\.home_deg .*shoulder at -90 deg \(link angles\), outside limits\.shoulder"),
            ({"signs": [1, 2, 1]}, r"robot\.signs\[1\].*got 2"),
            ({"rate_hz": 1e9}, r"robot\.rate_hz must be a finite number <= 100000 \[Hz\]"),
            ({"move_to_start_s": 1e6}, r"robot\.move_to_start_s must be a finite number <= 60"),
        ],
        ids=["home-outside", "sign", "rate-bound", "move-bound"],
    )  # fmt: skip
    def test_check_config_covers_robot(self, tmp_path, robot, match):
        from flycast_analysis.run import check_config

        cfg = tmp_path / "c.yaml"
        cfg.write_text(yaml.safe_dump({"robot": robot}))
        with pytest.raises(ConfigError, match=match):
            check_config(load_config(cfg))
        check_config(load_config())  # the defaults pass
