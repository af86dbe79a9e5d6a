"""Tests of flycast_analysis.config and the rod-parameter validation."""

from __future__ import annotations

import pytest

from flycast_analysis.config import config_hash, load_config
from flycast_analysis.errors import ConfigError
from flycast_analysis.sim import RodParams


def _write(tmp_path, text):
    p = tmp_path / "c.yaml"
    p.write_text(text)
    return p


class TestLoadConfig:
    def test_defaults_are_table1(self):
        rod = RodParams.from_config(load_config()["rod"])
        assert rod.n_links == 5
        assert rod.total_length == pytest.approx(2.658)
        assert rod.mass.sum() == pytest.approx(0.09702)  # the 97 g rod of section 6.1
        assert rod.damping[0] == pytest.approx(4.91e-2)
        assert rod.inertia[4] == pytest.approx(0.761e-4)

    def test_override_keeps_other_keys(self, tmp_path):
        cfg = load_config(_write(tmp_path, "simulation:\n  dt_s: 0.0005\n"))
        assert cfg["simulation"]["dt_s"] == 0.0005
        assert cfg["simulation"]["cast"] == "table1"

    def test_unknown_key(self, tmp_path):
        with pytest.raises(ConfigError, match=r"rod\.colour"):
            load_config(_write(tmp_path, "rod:\n  colour: red\n"))

    def test_unknown_section(self, tmp_path):
        with pytest.raises(ConfigError, match="unknown config key 'rood'"):
            load_config(_write(tmp_path, "rood: {}\n"))

    def test_wrong_type(self, tmp_path):
        with pytest.raises(ConfigError, match=r"simulation\.dt_s must be a number, got 'fast'"):
            load_config(_write(tmp_path, "simulation:\n  dt_s: fast\n"))

    def test_bad_yaml_names_line(self, tmp_path):
        with pytest.raises(ConfigError, match="line 2"):
            load_config(_write(tmp_path, "rod:\n  mass_g: [1, 2\n"))

    def test_new_named_cast(self, tmp_path):
        cfg = load_config(_write(tmp_path, "casts:\n  mine:\n    t_end_s: 1.0\n"))
        assert cfg["casts"]["mine"]["t_end_s"] == 1.0
        assert cfg["casts"]["mine"]["mu_frac"] == [0.45, 0.50, 0.60]

    def test_hash_is_stable(self):
        assert config_hash(load_config()) == config_hash(load_config())


class TestRodParamsFromConfig:
    @pytest.mark.parametrize(
        ("key", "value", "match"),
        [
            ("mass_g", [37.7, 28.8, 12.5, 11.5], r"rod\.mass_g has 4 values but the rod has 5"),
            ("stiffness_Nm_per_rad", [1.0, 2.0], r"rod\.stiffness_Nm_per_rad has 2 values"),
            ("mass_g", [37.7, 0.0, 12.5, 11.5, 6.52], r"rod\.mass_g\[1\] must be > 0, got 0\.0"),
            ("length_mm", [328, -760, 559, 623, 388], r"rod\.length_mm\[1\] must be > 0, got -760"),
            ("damping_Nms_per_rad", [0.1, -0.1, 0, 0], r"damping_Nms_per_rad\[1\] must be >= 0"),
            ("inertia_kgm2", [1, 1, "x", 1, 1], r"rod\.inertia_kgm2 must be a list of numbers"),
        ],
        ids=["mismatched-mass", "mismatched-k", "zero-mass", "negative-length", "neg-c", "text"],
    )
    def test_exceptions(self, key, value, match):
        rod = dict(load_config()["rod"])
        rod[key] = value
        with pytest.raises(ConfigError, match=match):
            RodParams.from_config(rod)

    def test_unknown_key(self):
        rod = dict(load_config()["rod"], foo=1)
        with pytest.raises(ConfigError, match=r"unknown config key rod\.foo"):
            RodParams.from_config(rod)
