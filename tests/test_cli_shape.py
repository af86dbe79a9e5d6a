"""Tests of ``flycast shape`` and ``flycast check-trajectory``."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from flycast_analysis import __version__, iterative
from flycast_analysis.cli import main
from flycast_analysis.config import config_hash, load_config
from flycast_analysis.io.trajectory import COLUMNS, read_trajectory_csv
from flycast_analysis.studies import study_settings

#: Generous joint limits (the default ones are placeholders for a lightweight arm).
_J = "angle_min_deg: -360, angle_max_deg: {hi}, velocity_max_deg_s: 20000, "
WIDE = (
    "limits:\n"
    f"  shoulder: {{{_J.format(hi=360)}acceleration_max_deg_s2: 2000000}}\n"
    f"  elbow: {{{_J.format(hi=360)}acceleration_max_deg_s2: 2000000}}\n"
    f"  wrist: {{{_J.format(hi=720)}acceleration_max_deg_s2: 2000000}}\n"
)
TIGHT = (
    "limits:\n  wrist: {angle_min_deg: -30, angle_max_deg: 200, velocity_max_deg_s: 100, "
    "acceleration_max_deg_s2: 20000}\n"
)


@pytest.fixture(scope="module")
def analysis_json(tmp_path_factory):
    """A trial analysis (as flycast analyze writes it) of the simulated Table 1 cast."""
    st = study_settings(load_config())
    rec = iterative.measure_trajectory(
        st.rod, st.arm, st.cast, 0, sysid_rate_hz=120.0, fit_window_s=st.fit_window_s
    )
    f = rec.measurement.fit
    d = {
        "rsp_time_s": rec.measurement.rsp.t_s,
        "omega_n_rad_s": f.omega_n_rad_s,
        "zeta": f.zeta,
        "L2_m": f.L2_m,
        "delta0": f.delta0,
        "delta_dot0": f.delta_dot0,
        "f_d_hz": f.f_d_hz,
        "f_n_hz": f.f_n_hz,
    }
    p = tmp_path_factory.mktemp("trial") / "trial1.json"
    p.write_text(json.dumps(d))
    return p


@pytest.fixture
def wide(tmp_path):
    p = tmp_path / "wide.yaml"
    p.write_text(WIDE)
    return p


class TestShape:
    def test_from_trial(self, tmp_path, wide, analysis_json, capsys):
        out = tmp_path / "traj.csv"
        assert (
            main(
                [
                    "shape",
                    "--trial",
                    str(analysis_json),
                    "--cast",
                    "table1",
                    "--config",
                    str(wide),
                    "--out",
                    str(out),
                ]
            )
            == 0
        )
        t, _, qd, _, side = read_trajectory_csv(out)
        np.testing.assert_allclose(np.diff(t), 1e-3, rtol=1e-6)
        assert side["iteration"] == 1
        assert side["package_version"] == __version__
        assert side["config_hash"] == config_hash(load_config(wide))
        assert side["source"]["trials"] == [str(analysis_json)]
        assert side["shaping"]["terminal"] == "velocity"
        for k in ("gamma_in", "beta", "m", "lambdas", "interval_reading"):
            assert k in side["shaping"]
        assert abs(qd[-1, 2]) < 1e-6  # zero terminal wrist velocity: the arm can hold
        assert main(["check-trajectory", str(out), "--config", str(wide)]) == 0
        assert "OK" in capsys.readouterr().out

    def test_two_trials_then_next_iteration(self, tmp_path, wide, analysis_json):
        out = tmp_path / "it1.csv"
        assert (
            main(
                [
                    "shape",
                    "--trial",
                    str(analysis_json),
                    "--trial",
                    str(analysis_json),
                    "--config",
                    str(wide),
                    "--out",
                    str(out),
                ]
            )
            == 0
        )
        side = json.loads(out.with_suffix(".json").read_text())
        assert side["source"]["n_trials"] == 2
        out2 = tmp_path / "it2.csv"
        assert (
            main(
                [
                    "shape",
                    "--trial",
                    str(analysis_json),
                    "--trajectory",
                    str(out),
                    "--config",
                    str(wide),
                    "--out",
                    str(out2),
                ]
            )
            == 0
        )
        assert json.loads(out2.with_suffix(".json").read_text())["iteration"] == 2

    def test_simulate(self, tmp_path, wide):
        out = tmp_path / "sim.csv"
        assert (
            main(
                [
                    "shape",
                    "--simulate",
                    "--iteration",
                    "1",
                    "--config",
                    str(wide),
                    "--out",
                    str(out),
                ]
            )
            == 0
        )
        side = json.loads(out.with_suffix(".json").read_text())
        assert side["source"]["kind"] == "simulation" and side["iteration"] == 1
        assert main(["check-trajectory", str(out), "--config", str(wide)]) == 0

    def test_limit_breaking_refused(self, tmp_path, analysis_json, capsys):
        cfg = tmp_path / "tight.yaml"
        cfg.write_text(TIGHT)
        out = tmp_path / "no.csv"
        rc = main(["shape", "--trial", str(analysis_json), "--config", str(cfg), "--out", str(out)])
        err = capsys.readouterr().err
        assert rc == 1 and "wrist" in err and "row" in err and "nothing written" in err
        assert not out.exists() and not out.with_suffix(".json").exists()

    @pytest.mark.parametrize(
        "content,match",
        [
            (
                {"omega_n_rad_s": 12.0, "zeta": 0.02, "L2_m": 2.3, "delta0": 0, "delta_dot0": -1},
                "no rod straight position",
            ),
            ({"rsp_time_s": None, "omega_n_rad_s": 12.0}, "no rod straight position"),
            (
                {
                    "rsp_time_s": 0.59,
                    "omega_n_rad_s": None,
                    "zeta": 0.02,
                    "L2_m": 2.3,
                    "delta0": 0,
                    "delta_dot0": -1,
                },
                "not identified",
            ),
            (
                {"rsp_time_s": 0.59, "omega_n_rad_s": 12.0, "zeta": 0.02, "L2_m": 2.3, "delta0": 0},
                "delta_dot0",
            ),
            ("[1, 2]", "JSON object"),
            ("{not json", "not a JSON"),
        ],
        ids=["no-rsp", "rsp-null", "omega-null", "missing-field", "not-object", "not-json"],
    )
    def test_bad_trial(self, tmp_path, wide, content, match, capsys):
        trial = tmp_path / "bad.json"
        trial.write_text(content if isinstance(content, str) else json.dumps(content))
        out = tmp_path / "out.csv"
        rc = main(["shape", "--trial", str(trial), "--config", str(wide), "--out", str(out)])
        assert rc == 1 and match in capsys.readouterr().err
        assert not out.exists() and not out.with_suffix(".json").exists()

    def test_nan_in_trial(self, tmp_path, wide, analysis_json, capsys):
        d = json.loads(analysis_json.read_text())
        d["zeta"] = math.nan
        trial = tmp_path / "nan.json"
        trial.write_text(json.dumps(d))  # NaN as JSON's non-standard literal
        out = tmp_path / "out.csv"
        assert main(["shape", "--trial", str(trial), "--config", str(wide), "--out", str(out)]) == 1
        assert "zeta" in capsys.readouterr().err and not out.exists()

    def test_T_too_short(self, tmp_path, analysis_json, capsys):
        cfg = tmp_path / "short.yaml"
        cfg.write_text(
            WIDE
            + "shaping:\n  interval_reading: period_multiple\n  period_multiple: 0.01\n"
            + "  robust_period_multiple: 0.01\n"  # the robot's default design is robust
        )
        out = tmp_path / "out.csv"
        assert (
            main(["shape", "--trial", str(analysis_json), "--config", str(cfg), "--out", str(out)])
            == 1
        )
        assert "too short" in capsys.readouterr().err and not out.exists()

    def test_parameter_out_of_range(self, tmp_path, analysis_json, capsys):
        cfg = tmp_path / "bad.yaml"
        cfg.write_text(WIDE + "shaping:\n  terminal: sideways\n")
        out = tmp_path / "out.csv"
        assert main(["shape", "--simulate", "--config", str(cfg), "--out", str(out)]) == 1
        assert "terminal" in capsys.readouterr().err and not out.exists()


class TestCheckTrajectory:
    @pytest.fixture
    def written(self, tmp_path, wide, analysis_json):
        out = tmp_path / "ok.csv"
        assert (
            main(["shape", "--trial", str(analysis_json), "--config", str(wide), "--out", str(out)])
            == 0
        )
        return out

    def _break(self, path, row, col, value):
        lines = path.read_text().splitlines()
        fields = lines[row].split(",")
        fields[COLUMNS.index(col)] = value
        lines[row] = ",".join(fields)
        path.write_text("\n".join(lines) + "\n")
        path.with_suffix(".json").unlink()  # a hand-edited file has no matching sidecar

    @pytest.mark.parametrize(
        "col,value,match",
        [
            ("omega_w_rad_s", "50", "wrist velocity"),
            ("theta_e_rad", "1.5", "elbow"),
            ("t_s", "0.1003", "time step"),
        ],
        ids=["velocity-jump", "angle-jump", "time"],
    )
    def test_hand_broken(self, written, wide, col, value, match, capsys):
        self._break(written, 101, col, value)
        assert main(["check-trajectory", str(written), "--config", str(wide)]) == 1
        err = capsys.readouterr().err
        assert match in err and "row 101" in err

    def test_limits(self, written, tmp_path, capsys):
        cfg = tmp_path / "tight.yaml"
        cfg.write_text(TIGHT)
        assert main(["check-trajectory", str(written), "--config", str(cfg)]) == 1
        err = capsys.readouterr().err
        assert "wrist" in err and "row" in err

    def test_stale_sidecar(self, written, wide, capsys):
        lines = written.read_text().splitlines()
        written.write_text("\n".join(lines[:-1]) + "\n")
        assert main(["check-trajectory", str(written), "--config", str(wide)]) == 1
        assert capsys.readouterr().err
