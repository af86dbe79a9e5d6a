"""``flycast check-trajectory`` at the config's controller rate, and ``flycast shape
--trajectory BASE`` refusing a base that is not a whole cast (``flycast_analysis.io``:
``require_stated_format``, ``read_commanded_trajectory``)."""

from __future__ import annotations

import json
import re

import numpy as np

from flycast_analysis.cli import main
from flycast_analysis.config import load_config
from flycast_analysis.io import JointLimits, write_trajectory_csv


def _slow_move(rate_hz):
    """A 1 s rest-to-rest move from the forward cast's start by (20, 30, 35) deg (link angles).

    q = q0 + A (10 u^3 - 15 u^4 + 6 u^5): smooth enough to pass every check at 50 Hz
    (jerk at most 60 x 35 = 2,100 deg/s^3, so central differences err by < 0.2 deg/s).
    """
    t = np.arange(round(rate_hz) + 1) / rate_hz
    u = t[:, None]
    amp = np.deg2rad([20.0, 30.0, 35.0])
    q = np.deg2rad([10.0, 60.0, 95.0]) + amp * (10 * u**3 - 15 * u**4 + 6 * u**5)
    qd = amp * (30 * u**2 - 60 * u**3 + 30 * u**4)
    qdd = amp * (60 * u - 180 * u**2 + 120 * u**3)
    return t, q, qd, qdd


def _forward_rows(rate_hz=1000.0):
    """The forward cast (section 6.1) sampled at ``rate_hz``: t, q, qd, qdd (link angles)."""
    from flycast_analysis.sim import SampledTrajectory, cast_from_config

    s = SampledTrajectory.from_gaussian(cast_from_config(load_config(), "forward"), 1 / rate_hz)
    return s.t, s.q, s.qd, s.qdd


class TestControllerRateIsTheConfigs:
    """check-trajectory checks at limits.controller_rate_hz; a sidecar stating another: refused."""

    def _write_50hz(self, tmp_path):
        cfg = load_config()
        lim = dict(cfg["limits"], controller_rate_hz=50)
        p = tmp_path / "slow.csv"
        write_trajectory_csv(
            p, *_slow_move(50.0), {}, JointLimits.from_config(lim), angle_convention="link"
        )
        return p

    def test_sidecar_at_another_rate(self, tmp_path, capsys):
        """A 50 Hz file whose sidecar says 50 Hz passed before; refused now, naming both rates."""
        p = self._write_50hz(tmp_path)
        assert main(["check-trajectory", str(p)]) == 1
        err = capsys.readouterr().err
        assert len(err.splitlines()) == 1
        assert (
            f"{p}: the sidecar states controller_rate_hz 50 Hz, the config's "
            "limits.controller_rate_hz is 1000 Hz"
        ) in err

    def test_sidecar_edited_to_the_config_rate(self, tmp_path, capsys):
        """The same file with its sidecar edited to 1000 Hz: the time column disagrees."""
        p = self._write_50hz(tmp_path)
        side = json.loads(p.with_suffix(".json").read_text())
        side["trajectory"]["controller_rate_hz"] = 1000
        p.with_suffix(".json").write_text(json.dumps(side))
        assert main(["check-trajectory", str(p)]) == 1
        assert (
            "row 2 (line 3), column t_s: time step 0.02 s, but the sidecar states 1000 Hz"
            in capsys.readouterr().err
        )

    def test_no_sidecar(self, tmp_path, capsys):
        p = self._write_50hz(tmp_path)
        p.with_suffix(".json").unlink()
        assert main(["check-trajectory", str(p)]) == 1
        assert "time step 0.02 s, expected 0.001 s (1000 Hz)" in capsys.readouterr().err

    def test_other_convention(self, tmp_path, capsys):
        p = tmp_path / "joint.csv"
        write_trajectory_csv(
            p,
            *_forward_rows(),
            {},
            JointLimits.from_config(load_config()["limits"]),
            angle_convention="joint",
        )
        assert main(["check-trajectory", str(p)]) == 1
        assert "the file holds joint angles" in capsys.readouterr().err


class TestBaseTrajectoryRefused:
    """``flycast shape --trajectory BASE`` refuses a base that is not a commanded cast."""

    def _shape(self, tmp_path, base):
        out = tmp_path / "out.csv"
        code = main(["shape", "--cast", "forward", "--iteration", "0", "--trajectory", str(base),
                     "-o", str(out)])  # fmt: skip
        assert not out.exists()
        return code

    def test_too_few_rows(self, tmp_path, capsys):
        t, q, qd, qdd = (a[:10] for a in _forward_rows())
        base = tmp_path / "stub.csv"
        write_trajectory_csv(
            base,
            t,
            q,
            qd,
            qdd,
            {},
            JointLimits.from_config(load_config()["limits"]),
            angle_convention="link",
        )
        assert self._shape(tmp_path, base) == 1
        err = capsys.readouterr().err
        assert f"{base}: 10 rows (0.009 s, last row 10 at t = 0.009 s): a commanded cast" in err

    def test_starts_mid_swing(self, tmp_path, capsys):
        """From t = 0.45 s the forward cast moves at 53/123/163 deg/s (shoulder/elbow/wrist)."""
        t, q, qd, qdd = (a[450:] for a in _forward_rows())
        np.testing.assert_allclose(np.rad2deg(qd[0]), [53.0, 123.1, 162.7], atol=0.05)
        base = tmp_path / "mid.csv"
        write_trajectory_csv(
            base,
            t,
            q,
            qd,
            qdd,
            {},
            JointLimits.from_config(load_config()["limits"]),
            angle_convention="link",
            start=(q[0], qd[0], qdd[0]),
        )
        assert self._shape(tmp_path, base) == 1
        err = capsys.readouterr().err
        assert len(err.splitlines()) == 1
        assert re.search(
            rf"{re.escape(str(base))}: not a commanded cast .*: row 1 \(t = 0\.45 s\): "
            r"shoulder velocity 52\.9692 deg/s at the first row, not at rest",
            err,
        ), err
