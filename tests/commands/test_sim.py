"""Tests of ``flycast simulate`` and ``flycast modes`` (short runs)."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from flycast_analysis.cli import main
from flycast_analysis.config import load_config
from flycast_analysis.sim import (
    TRAJECTORY_CSV_COLUMNS,
    SampledTrajectory,
    cast_from_config,
    read_sim_parquet,
)


class TestSimulate:
    def test_round_trip(self, tmp_path, capsys):
        out = tmp_path / "sim.parquet"
        rc = main(["simulate", "--cast", "forward", "--duration-s", "0.3", "--out", str(out)])
        assert rc == 0
        assert "wrote" in capsys.readouterr().out
        df, meta = read_sim_parquet(out)
        assert len(df) == 301
        for col in (
            "t",
            "theta_1",
            "theta_5",
            "omega_5",
            "x_J0",
            "y_J5",
            "x_elbow",
            "handle_angle",
            "arm_w",
            "arm_w_rate",
            "arm_w_acc",
        ):
            assert col in df.columns
        assert meta["cast"]["name"] == "forward"
        assert meta["dt_s"] == 0.001 and meta["duration_s"] == pytest.approx(0.3)
        assert meta["rod"]["mass_kg"][0] == pytest.approx(0.0377)
        assert meta["arm"]["angle_reading"] == "absolute"
        assert meta["version"]

    def test_config_and_dt(self, tmp_path):
        cfg = tmp_path / "c.yaml"
        cfg.write_text(
            "simulation:\n  cast: back\n  duration_s: 0.2\narm:\n  forearm_length_m: 0.3\n"
        )
        out = tmp_path / "s.parquet"
        assert main(["simulate", "--config", str(cfg), "--dt-s", "0.002", "--out", str(out)]) == 0
        df, meta = read_sim_parquet(out)
        assert len(df) == 101
        assert meta["cast"]["name"] == "back"
        assert meta["arm"]["forearm_length_m"] == 0.3
        assert meta["config"] == str(cfg)

    def test_trajectory_csv(self, tmp_path):
        s = SampledTrajectory.from_gaussian(cast_from_config(load_config(), "table1"), 1e-3)
        data = np.column_stack([s.t, s.q, s.qd, s.qdd])
        csv = tmp_path / "traj.csv"
        np.savetxt(csv, data, delimiter=",", header=",".join(TRAJECTORY_CSV_COLUMNS), comments="")
        out_s, out_g = tmp_path / "s.parquet", tmp_path / "g.parquet"
        assert (
            main(["simulate", "--trajectory", str(csv), "--duration-s", "0.6", "--out", str(out_s)])
            == 0
        )
        assert (
            main(["simulate", "--cast", "table1", "--duration-s", "0.6", "--out", str(out_g)]) == 0
        )
        ds, ms = read_sim_parquet(out_s)
        dg, _ = read_sim_parquet(out_g)
        assert ms["cast"]["kind"] == "sampled" and ms["cast"]["source"] == str(csv)
        # %.18e text round trip of the table: the motions agree to ~1e-12 m.
        np.testing.assert_allclose(ds["y_J5"], dg["y_J5"], atol=1e-9)

    def test_unknown_cast(self, tmp_path, capsys):
        rc = main(["simulate", "--cast", "lift", "--out", str(tmp_path / "x.parquet")])
        assert rc == 1
        err = capsys.readouterr().err
        assert "unknown cast 'lift'" in err and "back, forward, table1" in err
        assert not (tmp_path / "x.parquet").exists()

    def test_bad_trajectory(self, tmp_path, capsys):
        csv = tmp_path / "bad.csv"
        csv.write_text("t_s,theta_s_rad\n0,0\n")
        assert (
            main(["simulate", "--trajectory", str(csv), "--out", str(tmp_path / "x.parquet")]) == 1
        )
        err = capsys.readouterr().err.strip()
        assert "bad.csv: line 1: missing column(s) theta_e_rad" in err
        assert len(err.splitlines()) == 1

    @pytest.mark.parametrize("flag", ["--dt-s", "--duration-s"])
    def test_bad_numbers(self, tmp_path, capsys, flag):
        assert main(["simulate", flag, "0", "--out", str(tmp_path / "x.parquet")]) == 1
        assert f"{flag} must be > 0" in capsys.readouterr().err

    @pytest.mark.parametrize(
        ("text", "match"),
        [
            (
                "simulation:\n  dt_s: 1.0e-300\n",
                r"simulation\.dt_s must be a finite number >= 1e-06",
            ),
            ("shaping:\n  beta: 5\n", r"shaping\.beta"),
            ("limits:\n  controller_rate_hz: 1\n", r"limits\.controller_rate_hz must be >= 20"),
        ],
        ids=["tiny-dt", "another-section", "controller-rate"],
    )
    def test_the_whole_config_is_checked(self, tmp_path, capsys, text, match):
        """As ``flycast check-config``: one line naming the key, never a traceback."""
        cfg = tmp_path / "c.yaml"
        cfg.write_text(text)
        out = tmp_path / "x.parquet"
        assert main(["simulate", "--config", str(cfg), "--out", str(out)]) == 1
        err = capsys.readouterr().err.strip()
        assert re.search(match, err) and err.startswith(f"flycast simulate: error: {cfg}: ")
        assert len(err.splitlines()) == 1 and not out.exists()
        assert main(["check-config", "--config", str(cfg)]) == 1
        assert (
            capsys.readouterr().err.strip().split(": error: ", 1)[1] == err.split(": error: ", 1)[1]
        )


class TestModes:
    def test_json_ordered(self, capsys):
        assert main(["modes", "--json"]) == 0
        data = json.loads(capsys.readouterr().out)
        modes = data["modes"]
        assert len(modes) == 4  # n - 1 free links
        f = [m["f_n_hz"] for m in modes]
        assert f == sorted(f) and f[0] > 0
        for m in modes:
            assert set(m) == {"f_n_hz", "zeta", "omega_n_rad_s"}
            assert m["omega_n_rad_s"] == pytest.approx(2 * np.pi * m["f_n_hz"], rel=1e-12)
            assert 0 < m["zeta"] < 1

    def test_table_and_angle(self, capsys):
        assert main(["modes", "--handle-angle-deg", "90"]) == 0
        out = capsys.readouterr().out
        assert "f_n [Hz]" in out and "90 deg" in out
        assert len(out.strip().splitlines()) == 2 + 4
