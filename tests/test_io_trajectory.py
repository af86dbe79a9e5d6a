"""Tests of flycast_analysis.io: robot trajectory CSV + JSON sidecar."""

from __future__ import annotations

import json

import numpy as np
import pytest

from flycast_analysis.config import load_config
from flycast_analysis.errors import ConfigError, TrajectoryError
from flycast_analysis.io import (
    COLUMNS,
    JointLimits,
    check_trajectory,
    read_trajectory_csv,
    write_trajectory_csv,
)

RATE = 1000.0


def _traj(n=801):
    """A smooth 3-joint trajectory at 1 kHz: q = q0 + A sin(w t) [rad]."""
    t = np.arange(n) / RATE
    amp, w, q0 = np.array([0.2, 0.5, 1.0]), np.array([2.0, 3.0, 5.0]), np.array([0.1, 0.8, 1.2])
    q = q0 + amp * np.sin(w * t[:, None])
    qd = amp * w * np.cos(w * t[:, None])
    qdd = -amp * w**2 * np.sin(w * t[:, None])
    return t, q, qd, qdd


#: Test limits in the config's layout (independent of the placeholder defaults).
LIMITS_CFG = {
    "controller_rate_hz": 1000,
    **{
        joint: {"angle_min_deg": -30.0, "angle_max_deg": 200.0, "velocity_max_deg_s": 720.0,
                "acceleration_max_deg_s2": 20000.0}
        for joint in ("shoulder", "elbow", "wrist")
    },
}  # fmt: skip


@pytest.fixture
def limits():
    return JointLimits.from_config(LIMITS_CFG)


def _sidecar():
    return {"source": "test", "iteration": 2, "shaping": {"m": 8, "beta": 1.0}}


class TestJointLimits:
    def test_from_default_config(self):
        default = JointLimits.from_config(load_config()["limits"])
        assert default.controller_rate_hz == 1000.0
        assert np.all(default.angle_min_rad < default.angle_max_rad)

    def test_from_config(self, limits):
        np.testing.assert_allclose(limits.angle_max_rad, np.deg2rad(200.0))
        np.testing.assert_allclose(limits.velocity_max_rad_s, np.deg2rad(720.0))
        assert limits.controller_rate_hz == 1000.0
        back = JointLimits.from_config(limits.to_dict())
        np.testing.assert_allclose(back.acceleration_max_rad_s2, limits.acceleration_max_rad_s2)

    @pytest.mark.parametrize(
        ("change", "match"),
        [({"wrist": {"angle_min_deg": 10.0, "angle_max_deg": 5.0}}, r"limits\.wrist: angle_min"),
         ({"elbow": {"velocity_max_deg_s": -1.0}}, r"elbow\.velocity_max_deg_s must be > 0"),
         ({"shoulder": {"acceleration_max_deg_s2": "fast"}}, r"limits\.shoulder\.acceleration"),
         ({"controller_rate_hz": 0}, r"limits\.controller_rate_hz")],
        ids=["min_above_max", "negative_velocity", "not_number", "rate"],
    )  # fmt: skip
    def test_exceptions(self, change, match):
        cfg = dict(LIMITS_CFG)
        for k, v in change.items():
            cfg[k] = dict(cfg[k], **v) if isinstance(v, dict) else v
        with pytest.raises(ConfigError, match=match):
            JointLimits.from_config(cfg)


class TestCheckTrajectory:
    def test_clean(self, limits):
        assert check_trajectory(*_traj(), limits, RATE) == []
        assert check_trajectory(*_traj()) == []

    def test_empty(self):
        z = np.zeros((0, 3))
        assert "at least 2 samples" in check_trajectory(np.zeros(0), z, z, z)[0]

    def test_shape(self):
        t, q, qd, qdd = _traj()
        assert "velocity must have shape (801, 3)" in check_trajectory(t, q, qd[:, :2], qdd)[0]

    def test_non_monotonic_time(self):
        t, q, qd, qdd = _traj()
        t[100] = t[99]
        assert check_trajectory(t, q, qd, qdd) == [
            "row 101 (t = 0.099 s): time does not increase (previous row t = 0.099 s)"
        ]

    def test_rate(self):
        t, q, qd, qdd = _traj()
        problems = check_trajectory(t * 2, q, qd, qdd, None, RATE)
        assert problems[0].startswith("row 2 (t = 0.002 s): time step 0.002 s, expected 0.001 s")

    def test_non_finite(self):
        t, q, qd, qdd = _traj()
        qd[7, 2] = np.nan
        assert check_trajectory(t, q, qd, qdd) == ["row 8 (t = 0.007 s): wrist velocity is nan"]

    def test_angle_jump(self, limits):
        t, q, qd, qdd = _traj()
        q[400:, 1] += 0.01  # a 0.57 deg step in the elbow angle
        (msg,) = check_trajectory(t, q, qd, qdd, limits, RATE)
        assert msg.startswith("row 401 (t = 0.4 s): elbow angle jumps by")

    def test_velocity_jump(self, limits):
        t, q, qd, qdd = _traj()
        qd[300:, 0] += 1.0  # 57 deg/s in 1 ms: 57,000 deg/s^2 > 20,000
        problems = check_trajectory(t, q, qd, qdd, limits, RATE)
        assert problems[0].startswith("row 301 (t = 0.3 s): shoulder velocity jumps by 57.2")

    def test_limit_exceeded(self, limits):
        t, q, qd, qdd = _traj()
        q[:, 2] += 2.5  # wrist up to 3.7 rad = 212 deg > 200 deg
        (msg,) = check_trajectory(t, q, qd, qdd, limits, RATE)
        k = int(np.flatnonzero(q[:, 2] > np.deg2rad(200.0))[0])
        n = int(np.sum(q[:, 2] > np.deg2rad(200.0)))
        assert msg == (
            f"row {k + 1} (t = {t[k]:.6g} s): wrist angle {np.rad2deg(q[k, 2]):.6g} deg is above "
            f"the limit 200 deg (and {n - 1} more rows)"
        )


class TestWriteTrajectoryCsv:
    def test_round_trip(self, tmp_path, limits):
        t, q, qd, qdd = _traj()
        out = write_trajectory_csv(tmp_path / "cast.csv", t, q, qd, qdd, _sidecar(), limits)
        assert out == tmp_path / "cast.csv"
        assert out.read_text().splitlines()[0] == ",".join(COLUMNS)
        t2, q2, qd2, qdd2, side = read_trajectory_csv(out)
        for a, b in ((t, t2), (q, q2), (qd, qd2), (qdd, qdd2)):
            np.testing.assert_allclose(b, a, rtol=1e-8, atol=1e-12)
        assert side["iteration"] == 2 and side["shaping"] == {"m": 8, "beta": 1.0}
        assert side["trajectory"]["n_rows"] == 801 and side["trajectory"]["checks"] == "passed"
        assert side["trajectory"]["limits"]["wrist"]["angle_max_deg"] == pytest.approx(200.0)
        # The re-read table still passes the checks (%.9g round-off is inside the slack).
        assert check_trajectory(t2, q2, qd2, qdd2, limits, RATE) == []

    def test_overwrite(self, tmp_path):
        t, q, qd, qdd = _traj()
        p = tmp_path / "cast.csv"
        write_trajectory_csv(p, t, q, qd, qdd, {"run": 1})
        write_trajectory_csv(p, t, q + 0.01, qd, qdd, {"run": 2})
        assert read_trajectory_csv(p)[4]["run"] == 2
        assert sorted(x.name for x in tmp_path.iterdir()) == ["cast.csv", "cast.json"]

    @pytest.mark.parametrize("problem", ["limit", "time", "jump", "sidecar"])
    def test_refused_writes_nothing(self, tmp_path, limits, problem):
        t, q, qd, qdd = _traj()
        side = _sidecar()
        if problem == "limit":
            q[:, 2] += 2.5
        elif problem == "time":
            t[10] = t[9] - 1e-4
        elif problem == "jump":
            q[500:, 0] -= 0.05
        else:
            side["bad"] = object()
        with pytest.raises(TrajectoryError, match=r"cast\.csv: .*nothing written"):
            write_trajectory_csv(tmp_path / "cast.csv", t, q, qd, qdd, side, limits)
        assert list(tmp_path.iterdir()) == []  # no CSV, no sidecar, no temporary file

    def test_message_names_row_and_joint(self, tmp_path, limits):
        t, q, qd, qdd = _traj()
        qdd[123, 1] = np.deg2rad(25000.0)
        with pytest.raises(
            TrajectoryError,
            match=r"row 124 \(t = 0\.123 s\): elbow acceleration 25000 deg/s\^2 is beyond "
            r"the limit \+-20000",
        ):
            write_trajectory_csv(tmp_path / "c.csv", t, q, qd, qdd, {}, limits)

    def test_json_suffix(self, tmp_path):
        with pytest.raises(TrajectoryError, match=r"may not end in \.json"):
            write_trajectory_csv(tmp_path / "c.json", *_traj(), {})


class TestReadTrajectoryCsv:
    def _write(self, tmp_path, text, name="c.csv"):
        p = tmp_path / name
        p.write_text(text)
        return p

    def _good_text(self, tmp_path):
        p = write_trajectory_csv(tmp_path / "ref.csv", *_traj(5), {})
        p.with_suffix(".json").unlink()
        return p.read_text()

    def test_no_sidecar(self, tmp_path):
        p = self._write(tmp_path, self._good_text(tmp_path))
        assert read_trajectory_csv(p)[4] == {}

    def test_column_order(self, tmp_path):
        lines = self._good_text(tmp_path).splitlines()
        cols = [line.split(",") for line in lines]
        swapped = "\n".join(",".join(c[1:] + c[:1]) for c in cols) + "\n"
        t, q, *_ = read_trajectory_csv(self._write(tmp_path, swapped))
        np.testing.assert_allclose(t, np.arange(5) / RATE)
        assert q.shape == (5, 3)

    def test_empty(self, tmp_path):
        with pytest.raises(TrajectoryError, match="empty file"):
            read_trajectory_csv(self._write(tmp_path, ""))

    def test_missing_file(self, tmp_path):
        with pytest.raises(TrajectoryError, match="cannot read"):
            read_trajectory_csv(tmp_path / "nope.csv")

    def test_missing_column(self, tmp_path):
        text = self._good_text(tmp_path).replace("omega_e_rad_s", "omega_x")
        with pytest.raises(TrajectoryError, match=r"c\.csv: line 1: missing column\(s\) omega_e"):
            read_trajectory_csv(self._write(tmp_path, text))

    def test_bad_number(self, tmp_path):
        lines = self._good_text(tmp_path).splitlines()
        f = lines[3].split(",")
        f[4] = "abc"
        lines[3] = ",".join(f)
        with pytest.raises(
            TrajectoryError, match=r"row 3 \(line 4\), column omega_s_rad_s: not a number: 'abc'"
        ):
            read_trajectory_csv(self._write(tmp_path, "\n".join(lines)))

    def test_short_row(self, tmp_path):
        lines = self._good_text(tmp_path).splitlines()
        lines[2] = lines[2].rsplit(",", 1)[0]
        with pytest.raises(TrajectoryError, match=r"row 2 \(line 3\): 9 fields"):
            read_trajectory_csv(self._write(tmp_path, "\n".join(lines)))

    def test_non_monotonic(self, tmp_path):
        lines = self._good_text(tmp_path).splitlines()
        lines[3], lines[4] = lines[4], lines[3]
        with pytest.raises(TrajectoryError, match=r"row 4 \(line 5\), column t_s: time 0.002"):
            read_trajectory_csv(self._write(tmp_path, "\n".join(lines)))

    def test_stale_sidecar(self, tmp_path):
        p = write_trajectory_csv(tmp_path / "c.csv", *_traj(5), {})
        p.write_text(p.read_text().replace("0.001,", "0.0010,", 1))
        with pytest.raises(TrajectoryError, match="sha256 mismatch"):
            read_trajectory_csv(p)

    def test_bad_sidecar(self, tmp_path):
        p = self._write(tmp_path, self._good_text(tmp_path))
        p.with_suffix(".json").write_text('{"a": 1,\n "b": }')
        with pytest.raises(
            TrajectoryError, match=r"c\.json: line 2, column 7: sidecar is not JSON"
        ):
            read_trajectory_csv(p)

    def test_sidecar_json_shape(self, tmp_path):
        p = write_trajectory_csv(tmp_path / "c.csv", *_traj(5), {"x": [1, 2]})
        side = json.loads(p.with_suffix(".json").read_text())
        assert side["x"] == [1, 2] and side["trajectory"]["columns"] == list(COLUMNS)
