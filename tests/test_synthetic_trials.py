"""Tests of flycast_analysis.studies and ``flycast make-trial``."""

from __future__ import annotations

import json

import numpy as np
import pytest

from flycast_analysis.cli import main
from flycast_analysis.config import load_config
from flycast_analysis.errors import ConfigError
from flycast_analysis.studies import make_trial, perturb_rod, trial_seed


class TestTrialSeed:
    def test_stable_and_distinct(self):
        # A fixed value: the seed must not depend on the process (no salted hash).
        assert trial_seed(2026, "forward", "before", 1) == trial_seed(2026, "forward", "before", 1)
        seeds = {
            trial_seed(2026, c, d, k)
            for c in ("forward", "back")
            for d in ("before", "after")
            for k in (1, 2, 3)
        }
        assert len(seeds) == 12
        assert all(0 <= s < 2**31 for s in seeds)


class TestPerturbRod:
    def test_zero_is_identity(self, rod):
        out, pert = perturb_rod(rod, 0.0, seed=1)
        np.testing.assert_array_equal(out.stiffness, rod.stiffness)
        assert set(pert.mass) == {1.0}

    def test_bounds_seed_and_inertia_follows_mass(self, rod):
        a, pa = perturb_rod(rod, 0.02, seed=3)
        b, _ = perturb_rod(rod, 0.02, seed=3)
        c, _ = perturb_rod(rod, 0.02, seed=4)
        np.testing.assert_array_equal(a.damping, b.damping)
        assert not np.array_equal(a.damping, c.damping)
        for name in ("stiffness", "damping", "mass"):
            ratio = getattr(a, name) / getattr(rod, name)
            assert np.all(np.abs(ratio - 1) <= 0.02)
        np.testing.assert_allclose(a.inertia / rod.inertia, a.mass / rod.mass, rtol=1e-12)
        np.testing.assert_array_equal(a.length, rod.length)
        assert pa.to_dict()["stiffness"] == list(pa.stiffness)

    @pytest.mark.parametrize("frac", [-0.1, 1.0], ids=["negative", "one"])
    def test_exceptions(self, rod, frac):
        with pytest.raises(ConfigError, match="perturbation fraction"):
            perturb_rod(rod, frac, seed=0)


class TestMakeTrial:
    def test_after_needs_trajectory(self, tmp_path):
        with pytest.raises(ConfigError, match="needs --trajectory"):
            make_trial(
                load_config(),
                cast="forward",
                condition="after",
                seed=1,
                out_path=tmp_path / "a.csv",
            )

    def test_unknown_cast(self, tmp_path):
        with pytest.raises(ConfigError, match="unknown cast 'sideways'"):
            make_trial(
                load_config(),
                cast="sideways",
                condition="before",
                seed=1,
                out_path=tmp_path / "a.csv",
            )

    def test_cli_writes_motive_csv_and_sidecar(self, tmp_path):
        cfg = tmp_path / "c.yaml"
        cfg.write_text("simulation:\n  duration_s: 1.0\n")
        out = tmp_path / "forward_before_1.csv"
        rc = main(
            [
                "make-trial",
                "--config",
                str(cfg),
                "--cast",
                "forward",
                "--condition",
                "before",
                "--seed",
                "5",
                "--noise-mm",
                "0",
                "--out",
                str(out),
            ]
        )
        assert rc == 0
        assert out.read_text().startswith("Format Version,1.25")
        side = json.loads(out.with_suffix(".json").read_text())
        assert (side["cast"], side["condition"], side["seed"]) == ("forward", "before", 5)
        assert side["trajectory"] is None and side["duration_s"] == 1.0
        assert len(side["perturbation"]["stiffness"]) == 4
