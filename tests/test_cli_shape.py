"""Tests of ``flycast shape`` and ``flycast check-trajectory``."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from flycast_analysis import __version__
from flycast_analysis.analysis import ARM_STOP_SMOOTH_S
from flycast_analysis.cli import main
from flycast_analysis.config import config_hash, load_config
from flycast_analysis.io import COLUMNS, read_trajectory_csv
from flycast_analysis.sim import read_sim_parquet
from flycast_analysis.studies import measure_trajectory, study_settings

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
    rec = measure_trajectory(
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
        assert side["terminal"]["file"] == "velocity" and side["terminal"]["studies"] == "paper"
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


# ------------------------------------------------ issue 9: every file ends at rest
def _shape_sim(tmp_path, config, n):
    out = tmp_path / f"it{n}.csv"
    args = [
        "shape",
        "--simulate",
        "--iteration",
        str(n),
        "--config",
        str(config),
        "--out",
        str(out),
    ]
    assert main(args) == 0
    return out


@pytest.fixture(scope="module")
def iter3(tmp_path_factory):
    """``flycast shape --simulate --iteration 3`` with the default config (default limits)."""
    d = tmp_path_factory.mktemp("iter3")
    cfg = d / "none.yaml"
    cfg.write_text("{}\n")
    return _shape_sim(d, cfg, 3), cfg


class TestEndsAtRest:
    @pytest.mark.parametrize(("iteration", "n"), [("ilc", 3), ("ilc", 4), ("ilc", 5)])
    def test_simulate_iterations(self, tmp_path, wide, iteration, n, capsys):
        """Iterations 3-5 ended with the wrist turning at 48, 30, 33 deg/s before the fix.

        That was the ILC's KKT design (``studies.robust_iteration: ilc``); the
        twin iteration's polynomial ends at rest by construction, checked on the
        default file (:meth:`test_default_file_is_the_twins_and_ends_at_rest`).
        """
        cfg = tmp_path / f"{iteration}.yaml"
        cfg.write_text(wide.read_text() + f"studies:\n  robust_iteration: {iteration}\n")
        out = _shape_sim(tmp_path, cfg, n)
        _, _, qd, qdd, side = read_trajectory_csv(out)
        assert np.all(np.rad2deg(np.abs(qd[-1])) < 0.5)  # [deg/s], after %.9g rounding
        assert np.all(np.rad2deg(np.abs(qdd[-1])) < 100.0)  # [deg/s^2]
        assert np.all(np.rad2deg(np.abs(qd[0])) < 0.5) and np.all(np.rad2deg(np.abs(qdd[0])) < 100)
        assert side["trajectory"]["last_row"]["velocity_deg_s"] == list(np.rad2deg(qd[-1]))
        assert "holds the last row's angles" in side["after_end"]
        sim = side["simulated"]
        assert sim["file_terminal"] == "velocity" and sim["studies_terminal"] == "paper"
        assert 0.0 < sim["file_reduction"] < 1.0 and sim["studies_iteration"] == n
        assert sim["file_reduction"] == pytest.approx(
            1 - sim["file_peak_to_peak_m"] / sim["nominal_peak_to_peak_m"]
        )
        capsys.readouterr()
        assert main(["check-trajectory", str(out), "--config", str(cfg)]) == 0
        assert "OK" in capsys.readouterr().out
        assert side["kept_iteration"] <= n and "twin" not in side

    def test_default_file_is_the_twins_and_ends_at_rest(self, iter3, capsys):
        """The default ``--simulate`` file (twin iteration, default limits) ends at rest."""
        out, cfg = iter3
        _, _, qd, qdd, side = read_trajectory_csv(out)
        assert np.all(np.rad2deg(np.abs(qd[-1])) < 0.5)  # [deg/s], after %.9g rounding
        assert np.all(np.rad2deg(np.abs(qdd[-1])) < 100.0)  # [deg/s^2]
        assert "twin" in side and side["kept_iteration"] <= 3
        assert side["twin"]["trials"] >= 3 + side["kept_iteration"]
        sim = side["simulated"]
        assert sim["file_reduction"] >= 0.97  # issue 11: >= 97 % by iteration 3
        capsys.readouterr()
        assert main(["check-trajectory", str(out), "--config", str(cfg)]) == 0
        assert "OK" in capsys.readouterr().out

    def test_robot_terminal_paper_refused(self, tmp_path, wide, capsys):
        cfg = tmp_path / "paper.yaml"
        cfg.write_text(wide.read_text() + "shaping:\n  robot_terminal: paper\n")
        out = tmp_path / "p.csv"
        assert main(["shape", "--simulate", "--iteration", "1", "--config", str(cfg),
                     "--out", str(out)]) == 1  # fmt: skip
        assert "shaping.robot_terminal" in capsys.readouterr().err and not out.exists()

    def test_playback_matches_sidecar(self, iter3, tmp_path):
        """The written file through ``flycast simulate`` gives the sidecar's peak-to-peak.

        The peak-to-peak is measured here by brute force (all pairs of tip
        positions in [arm stop, arm stop + W]), independently of the package's
        convex-hull diameter; the window start is the sidecar's arm stop, which
        must lie within half the arm-stop smoothing span (50 ms) of the file's
        last row (the arm holds after it): on the twin design's C^2 end, where
        the wrist rate fades as (1 - s)^2, the smoothed speed crosses the
        threshold 16 ms after the last row (measured), against < 10 ms on the
        KKT designs' ends.
        Both simulate the same %.9g values: agreement to 1e-6 m.
        """
        out, cfg = iter3
        side = json.loads(out.with_suffix(".json").read_text())
        sim = side["simulated"]
        pq = tmp_path / "sim.parquet"
        args = ["simulate", "--trajectory", str(out), "--config", str(cfg),
                "--duration-s", str(sim["duration_s"]), "--dt-s", str(sim["dt_s"]),
                "--out", str(pq)]  # fmt: skip
        assert main(args) == 0
        frame, _ = read_sim_parquet(pq)
        t = frame["t"].to_numpy()
        tip = [c for c in frame.columns if c.startswith("x_J")][-1].removeprefix("x_")
        x, y = frame[f"x_{tip}"].to_numpy(), frame[f"y_{tip}"].to_numpy()
        t_last = side["trajectory"]["t_end_s"]
        t0 = sim["file_arm_stop_time_s"]
        assert abs(t0 - t_last) <= ARM_STOP_SMOOTH_S / 2
        w = (t >= t0 - 1e-9) & (t <= t0 + sim["peak_to_peak_window_s"] + 1e-9)
        pts = np.column_stack([x[w], y[w]])
        d = np.sqrt(((pts[:, None, :] - pts[None, :, :]) ** 2).sum(-1)).max()
        assert d == pytest.approx(sim["file_peak_to_peak_m"], abs=1e-6)
        # After the last row the simulated arm holds the last angles, at rest.
        _, q, *_ = read_trajectory_csv(out)
        after = t > t_last + 1e-9
        for k, s in enumerate("sew"):
            assert np.all(frame[f"arm_{s}_rate"].to_numpy()[after] == 0.0)
            np.testing.assert_allclose(frame[f"arm_{s}"].to_numpy()[after], q[-1, k], atol=1e-12)

    def test_start_like(self, iter3, tmp_path, capsys):
        """A file starting mid-motion passes with --start-like a base that starts there."""
        out, cfg = iter3
        lines = out.read_text().splitlines()
        tail = tmp_path / "tail.csv"
        tail.write_text("\n".join([lines[0], *lines[301:]]) + "\n")
        assert main(["check-trajectory", str(tail), "--config", str(cfg)]) == 1
        assert "row 1 (t = 0.3 s)" in capsys.readouterr().err
        assert main(["check-trajectory", str(tail), "--config", str(cfg), "--start-like",
                     str(tail)]) == 0  # fmt: skip
        assert main(["check-trajectory", str(tail), "--config", str(cfg), "--start-like",
                     str(out)]) == 1  # fmt: skip
        assert "differs from the state the robot starts in" in capsys.readouterr().err


def _table(path):
    lines = path.read_text().splitlines()
    return lines[0], np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])


def _write_table(path, header, table):
    body = "\n".join(",".join(f"{v:.9g}" for v in row) for row in table)
    path.write_text(header + "\n" + body + "\n")


AW = COLUMNS.index("alpha_w_rad_s2")
OW = COLUMNS.index("omega_w_rad_s")


class TestHandBroken:
    """Each hand-broken copy of a good iteration-3 file is refused, in one line naming all."""

    @pytest.mark.parametrize(
        "case,match",
        [
            ("cut500", r"row 500 \(t = 0\.499 s\): wrist velocity [-\d.]+ deg/s at the last row, "
                       r"not at rest \(\|velocity\| < 0\.5 deg/s"),
            ("start-mid", r"row 1 \(t = 0\.4 s\): \w+ velocity [-\d.]+ deg/s at the first row, "
                          r"not at rest \(\|velocity\| < 0\.5 deg/s"),
            ("spike600", r"row 401 \(t = 0\.4 s\): wrist jerk \(acceleration step / h\) "
                         r"[-\d.e+]+ deg/s\^3 is beyond the limit \+-1e\+06 deg/s\^3"),
            ("sign-flip", r"row \d+ \(t = [\d.]+ s\): wrist acceleration [-\d.]+ deg/s\^2 "
                          r"disagrees with the central difference of the velocity column, "
                          r"[-\d.]+ deg/s\^2 \(tolerance 500 deg/s\^2\)"),
            ("zero", r"wrist acceleration 0 deg/s\^2 disagrees with the central difference"),
            ("acc-step", r"row 40\d \(t = 0\.40\d s\): wrist velocity changed by [-\d.]+ deg/s "
                         r"since row 1, the acceleration column integrates to [-\d.]+ deg/s "
                         r"\(tolerance 1 deg/s\)"),
            ("ends-moving", r"row \d+ \(t = [\d.]+ s\): wrist velocity 2\.86479 deg/s at the last "
                            r"row, not at rest"),
            ("starts-moving", r"row 1 \(t = 0 s\): wrist velocity 2\.86479 deg/s at the first row"),
        ],
    )  # fmt: skip
    def test_refused(self, iter3, tmp_path, case, match, capsys):
        out, cfg = iter3
        header, tab = _table(out)
        if case == "cut500":
            tab = tab[:500]
        elif case == "start-mid":
            tab = tab[400:]
        elif case == "spike600":
            tab[400, AW] += 600.0  # [rad/s^2] at one row
        elif case == "sign-flip":
            tab[:, AW] *= -1
        elif case == "zero":
            tab[:, AW] = 0.0
        elif case == "acc-step":
            tab[400:600, AW] += 5.0  # [rad/s^2] on rows 401-600, velocity unchanged
        elif case == "ends-moving":
            tab[-1, OW] = 0.05  # [rad/s]: 2.9 deg/s, inside every continuity bound
        else:
            tab[0, OW] = 0.05
        broken = tmp_path / f"{case}.csv"
        _write_table(broken, header, tab)
        capsys.readouterr()
        assert main(["check-trajectory", str(broken), "--config", str(cfg)]) == 1
        err = capsys.readouterr().err
        assert re.search(match, err), err
        assert all(line.startswith(f"{broken}: row ") for line in err.splitlines())

    def test_good_copy_passes(self, iter3, tmp_path, capsys):
        """The rewriting itself breaks nothing: an unchanged copy is OK."""
        out, cfg = iter3
        copy = tmp_path / "copy.csv"
        _write_table(copy, *_table(out))
        assert main(["check-trajectory", str(copy), "--config", str(cfg)]) == 0
        assert "last row max |velocity|" in capsys.readouterr().out
