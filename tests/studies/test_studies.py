"""Tests of flycast_analysis.studies / studies_sweep and the ``flycast study`` subcommands."""

from __future__ import annotations

import json

import numpy as np
import pytest

from flycast_analysis.cli import main
from flycast_analysis.config import load_config
from flycast_analysis.errors import ConfigError
from flycast_analysis.studies import (
    detect_rebound,
    grid_axis,
    model_comparison,
    rebound_study,
    study_settings,
    sweep_study,
)


@pytest.fixture(scope="module")
def settings():
    return study_settings(load_config())


def _files(d, stem, fig):
    return [d / f"{stem}.json", d / f"{stem}.csv", d / f"{stem}_{fig}.png", d / f"{stem}_{fig}.pdf"]


class TestDetectRebound:
    t = np.linspace(0, 1, 1001)

    def test_known_answer(self):
        # falls from 3 to 1 at t = 0.3, then rises to 4 at t = 0.6, then stops
        w = np.interp(self.t, [0, 0.3, 0.6, 1.0], [3.0, 1.0, 4.0, 0.0])
        r = detect_rebound(self.t, w, 0.0, 0.5)
        assert r["rebound"] is True
        assert r["t_min_s"] == pytest.approx(0.3, abs=2e-3)
        assert r["rise_rad_s"] == pytest.approx(3.0, abs=1e-6)
        assert r["t_peak_after_s"] == pytest.approx(0.6, abs=2e-3)

    @pytest.mark.parametrize(
        "w,expected",
        [
            (np.interp(t, [0, 1], [3.0, 0.0]), False),
            (np.interp(t, [0, 0.3, 0.6, 1], [3.0, 1.0, 1.2, 0.0]), False),
            (-np.interp(t, [0, 0.3, 0.6, 1], [3.0, 1.0, 4.0, 0.0]), True),
        ],
        ids=["monotone-stop", "rise-below-threshold", "negative-direction"],
    )
    def test_cases(self, w, expected):
        assert detect_rebound(self.t, w, 0.0, 0.5)["rebound"] is expected


class TestStudySettings:
    def test_defaults(self, settings):
        assert settings.cast.name == "table1"
        assert settings.reading in ("rsp", "arm_stop")

    def test_exceptions(self):
        cfg = load_config()
        with pytest.raises(ConfigError, match=r"studies\.sysid_method"):
            study_settings(cfg, sysid_method="magic")
        with pytest.raises(ConfigError, match=r"studies\.peak_to_peak_reading"):
            study_settings(cfg, reading="sometimes")
        with pytest.raises(ConfigError, match="unknown cast"):
            study_settings(cfg, cast="nope")


class TestModelComparison:
    def test_close_to_simulation(self, settings):
        res = settings.run(0)
        cmp = model_comparison(res.records[0], settings.shaping.gamma_in)
        amp = np.max(np.abs(cmp.lag_sim_m))
        assert cmp.t_rel[0] >= 0 and cmp.t_rel.shape == cmp.lag_sim_m.shape
        # the identified model follows the simulated tip after the RSP (Fig. 6)
        assert cmp.rmse_free_m < 0.5 * amp


class TestGridAxis:
    def test_values(self):
        assert grid_axis(0.5, 1.5, 3, "k") == [0.5, 1.0, 1.5]

    def test_exceptions(self):
        with pytest.raises(ConfigError, match="k"):
            grid_axis(1.0, 0.5, 3, "k")
        with pytest.raises(ConfigError, match="k"):
            grid_axis(0.5, 1.0, 0, "k")


class TestSweepStudy:
    def test_small_grid_two_workers(self, settings):
        seen = []
        res = sweep_study(
            settings,
            [0.4, 0.8],
            [0.2],
            n_max=1,
            workers=2,
            progress=lambda d, n: seen.append((d, n)),
        )
        assert seen[-1] == (2, 2) and len(seen) == 2
        d = res.to_dict()
        assert d["cases"] == 2 and len(d["peak_to_peak_m"]) == 2
        assert set(d["best"]) >= {"gamma_in", "beta", "peak_to_peak_m"}
        # the same cases in one process give the same numbers
        one = sweep_study(settings, [0.4, 0.8], [0.2], n_max=1, workers=1)
        assert one.peak_to_peak_m == res.peak_to_peak_m

    def test_exceptions(self, settings):
        with pytest.raises(ConfigError, match="non-zero"):
            sweep_study(settings, [0.0], [1.0], n_max=1, workers=1)
        with pytest.raises(ConfigError, match="workers"):
            sweep_study(settings, [1.0], [1.0], n_max=1, workers=0)


class TestCommands:
    def test_iterations(self, tmp_path):
        assert main(["study", "iterations", "--n-max", "1", "-o", str(tmp_path / "t2.json")]) == 0
        for f in _files(tmp_path, "t2", "fig7_tip_paths"):
            assert f.stat().st_size > 0, f
        d = json.loads((tmp_path / "t2.json").read_text())
        assert d["n_max"] == [0, 1]
        for k in (
            "peak_to_peak_m",
            "peak_to_peak_rsp_m",
            "peak_to_peak_arm_stop_m",
            "f_d_hz",
            "zeta",
            "settings",
        ):
            assert len(d[k]) == 2 if isinstance(d[k], list) else d[k]
        assert d["paper_peak_to_peak_m"][0] == 2.804
        # unset flags leave the configured values (regression: a None override won)
        assert d["settings"]["fit_window_s"] == load_config()["studies"]["fit_window_s"]

    def test_fig6_and_rebound(self, tmp_path):
        assert main(["study", "fig6", "-o", str(tmp_path / "f6.json")]) == 0
        for f in _files(tmp_path, "f6", "fig6"):
            assert f.exists(), f
        out = tmp_path / "figs"
        assert (
            main(
                [
                    "study",
                    "rebound",
                    "--n-max",
                    "1",
                    "-o",
                    str(tmp_path / "rb.json"),
                    "--out-dir",
                    str(out),
                ]
            )
            == 0
        )
        assert (out / "rb_fig10.png").exists() and (out / "rb.csv").exists()
        d = json.loads((tmp_path / "rb.json").read_text())
        assert isinstance(d["rebound"], bool) and d["rebound_nominal"] is False

    def test_sweep_and_terminal_angle(self, tmp_path, capsys):
        assert (
            main(
                [
                    "study",
                    "sweep",
                    "--n-gamma",
                    "2",
                    "--n-beta",
                    "1",
                    "--gamma-range",
                    "0.4",
                    "0.8",
                    "--beta-range",
                    "0.2",
                    "0.2",
                    "--n-max",
                    "1",
                    "--workers",
                    "1",
                    "-o",
                    str(tmp_path / "sw.json"),
                ]
            )
            == 0
        )
        for f in _files(tmp_path, "sw", "fig8"):
            assert f.exists(), f
        assert (
            main(
                [
                    "study",
                    "terminal-angle",
                    "--scales-deg",
                    "85",
                    "95",
                    "--n-max",
                    "1",
                    "-o",
                    str(tmp_path / "ta.json"),
                ]
            )
            == 0
        )
        for f in _files(tmp_path, "ta", "fig9"):
            assert f.exists(), f
        assert "slope" in json.loads((tmp_path / "ta.json").read_text())

    def test_bad_input(self, tmp_path, capsys):
        # an enumeration is an argparse choice: a usage error (exit 2) naming the choices
        with pytest.raises(SystemExit) as e:
            main(["study", "iterations", "--sysid-method", "magic", "-o", str(tmp_path / "x.json")])
        assert e.value.code == 2
        assert "invalid choice: 'magic'" in capsys.readouterr().err
        # a step the shaping refuses ends the study there, with the reason: the nominal
        # cast is measured, no shaped iteration is invented
        out = tmp_path / "y.json"
        args = ["study", "iterations", "--n-max", "1", "--period-multiple", "0.01"]
        assert main([*args, "--interval-reading", "period_multiple", "-o", str(out)]) == 0
        got = json.loads(out.read_text())
        assert got["status"] == ["nominal"]
        assert got["stopped"].startswith("designing iteration 1: ")
        assert "too short to shape" in got["stopped"]


class TestReboundAtThree:
    def test_rebound(self, settings):
        thr = load_config()["studies"]["rebound_threshold_rad_s"]
        r = rebound_study(settings, 3, thr)
        assert r.rebound_shaped["rebound"] and not r.rebound_nominal["rebound"]
        # the handle re-accelerates right after the RSP (measured: 2.57 rad/s at 0.62 s,
        # rising by 0.65 rad/s to 0.73 s), not only when the shaped interval ends
        assert r.rsp_time_s < r.rebound_shaped["t_min_s"] < r.rsp_time_s + 0.2
