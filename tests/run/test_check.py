"""Range checks of a whole config (flycast_analysis.config.check_config), ``flycast check-config``,
and the workflow refusing a bad value before any job starts."""

from __future__ import annotations

import copy
import math
import re
import subprocess

import numpy as np
import pytest
import yaml
from workflow_helpers import ENV, REPO, SNAKEMAKE
from workflow_helpers import copy_repo as _copy_repo

from flycast_analysis.analysis import SecondOrderModel
from flycast_analysis.cli import main
from flycast_analysis.config import default_config, load_config, merge_config
from flycast_analysis.errors import ConfigError
from flycast_analysis.run import check_config
from flycast_analysis.shaping import (
    ShapingDesign,
    design_correction,
    design_grid,
    residual_state,
)


def _with(overrides: dict) -> dict:
    """The defaults with ``overrides`` merged over them (as a user file would be)."""
    return merge_config(default_config(), copy.deepcopy(overrides))


# (overrides, regex the message must match: the dotted key, and the bad value where it is one)
BAD = {
    "sigma-negative": ({"casts": {"forward": {"sigma_frac": [-0.1, 0.1, 0.1]}}},
                       r"casts\.forward\.sigma_frac\[0\].*-0\.1"),
    "sigma-zero": ({"casts": {"table1": {"sigma_frac": [0.1, 0.1, 0.0]}}},
                   r"casts\.table1\.sigma_frac\[2\]"),
    "user-cast-sigma": ({"casts": {"mine": {"sigma_frac": [0.1, -1.0, 0.1]}}},
                        r"casts\.mine\.sigma_frac\[1\]"),
    "cast-t_end-zero": ({"casts": {"back": {"t_end_s": 0.0}}}, r"casts\.back\.t_end_s"),
    "beta-zero": ({"shaping": {"beta": 0.0}}, r"shaping\.beta.*got 0\.0"),
    "beta-negative": ({"shaping": {"beta": -0.5}}, r"shaping\.beta.*-0\.5"),
    "beta-above-2": ({"shaping": {"beta": 2.5}}, r"shaping\.beta.*2\.5"),
    "gamma-zero": ({"shaping": {"gamma_in": 0.0}}, r"shaping\.gamma_in"),
    "gamma-negative": ({"shaping": {"gamma_in": -0.7}}, r"shaping\.gamma_in.*-0\.7"),
    "T-t_end-zero": ({"shaping": {"t_end_s": 0.0}}, r"shaping\.t_end_s"),
    "T-t_end-negative": ({"shaping": {"t_end_s": -0.8}}, r"shaping\.t_end_s.*-0\.8"),
    "T-period-zero": ({"shaping": {"period_multiple": 0}}, r"shaping\.period_multiple"),
    "T-period-negative": ({"shaping": {"period_multiple": -1.0}}, r"shaping\.period_multiple"),
    "grid-dt-zero": ({"shaping": {"grid_dt_s": 0.0}}, r"shaping\.grid_dt_s"),
    "m-zero": ({"shaping": {"m": 0}}, r"shaping\.m\b.*got 0"),
    "m-fraction": ({"shaping": {"m": 2.5}}, r"shaping\.m\b"),
    "m-below-robot-rows": ({"shaping": {"m": 1}}, r"shaping\.m\b.*robot_terminal"),
    "lambda-negative": ({"shaping": {"lambda_1": -1e-4}}, r"shaping\.lambda_1"),
    "lambdas-all-zero": ({"shaping": {"lambda_0": 0, "lambda_1": 0, "lambda_2": 0}},
                         r"shaping\.lambda_0"),
    "n_max-negative": ({"shaping": {"n_max": -1}}, r"shaping\.n_max"),
    "n_max-fraction": ({"shaping": {"n_max": 1.5}}, r"shaping\.n_max"),
    "interval-reading": ({"shaping": {"interval_reading": "forever"}},
                         r"shaping\.interval_reading.*forever"),
    "terminal": ({"shaping": {"terminal": "none"}}, r"shaping\.terminal"),
    "limit-velocity-zero": ({"limits": {"wrist": {"velocity_max_deg_s": 0.0}}},
                            r"limits\.wrist\.velocity_max_deg_s"),
    "limit-velocity-negative": ({"limits": {"elbow": {"velocity_max_deg_s": -720.0}}},
                                r"limits\.elbow\.velocity_max_deg_s.*-720"),
    "limit-acceleration-zero": ({"limits": {"shoulder": {"acceleration_max_deg_s2": 0}}},
                                r"limits\.shoulder\.acceleration_max_deg_s2"),
    "limit-angle-order": ({"limits": {"wrist": {"angle_min_deg": 10.0, "angle_max_deg": 10.0}}},
                          r"limits\.wrist.*angle_min_deg"),
    "controller-rate-zero": ({"limits": {"controller_rate_hz": 0}},
                             r"limits\.controller_rate_hz"),
    "sim-dt-zero": ({"simulation": {"dt_s": 0.0}}, r"simulation\.dt_s"),
    "sim-duration-negative": ({"simulation": {"duration_s": -2.0}}, r"simulation\.duration_s"),
    "sim-cast-unknown": ({"simulation": {"cast": "sidearm"}}, r"simulation\.cast.*sidearm"),
    "rod-mass-zero": ({"rod": {"mass_g": [37.7, 28.8, 0.0, 11.5, 6.52]}}, r"rod\.mass_g\[2\]"),
    "rod-stiffness-negative": ({"rod": {"stiffness_Nm_per_rad": [24.3, -7.93, 3.23, 0.631]}},
                               r"rod\.stiffness_Nm_per_rad\[1\]"),
    "arm-length-zero": ({"arm": {"forearm_length_m": 0.0}}, r"arm\.forearm_length_m"),
    "analysis-window-zero": ({"analysis": {"window_s": 0.0}}, r"analysis\.window_s"),
    "analysis-fit-window-negative": ({"analysis": {"fit_window_s": -1.0}},
                                     r"analysis\.fit_window_s"),
    "tracks-gap-negative": ({"tracks": {"max_gap_s": -0.05}}, r"tracks\.max_gap_s"),
    "tracks-lowpass-zero": ({"tracks": {"lowpass_hz": 0}}, r"tracks\.lowpass_hz"),
    "export-rate-zero": ({"export": {"rate_hz": 0.0}}, r"export\.rate_hz"),
    "export-noise-negative": ({"export": {"noise_mm": -0.1}}, r"export\.noise_mm"),
    "export-seed-negative": ({"export": {"seed": -1}}, r"export\.seed"),
    "studies-n_max-negative": ({"studies": {"n_max": -1}}, r"studies\.n_max"),
    "studies-grid-zero": ({"studies": {"sweep_n_gamma": 0}}, r"studies\.sweep_n_gamma"),
    "studies-workers-zero": ({"studies": {"workers": 0}}, r"studies\.workers"),
    "studies-beta-range": ({"studies": {"sweep_beta_range": [0.1, 2.5]}},
                           r"studies\.sweep_beta_range"),
    "studies-gamma-range": ({"studies": {"sweep_gamma_range": [0.0, 1.0]}},
                            r"studies\.sweep_gamma_range"),
    "studies-window-zero": ({"studies": {"peak_to_peak_window_s": 0.0}},
                            r"studies\.peak_to_peak_window_s"),
    "studies-fit-window-negative": ({"studies": {"fit_window_s": -0.8}},
                                    r"studies\.fit_window_s"),
    "studies-rate-zero": ({"studies": {"sysid_rate_hz": 0.0}}, r"studies\.sysid_rate_hz"),
    "studies-threshold-zero": ({"studies": {"rebound_threshold_rad_s": 0.0}},
                               r"studies\.rebound_threshold_rad_s"),
    "studies-scales-empty": ({"studies": {"terminal_angle_scales_deg": []}},
                             r"studies\.terminal_angle_scales_deg"),
    "studies-cast-unknown": ({"studies": {"cast": "sidearm"}}, r"studies\.cast.*sidearm"),
    "workflow-cast-unknown": ({"workflow": {"casts": ["sidearm"]}}, r"workflow\.casts.*sidearm"),
    "loop-update": ({"loop": {"update": "magic"}}, r"loop\.update.*magic"),
    "loop-step-back": ({"loop": {"step_back": 1.5}}, r"loop\.step_back.*1\.5"),
    "loop-twin-band": ({"loop": {"twin": {"band_pct": 60}}}, r"loop\.twin\.band_pct.*60"),
    "robot-sign": ({"robot": {"signs": [1, 2, 1]}}, r"robot\.signs\[1\].*got 2"),
    "robot-convention": ({"robot": {"convention": "polar"}}, r"robot\.convention.*polar"),
    "robot-names": ({"robot": {"joint_names": ["a", "a", "b"]}}, r"robot\.joint_names"),
    "robot-offset": ({"robot": {"zero_offsets_deg": [0, 400, 0]}},
                     r"robot\.zero_offsets_deg\[1\].*400"),
    "robot-rate-zero": ({"robot": {"rate_hz": 0}}, r"robot\.rate_hz.*got 0"),
    "robot-move-negative": ({"robot": {"move_to_start_s": -1.0}},
                            r"robot\.move_to_start_s.*-1\.0"),
    "robot-home-outside": ({"robot": {"home_deg": [-90, 0, 0], "move_to_start_s": 1.0}},
                           r"robot\.home_deg .*shoulder at -90 deg \(link angles\), outside "
                           r"limits\.shoulder"),
}  # fmt: skip


class TestCheckConfig:
    @pytest.mark.parametrize("name", ["defaults", "config/config.yaml", ".test/config/config.yaml"])
    def test_shipped_configs_pass(self, name):
        cfg = default_config() if name == "defaults" else load_config(REPO / name)
        assert check_config(cfg) is None

    @pytest.mark.parametrize(("overrides", "match"), list(BAD.values()), ids=list(BAD))
    def test_out_of_range_names_key(self, overrides, match):
        cfg = _with(overrides)
        with pytest.raises(ConfigError, match=match) as info:
            check_config(cfg)
        assert "\n" not in str(info.value)

    @pytest.mark.parametrize("beta", [2.0, 1e-3, 1.0])
    def test_beta_range_is_closed_at_2(self, beta):
        check_config(_with({"shaping": {"beta": beta}}))

    def test_source_prefixes_message(self):
        with pytest.raises(ConfigError, match=r"^my\.yaml: shaping\.beta"):
            check_config(_with({"shaping": {"beta": 3.0}}), source="my.yaml")

    def test_null_where_number_needed_is_one_line(self):
        cfg = _with({})
        cfg["shaping"]["gamma_in"] = None  # load_config would refuse it; a caller's dict may not
        with pytest.raises(ConfigError, match=r"shaping\.gamma_in.*None"):
            check_config(cfg)


class TestCheckConfigCli:
    def test_ok(self, capsys, tmp_path):
        assert main(["check-config"]) == 0
        cfg = tmp_path / "c.yaml"
        cfg.write_text("shaping:\n  beta: 0.9\n")
        assert main(["check-config", "--config", str(cfg)]) == 0
        assert capsys.readouterr().out.splitlines() == ["OK", "OK"]

    @pytest.mark.parametrize(
        ("text", "match"),
        [
            ("shaping:\n  beta: 2.5\n", r"shaping\.beta.*2\.5"),
            ("casts:\n  forward:\n    sigma_frac: [0.1, -0.1, 0.1]\n",
             r"casts\.forward\.sigma_frac\[1\]"),
            ("limits:\n  wrist:\n    acceleration_max_deg_s2: -1\n",
             r"limits\.wrist\.acceleration_max_deg_s2"),
            ("shaping:\n  beta: high\n", r"shaping\.beta.*number.*high"),  # wrong type
            ("shaping:\n  bta: 1.0\n", r"shaping\.bta"),  # unknown key
            ("shapng: {}\n", r"shapng"),  # unknown section
        ],
        ids=["range-beta", "range-sigma", "range-limit", "type", "unknown-key", "unknown-section"],
    )  # fmt: skip
    def test_bad_file_one_line_exit_1(self, capsys, tmp_path, text, match):
        cfg = tmp_path / "c.yaml"
        cfg.write_text(text)
        assert main(["check-config", "--config", str(cfg)]) == 1
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1
        assert err.startswith("flycast check-config: error: ")
        assert str(cfg) in err
        assert re.search(match, err)


# ---- the workflow: a bad value stops `snakemake -n` before any job ---------------------------

WORKFLOW_BAD = {
    "sigma-negative": ("casts:\n  forward:\n    sigma_frac: [0.1, 0.1, -0.1]\n",
                       r"casts\.forward\.sigma_frac\[2\]"),
    "beta-above-2": ("shaping:\n  beta: 2.5\n", r"shaping\.beta"),
    "period-multiple-zero": ("shaping:\n  period_multiple: 0\n", r"shaping\.period_multiple"),
    "joint-limit-zero": ("limits:\n  elbow:\n    velocity_max_deg_s: 0\n",
                         r"limits\.elbow\.velocity_max_deg_s"),
    "controller-rate-1": ("limits:\n  controller_rate_hz: 1\n",
                          r"limits\.controller_rate_hz must be >= 20 \[Hz\]"),
}  # fmt: skip


@pytest.mark.workflow
@pytest.mark.skipif(SNAKEMAKE is None, reason="snakemake not installed")
class TestWorkflowRefusesBadConfig:
    @pytest.mark.parametrize(("text", "match"), list(WORKFLOW_BAD.values()), ids=list(WORKFLOW_BAD))
    def test_stops_before_any_job(self, tmp_path, text, match):
        base = yaml.safe_load((REPO / ".test" / "config" / "config.yaml").read_text())
        cfg = tmp_path / "c.yaml"
        cfg.write_text(yaml.safe_dump(base) + text)
        ws = _copy_repo(tmp_path / "ws", cfg)
        proc = subprocess.run(
            [SNAKEMAKE, "-n", "--cores", "2"],
            cwd=ws,
            capture_output=True,
            text=True,
            env=ENV,
            timeout=300,
        )
        out = proc.stdout + proc.stderr
        assert proc.returncode != 0
        assert re.search(match, out), out[-2000:]
        assert "invalid configuration: merged config (config files, then --config): " in out
        assert "Job stats" not in out
        assert not (ws / "results").exists()
        assert not (ws / "logs").exists()


def test_every_section_has_a_refused_value():
    """The BAD cases (each refused above) reach every package section of the defaults."""
    covered = {next(iter(overrides)) for overrides, _ in BAD.values()}
    assert set(default_config()) <= covered


class TestBetaRangeReason:
    """The reason for 0 < beta <= 2: applying beta u_corr leaves x(T) = (1 - beta) x_b."""

    @pytest.mark.parametrize("beta", [0.0, 0.5, 1.0, 2.0, 2.5])
    def test_terminal_state_scales_with_one_minus_beta(self, beta):
        model = SecondOrderModel(omega_n_rad_s=2 * math.pi * 1.5, zeta=0.05, gamma_in=0.7)
        x0 = np.array([0.1, -0.5])
        t = design_grid(0.6, 1e-3)
        u_nom = 50.0 * np.sin(3.0 * t / 0.6) + 20.0
        c = design_correction(model, x0, t, u_nom, ShapingDesign(m=8, quadrature="exact"))
        # The plant under the applied input, integrated on its own (the input taken
        # piecewise linear on the 1 ms grid: ~1e-4 relative error against the
        # polynomial correction, hence the tolerance).
        x_T = residual_state(model, x0, t, u_nom + beta * c.u_corr, quadrature="exact")
        np.testing.assert_allclose(x_T, (1.0 - beta) * c.x_b, atol=1e-3 * np.abs(c.x_b).max())
        ratio = np.linalg.norm(x_T) / np.linalg.norm(c.x_b)
        assert (ratio > 1.0) == (beta > 2.0)


def test_study_names_are_the_commands_studies() -> None:
    """workflow.study_names is checked against the studies `flycast study` runs."""
    import argparse

    from flycast_analysis.commands import study
    from flycast_analysis.config import load_config
    from flycast_analysis.errors import ConfigError
    from flycast_analysis.run import check_config
    from flycast_analysis.run._check import STUDY_NAMES

    parser = argparse.ArgumentParser()
    study.register(parser.add_subparsers())
    sub = parser._subparsers._group_actions[0].choices["study"]  # type: ignore[union-attr]
    assert set(sub._subparsers._group_actions[0].choices) == set(STUDY_NAMES)
    cfg = load_config()
    cfg["workflow"]["study_names"] = ["iterations", "tabel2"]
    with pytest.raises(ConfigError, match=r"workflow\.study_names: 'tabel2' is no study"):
        check_config(cfg)
