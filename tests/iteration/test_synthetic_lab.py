"""The synthetic lab: seeded takes of a perturbed rod (``flycast pipeline make-takes``)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from flycast_analysis.cli import main
from flycast_analysis.config import load_config
from flycast_analysis.errors import ConfigError
from flycast_analysis.iteration import make_trial, perturb_rod, trial_seed


class TestTrialSeed:
    def test_stable_and_distinct(self):
        # A known value: the seed must not depend on the process (no salted hash), so a
        # subprocess computes the same one
        import subprocess
        import sys

        code = (
            "from flycast_analysis.iteration import trial_seed; "
            "print(trial_seed(2026, 'forward_iter0_1'))"
        )
        other = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, check=True
        )
        assert int(other.stdout) == trial_seed(2026, "forward_iter0_1")
        seeds = {
            trial_seed(2026, f"{c}_iter{k}_{n}") for c in ("forward", "back") for k in (0, 1, 2)
            for n in (1, 2)
        }  # fmt: skip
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
    def test_a_later_iteration_needs_its_file(self, tmp_path):
        with pytest.raises(ConfigError, match="--trajectory is needed"):
            make_trial(load_config(), take="forward_iter1_1", seed=1, out_path=tmp_path / "a.csv")

    def test_unknown_cast(self, tmp_path):
        with pytest.raises(ConfigError, match="unknown cast 'sideways'"):
            make_trial(load_config(), take="sideways_iter0_1", seed=1, out_path=tmp_path / "a.csv")

    def test_cli_writes_motive_csv_and_sidecar(self, tmp_path):
        cfg = tmp_path / "c.yaml"
        cfg.write_text("simulation:\n  duration_s: 1.0\n")
        traj = tmp_path / "forward_iter0.csv"
        assert main(["shape", "--cast", "forward", "--iteration", "0", "-o", str(traj)]) == 0
        rc = main(
            ["pipeline", "make-takes", "--config", str(cfg), "--noise-mm", "0",
             "--take", "forward_iter0_1", str(traj), "5",
             "--take", "forward_iter0_2", str(traj), "6", "--out-dir", str(tmp_path)]
        )  # fmt: skip
        assert rc == 0
        out = tmp_path / "forward_iter0_1.csv"
        assert out.read_text().startswith("Format Version,1.25")
        side = json.loads(out.with_suffix(".json").read_text())
        assert (side["take"], side["seed"]) == ("forward_iter0_1", 5)
        assert side["trajectory"] == str(traj) and side["duration_s"] == 1.0
        assert len(side["perturbation"]["stiffness"]) == 4
        other = json.loads((tmp_path / "forward_iter0_2.json").read_text())
        assert other["perturbation"] != side["perturbation"]

    def test_a_bad_seed_is_one_line(self, tmp_path, capsys):
        rc = main(["pipeline", "make-takes", "--take", "forward_iter0_1", "x.csv", "five",
                   "--out-dir", str(tmp_path)])  # fmt: skip
        assert rc == 1
        assert (
            "--take forward_iter0_1: the seed must be an integer, got 'five'"
            in capsys.readouterr().err
        )
