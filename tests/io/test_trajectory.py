"""Tests of flycast_analysis.io: robot trajectory CSV + JSON sidecar, what it states, bounds."""

from __future__ import annotations

import json
import os
import tracemalloc

import numpy as np
import pytest

from flycast_analysis.config import load_config
from flycast_analysis.errors import ConfigError, TrajectoryError
from flycast_analysis.io import (
    COLUMNS,
    CONVENTION_MEANS,
    MAX_SIDECAR_BYTES,
    MAX_TRAJECTORY_BYTES,
    MAX_TRAJECTORY_ROWS,
    REST_ACCELERATION_DEG_S2,
    REST_VELOCITY_DEG_S,
    UNITS,
    JointLimits,
    TrajectoryFile,
    check_trajectory,
    consistency_tolerances,
    read_commanded_trajectory,
    read_trajectory_csv,
    require_stated_format,
    round_as_written,
    write_trajectory_csv,
)

RATE = 1000.0


def _traj(n=801):
    """A smooth rest-to-rest 3-joint move at 1 kHz: q = q0 + A s(t / T) [rad], T = (n - 1) h.

    s(u) = 10 u^3 - 15 u^4 + 6 u^5 has s' = s'' = 0 at u = 0 and 1, so the
    first and last rows are at rest; A scales with T^3 so the jerk A s'''(u) / T^3
    stays at most 60 x (0.2, 0.5, 1.0) rad / (0.8 s)^3 = 117 rad/s^3 (6,700 deg/s^3).
    """
    t = np.arange(n) / RATE
    T = t[-1]
    amp = np.array([0.2, 0.5, 1.0]) * (T / 0.8) ** 3
    q0 = np.array([0.1, 0.8, 1.2])
    u = (t / T)[:, None]
    q = q0 + amp * (10 * u**3 - 15 * u**4 + 6 * u**5)
    qd = amp * (30 * u**2 - 60 * u**3 + 30 * u**4) / T
    qdd = amp * (60 * u - 180 * u**2 + 120 * u**3) / T**2
    return t, q, qd, qdd


#: Test limits in the config's layout (independent of the placeholder defaults).
LIMITS_CFG = {
    "controller_rate_hz": 1000,
    **{
        joint: {"angle_min_deg": -30.0, "angle_max_deg": 200.0, "velocity_max_deg_s": 720.0,
                "acceleration_max_deg_s2": 20000.0, "jerk_max_deg_s3": 1.0e5}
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
         ({"controller_rate_hz": 0}, r"limits\.controller_rate_hz"),
         ({"wrist": {"jerk_max_deg_s3": 0}}, r"limits\.wrist\.jerk_max_deg_s3 must be > 0"),
         ({"elbow": {"jerk_max_deg_s3": None}}, r"limits\.elbow\.jerk_max_deg_s3 must be a")],
        ids=["min_above_max", "negative_velocity", "not_number", "rate", "jerk_zero",
             "jerk_missing"],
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
        jump, cd, integral = check_trajectory(t, q, qd, qdd, limits, RATE)
        assert jump.startswith("row 401 (t = 0.4 s): elbow angle jumps by")
        # ... and the central differences at rows 400 and 401 are 5 rad/s off the velocity
        assert cd.startswith("row 400 (t = 0.399 s): elbow velocity") and "(and 1 more rows)" in cd
        assert "disagrees with the central difference of the angle column" in cd
        assert integral.startswith("row 401 (t = 0.4 s): elbow angle changed by")
        assert integral.endswith("(tolerance 0.01 deg)")

    def test_velocity_jump(self, limits):
        t, q, qd, qdd = _traj()
        qd[300:400, 0] += 1.0  # 57 deg/s in 1 ms: 57,000 deg/s^2 > 20,000
        problems = check_trajectory(t, q, qd, qdd, limits, RATE)
        assert any(
            p.startswith("row 301 (t = 0.3 s): shoulder velocity jumps by 57.3") for p in problems
        )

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


class TestAtRest:
    """The first and last rows: the arm holds the last row's angles afterwards."""

    def test_cut_file_ends_moving(self, limits):
        t, q, qd, qdd = (a[:500] for a in _traj())
        problems = check_trajectory(t, q, qd, qdd, limits, RATE)
        v = np.rad2deg(qd[-1, 2])
        want = f"row 500 (t = 0.499 s): wrist velocity {v:.6g} deg/s at the last row, not at rest"
        assert any(p.startswith(want + " (|velocity| < 0.5 deg/s") for p in problems), problems
        assert sum("velocity" in p and "at the last row" in p for p in problems) == 3
        assert not any("first row" in p for p in problems)

    def test_starts_moving(self, limits):
        t, q, qd, qdd = (a[300:] for a in _traj())
        problems = check_trajectory(t, q, qd, qdd, limits, RATE)
        assert problems and all(p.startswith("row 1 (t = 0.3 s): ") for p in problems)
        assert "shoulder velocity" in problems[0] and "at the first row, not at rest" in problems[0]

    def test_known_start_state(self, limits):
        t, q, qd, qdd = (a[300:] for a in _traj())
        assert check_trajectory(t, q, qd, qdd, limits, RATE, start=(q[0], qd[0], qdd[0])) == []
        other = qd[0] + np.array([0.0, 0.0, 0.01])
        (msg,) = check_trajectory(t, q, qd, qdd, limits, RATE, start=(q[0], other, qdd[0]))
        assert msg.startswith("row 1 (t = 0.3 s): wrist velocity") and "differs from" in msg

    @pytest.mark.parametrize("row", [0, -1], ids=["first", "last"])
    def test_thresholds(self, row):
        """Just below 0.5 deg/s and 100 deg/s^2 passes; just above is refused.

        Two rows at rest (no interior row to difference), jerk limit 1e6 deg/s^3:
        only the at-rest test can see the value.
        """
        cfg = {
            j: {**LIMITS_CFG[j], "jerk_max_deg_s3": 1.0e6} for j in ("shoulder", "elbow", "wrist")
        }
        limits = JointLimits.from_config({**LIMITS_CFG, **cfg})
        t, q, qd, qdd = (
            np.array([0.0, 1 / RATE]),
            np.ones((2, 3)),
            np.zeros((2, 3)),
            np.zeros((2, 3)),
        )
        for col, lim in ((qd, REST_VELOCITY_DEG_S), (qdd, REST_ACCELERATION_DEG_S2)):
            col[row, 1] = np.deg2rad(0.99 * lim)
            assert check_trajectory(t, q, qd, qdd, limits, RATE) == []
            col[row, 1] = -np.deg2rad(1.01 * lim)
            (msg,) = check_trajectory(t, q, qd, qdd, limits, RATE)
            assert "elbow" in msg and f"< {lim:g} deg/s" in msg and f"{-1.01 * lim:.6g}" in msg
            col[row, 1] = 0.0


class TestJerkAndConsistency:
    def test_jerk_limit(self):
        t, q, qd, qdd = _traj()
        cfg = {**LIMITS_CFG, "wrist": {**LIMITS_CFG["wrist"], "jerk_max_deg_s3": 5000.0}}
        (msg,) = check_trajectory(t, q, qd, qdd, JointLimits.from_config(cfg), RATE)
        # the move's wrist jerk is 60 rad / 0.8^3 s^3 = 6,715 deg/s^3 at its ends
        head = "row 2 (t = 0.001 s): wrist jerk (acceleration step / h) "
        assert msg.startswith(head) and "beyond the limit +-5000 deg/s^3" in msg
        assert float(msg[len(head) :].split()[0]) == pytest.approx(
            np.rad2deg(60 / 0.8**3), rel=0.01
        )

    @pytest.mark.parametrize(
        "kind", ["spike", "sign", "zero", "step"], ids=["spike600", "sign-flip", "zero", "step"]
    )
    def test_acceleration_column_broken(self, limits, kind):
        t, q, qd, qdd = _traj()
        if kind == "spike":
            qdd[400, 2] += 600.0  # rad/s^2 at one row
        elif kind == "sign":
            qdd[:, 2] *= -1
        elif kind == "zero":
            qdd[:, 2] = 0.0
        else:
            qdd[400:, 2] += 5.0  # an acceleration step, velocity unchanged
        problems = check_trajectory(t, q, qd, qdd, limits, RATE)
        assert any(
            "wrist acceleration" in p and "central difference of the velocity column" in p
            for p in problems
        ), problems

    def test_small_long_offset(self):
        """2 rad/s^2 (115 deg/s^2) on 100 rows: below the row-by-row bounds, not integrated.

        With a wrist jerk limit of 1e6 deg/s^3 the step (1.1e5 deg/s^3) is legal
        and the central-difference tolerance is 500 deg/s^2; the integral drifts
        by 2 rad/s^2 x 1 ms per row and passes 1 deg/s after 9 rows.
        """
        cfg = {**LIMITS_CFG, "wrist": {**LIMITS_CFG["wrist"], "jerk_max_deg_s3": 1.0e6}}
        t, q, qd, qdd = _traj()
        qdd[400:500, 2] += 2.0
        (msg,) = check_trajectory(t, q, qd, qdd, JointLimits.from_config(cfg), RATE)
        assert msg.startswith("row 410 (t = 0.409 s): wrist velocity changed by")
        assert "the acceleration column integrates to" in msg

    def test_tolerance_known_answer(self):
        """A V-shaped acceleration, |jerk| = J: the central difference misses qdd by J h / 2.

        qdd = J |t - tc| gives qd = qd(tc) + J (t - tc) |t - tc| / 2, whose central
        difference at tc is the mean of qdd over [tc - h, tc + h] = J h / 2, while
        qdd(tc) = 0: the bound of consistency_tolerances is attained there.
        """
        J, h, tc = 1.0e4, 1e-3, 0.05
        t = np.arange(101) * h
        qdd = np.repeat((J * np.abs(t - tc))[:, None], 3, axis=1)
        qd = np.repeat((J * (t - tc) * np.abs(t - tc) / 2)[:, None], 3, axis=1)
        q = np.repeat((J * np.abs(t - tc) ** 3 / 6)[:, None], 3, axis=1)
        _, tol_q, dqd, tol_qd = consistency_tolerances(t, q, qd, qdd, np.full(3, J))
        k = 50 - 1  # interior index of tc
        assert dqd[k, 0] - qdd[50, 0] == pytest.approx(J * h / 2, rel=1e-9)
        assert dqd[k, 0] - qdd[50, 0] <= tol_qd[k, 0] < 1.001 * J * h / 2
        np.testing.assert_allclose(tol_q, np.deg2rad(1.0), atol=1e-5)  # 1 deg/s + round-off

    def test_round_off_passes(self, limits):
        assert check_trajectory(*(round_as_written(a) for a in _traj()), limits, RATE) == []


class TestWriteTrajectoryCsv:
    def test_round_trip(self, tmp_path, limits):
        t, q, qd, qdd = _traj()
        out = write_trajectory_csv(
            tmp_path / "cast.csv", t, q, qd, qdd, _sidecar(), limits, angle_convention="link"
        )
        assert out == tmp_path / "cast.csv"
        assert out.read_text().splitlines()[0] == ",".join(COLUMNS)
        t2, q2, qd2, qdd2, side = read_trajectory_csv(out)
        for a, b in ((t, t2), (q, q2), (qd, qd2), (qdd, qdd2)):
            np.testing.assert_allclose(b, a, rtol=1e-8, atol=1e-12)
        assert side["iteration"] == 2 and side["shaping"] == {"m": 8, "beta": 1.0}
        assert side["trajectory"]["n_rows"] == 801 and side["trajectory"]["checks"] == "passed"
        assert side["trajectory"]["limits"]["wrist"]["angle_max_deg"] == pytest.approx(200.0)
        assert side["trajectory"]["limits"]["wrist"]["jerk_max_deg_s3"] == pytest.approx(1.0e5)
        assert side["trajectory"]["last_row"] == {
            "velocity_deg_s": [0.0] * 3,
            "acceleration_deg_s2": [0.0] * 3,
        }
        # The re-read table still passes the checks (%.9g round-off is inside the slack).
        assert check_trajectory(t2, q2, qd2, qdd2, limits, RATE) == []

    def test_overwrite(self, tmp_path):
        t, q, qd, qdd = _traj()
        p = tmp_path / "cast.csv"
        write_trajectory_csv(p, t, q, qd, qdd, {"run": 1}, angle_convention="link")
        write_trajectory_csv(p, t, q + 0.01, qd, qdd, {"run": 2}, angle_convention="link")
        assert read_trajectory_csv(p)[4]["run"] == 2
        assert sorted(x.name for x in tmp_path.iterdir()) == ["cast.csv", "cast.json"]

    @pytest.mark.parametrize("problem", ["limit", "time", "jump", "sidecar", "ends-moving"])
    def test_refused_writes_nothing(self, tmp_path, limits, problem):
        t, q, qd, qdd = _traj()
        side = _sidecar()
        if problem == "limit":
            q[:, 2] += 2.5
        elif problem == "time":
            t[10] = t[9] - 1e-4
        elif problem == "jump":
            q[500:, 0] -= 0.05
        elif problem == "ends-moving":
            t, q, qd, qdd = (a[:500] for a in (t, q, qd, qdd))
        else:
            side["bad"] = object()
        with pytest.raises(TrajectoryError, match=r"cast\.csv: .*nothing written"):
            write_trajectory_csv(
                tmp_path / "cast.csv", t, q, qd, qdd, side, limits, angle_convention="link"
            )
        assert list(tmp_path.iterdir()) == []  # no CSV, no sidecar, no temporary file

    def test_message_names_row_and_joint(self, tmp_path, limits):
        t, q, qd, qdd = _traj()
        qdd[123, 1] = np.deg2rad(25000.0)
        with pytest.raises(
            TrajectoryError,
            match=r"row 124 \(t = 0\.123 s\): elbow acceleration 25000 deg/s\^2 is beyond "
            r"the limit \+-20000",
        ):
            write_trajectory_csv(
                tmp_path / "c.csv", t, q, qd, qdd, {}, limits, angle_convention="link"
            )

    def test_json_suffix(self, tmp_path):
        with pytest.raises(TrajectoryError, match=r"may not end in \.json"):
            write_trajectory_csv(tmp_path / "c.json", *_traj(), {}, angle_convention="link")


class TestReadTrajectoryCsv:
    def _write(self, tmp_path, text, name="c.csv"):
        p = tmp_path / name
        p.write_text(text)
        return p

    def _good_text(self, tmp_path):
        p = write_trajectory_csv(tmp_path / "ref.csv", *_traj(5), {}, angle_convention="link")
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
        p = write_trajectory_csv(tmp_path / "c.csv", *_traj(5), {}, angle_convention="link")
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
        p = write_trajectory_csv(
            tmp_path / "c.csv", *_traj(5), {"x": [1, 2]}, angle_convention="link"
        )
        side = json.loads(p.with_suffix(".json").read_text())
        assert side["x"] == [1, 2] and side["trajectory"]["columns"] == list(COLUMNS)


# ------------------------------------------------ what the file states, bounded reads
class TestStatedFormat:
    """The sidecar states the angle convention, units and rate; the reader checks them."""

    def _pair(self, tmp_path, n=801, sidecar=None, convention="link"):
        p = tmp_path / "c.csv"
        t, q, qd, qdd = _traj(n)
        write_trajectory_csv(
            p,
            t,
            q,
            qd,
            qdd,
            sidecar or {},
            JointLimits.from_config(LIMITS_CFG),
            angle_convention=convention,
        )
        return p

    def _edit(self, p, fn):
        side = json.loads(p.with_suffix(".json").read_text())
        fn(side)
        p.with_suffix(".json").write_text(json.dumps(side))

    @pytest.mark.parametrize("convention", ["link", "joint"])
    def test_written_and_returned(self, tmp_path, convention):
        p = self._pair(tmp_path, convention=convention)
        block = json.loads(p.with_suffix(".json").read_text())["trajectory"]
        assert block["angle_convention"] == convention
        assert block["angle_convention_means"] == CONVENTION_MEANS[convention]
        traj = read_trajectory_csv(p)
        assert isinstance(traj, TrajectoryFile) and len(traj) == 5
        t, q, _, _, side = traj  # still unpacks as five values
        assert t.size == q.shape[0] == 801 and side["trajectory"]["n_rows"] == 801
        assert traj.angle_convention == convention and traj.controller_rate_hz == 1000.0
        assert traj.units == UNITS and UNITS["theta_w_rad"] == "rad"

    @pytest.mark.parametrize(
        ("reading", "convention"), [("absolute", "link"), ("relative", "joint")]
    )
    def test_older_sidecar_angle_reading(self, tmp_path, reading, convention):
        """A sidecar from before the convention was stated gives arm.angle_reading."""
        p = self._pair(tmp_path, sidecar={"angle_reading": reading}, convention=convention)
        self._edit(p, lambda s: s["trajectory"].pop("angle_convention"))
        assert read_trajectory_csv(p).angle_convention == convention

    def test_no_sidecar_states_nothing(self, tmp_path):
        p = self._pair(tmp_path)
        p.with_suffix(".json").unlink()
        traj = read_trajectory_csv(p)
        assert traj.angle_convention is None and traj.controller_rate_hz is None

    @pytest.mark.parametrize(
        ("edit", "match"),
        [
            (
                lambda s: s["trajectory"].update(controller_rate_hz=50),
                r"c\.csv: row 2 \(line 3\), column t_s: time step 0\.001 s, but the sidecar states "
                r"50 Hz \(a step of 0\.02 s\) \(and 799 more steps\)",
            ),
            (
                lambda s: s.update(controller_rate_hz=500.0),
                r"c\.json: controller_rate_hz 500 Hz contradicts trajectory\.controller_rate_hz "
                r"1000 Hz",
            ),
            (
                lambda s: s["trajectory"].update(controller_rate_hz="fast"),
                r"trajectory\.controller_rate_hz must be a rate > 0 \[Hz\], got 'fast'",
            ),
            (lambda s: s["trajectory"].update(controller_rate_hz=True), r"got True"),
            (lambda s: s["trajectory"].update(controller_rate_hz=-1000), r"got -1000"),
            (
                lambda s: s["trajectory"].update(angle_convention="polar"),
                r"trajectory\.angle_convention must be one of link, joint, got 'polar'",
            ),
            (
                lambda s: s.update(angle_reading="relative"),
                r"angle_reading 'relative' \(joint angles\) contradicts "
                r"trajectory\.angle_convention 'link'",
            ),
            (lambda s: s.update(angle_reading=["absolute"]), r"angle_reading must be one of"),
            (
                lambda s: s["trajectory"]["units"].update(theta_s_rad="deg"),
                r"trajectory\.units states theta_s_rad in 'deg'; the column is in rad",
            ),
            (lambda s: s.update(trajectory=[1, 2]), r"sidecar key trajectory must be an object"),
        ],
        ids=[
            "rate-untrue",
            "rates-contradict",
            "rate-text",
            "rate-bool",
            "rate-negative",
            "convention-unknown",
            "conventions-contradict",
            "reading-list",
            "units",
            "block-list",
        ],
    )
    def test_edited_sidecar_refused(self, tmp_path, edit, match):
        p = self._pair(tmp_path)
        self._edit(p, edit)
        with pytest.raises(TrajectoryError, match=match) as info:
            read_trajectory_csv(p)
        assert "\n" not in str(info.value)

    def test_writer_refuses_contradictions(self, tmp_path):
        t, q, qd, qdd = _traj(5)
        with pytest.raises(TrajectoryError, match=r"angle_reading 'relative' contradicts "):
            write_trajectory_csv(
                tmp_path / "c.csv",
                t,
                q,
                qd,
                qdd,
                {"angle_reading": "relative"},
                angle_convention="link",
            )
        with pytest.raises(TrajectoryError, match=r"controller_rate_hz 50 contradicts"):
            write_trajectory_csv(
                tmp_path / "c.csv",
                t,
                q,
                qd,
                qdd,
                {"controller_rate_hz": 50},
                JointLimits.from_config(LIMITS_CFG),
                angle_convention="link",
            )
        with pytest.raises(TrajectoryError, match=r"angle_convention must be one of"):
            write_trajectory_csv(tmp_path / "c.csv", t, q, qd, qdd, {}, angle_convention="deg")
        assert list(tmp_path.iterdir()) == []


class TestBoundedRead:
    def test_too_many_rows_refused_before_parsing(self, tmp_path):
        p = tmp_path / "big.csv"
        row = ",".join(["0"] * len(COLUMNS)) + "\n"
        p.write_text(",".join(COLUMNS) + "\n" + row * (MAX_TRAJECTORY_ROWS + 1))
        tracemalloc.start()
        with pytest.raises(
            TrajectoryError,
            match=rf"big\.csv: {MAX_TRAJECTORY_ROWS + 1} data rows, "
            rf"above the bound of {MAX_TRAJECTORY_ROWS} rows \(MAX_TRAJECTORY_ROWS\)",
        ):
            read_trajectory_csv(p)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        assert peak < 3 * p.stat().st_size  # the bytes, not a parsed table

    def test_too_many_bytes_refused_unread(self, tmp_path):
        p = tmp_path / "wide.csv"
        with p.open("wb") as fh:
            fh.truncate(MAX_TRAJECTORY_BYTES + 1)  # sparse: nothing to read
        with pytest.raises(
            TrajectoryError,
            match=r"wide\.csv: trajectory file of 67108865 bytes, "
            r"above the bound of 67108864 bytes \(MAX_TRAJECTORY_BYTES\)",
        ):
            read_trajectory_csv(p)

    def test_sidecar_bound(self, tmp_path):
        p = write_trajectory_csv(tmp_path / "c.csv", *_traj(5), {}, angle_convention="link")
        p.with_suffix(".json").write_text('{"x": "' + " " * MAX_SIDECAR_BYTES + '"}')
        with pytest.raises(
            TrajectoryError,
            match=r"c\.json: sidecar file of \d+ bytes, above the "
            r"bound of 4194304 bytes \(MAX_SIDECAR_BYTES\)",
        ):
            read_trajectory_csv(p)

    def test_deep_sidecar(self, tmp_path):
        p = write_trajectory_csv(tmp_path / "c.csv", *_traj(5), {}, angle_convention="link")
        p.with_suffix(".json").write_text("[" * 100_000 + "]" * 100_000)
        with pytest.raises(TrajectoryError, match=r"c\.json: sidecar is nested too deeply"):
            read_trajectory_csv(p)

    def test_not_a_regular_file(self, tmp_path):
        fifo = tmp_path / "pipe.csv"
        os.mkfifo(fifo)  # opening it would block: refused from its stat
        with pytest.raises(
            TrajectoryError,
            match=r"pipe\.csv: cannot read trajectory: not a "
            r"regular file",
        ):
            read_trajectory_csv(fifo)

    @pytest.mark.parametrize(
        ("edit", "match"),
        [
            (lambda ls: [*ls[:3], "", *ls[3:]], r"row 3 \(line 4\): 0 fields, the header has 10"),
            (lambda ls: ["\r".join(ls)], r"c\.csv: line 1: unreadable header"),
            (lambda ls: [*ls[:2], ls[2].replace("0.001", '"0.001"', 1), *ls[3:]], None),
            (lambda ls: ["\ufeff" + ls[0], *ls[1:]], None),
            (lambda ls: [ln + "\r" for ln in ls], None),
        ],
        ids=["blank-line", "cr-only", "quoted-number", "bom", "crlf"],
    )
    def test_careful_path(self, tmp_path, edit, match):
        p = write_trajectory_csv(tmp_path / "ref.csv", *_traj(5), {}, angle_convention="link")
        p.with_suffix(".json").unlink()
        lines = p.read_text().splitlines()
        q = tmp_path / "c.csv"
        q.write_text("\n".join(edit(lines)) + "\n", newline="")
        if match is None:
            np.testing.assert_allclose(read_trajectory_csv(q).t, np.arange(5) / RATE)
        else:
            with pytest.raises(TrajectoryError, match=match):
                read_trajectory_csv(q)


class TestReadCommandedTrajectory:
    def test_accepted(self, tmp_path, limits):
        p = write_trajectory_csv(tmp_path / "c.csv", *_traj(), {}, limits, angle_convention="link")
        assert read_commanded_trajectory(p, limits, "link").t.size == 801

    def test_too_few_rows(self, tmp_path):
        t, q, qd, qdd = _traj(801)
        lim = JointLimits.from_config(LIMITS_CFG)
        p = write_trajectory_csv(
            tmp_path / "c.csv", t[:10], q[:10], qd[:10], qdd[:10], {}, lim, angle_convention="link"
        )
        with pytest.raises(
            TrajectoryError,
            match=r"c\.csv: 10 rows \(0\.009 s, last row 10 at t = "
            r"0\.009 s\): a commanded cast lasts at least 0\.1 s \(101 rows at "
            r"1000 Hz\)",
        ):
            read_commanded_trajectory(p, lim, "link")

    def test_starts_moving(self, tmp_path, limits):
        t, q, qd, qdd = (a[300:] for a in _traj())
        p = write_trajectory_csv(
            tmp_path / "c.csv",
            t,
            q,
            qd,
            qdd,
            {},
            limits,
            angle_convention="link",
            start=(q[0], qd[0], qdd[0]),
        )
        with pytest.raises(
            TrajectoryError,
            match=r"c\.csv: not a commanded cast \(rest to rest, "
            r"within the limits\): row 1 \(t = 0\.3 s\): shoulder velocity [\d.]+ "
            r"deg/s at the first row, not at rest",
        ):
            read_commanded_trajectory(p, limits, "link")

    def test_stated_rate_and_convention(self, tmp_path, limits):
        p = write_trajectory_csv(tmp_path / "c.csv", *_traj(), {}, limits, angle_convention="link")
        traj = read_trajectory_csv(p)
        with pytest.raises(
            TrajectoryError,
            match=r"c\.csv: the sidecar states controller_rate_hz "
            r"1000 Hz, the config's limits\.controller_rate_hz is 500 Hz",
        ):
            require_stated_format(traj, p, rate_hz=500.0, angle_convention="link")
        with pytest.raises(
            TrajectoryError,
            match=r"c\.csv: the file holds link angles .* but the "
            r"config's arm\.angle_reading reads joint angles",
        ):
            require_stated_format(traj, p, rate_hz=1000.0, angle_convention="joint")
        require_stated_format(traj, p, rate_hz=1000.0, angle_convention="link")
