"""Tests of flycast_analysis.studies' Monte Carlo study and ``flycast study montecarlo``."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from flycast_analysis.cli import main
from flycast_analysis.config import load_config
from flycast_analysis.errors import ConfigError
from flycast_analysis.run import check_config
from flycast_analysis.studies import (
    GROUPS,
    MonteCarloSettings,
    draw_scales,
    montecarlo_study,
    robustness_study,
    scaled_rod,
    study_settings,
    tip_p2p,
)

CFG = load_config()
SECTION = CFG["studies"]["montecarlo"]


def _section(**groups):
    """The default section with some groups' spreads replaced (``stiffness=(10, "normal")``)."""
    sec = json.loads(json.dumps(SECTION))
    for g, (r, dist) in groups.items():
        sec[g] = {"range_pct": r, "distribution": dist}
    return sec


def _zero(n: int, seed: int = 1) -> MonteCarloSettings:
    return MonteCarloSettings.from_config(
        {**_section(**{g: (0.0, "uniform") for g in GROUPS}), "n": n, "seed": seed}
    )


def _robot_settings():
    """The robust ILC's and twin's settings, as ``flycast study robustness`` builds them."""
    st = study_settings(CFG)
    sh = study_settings(CFG, sysid_method="free", x0_source="measured").shaping
    sh = replace(sh, design=replace(sh.design, design="robust"))
    robust = replace(
        st, shaping=sh, sysid_method="free", x0_source="measured", robust_iteration="ilc"
    )
    return robust, replace(robust, robust_iteration="twin")


@pytest.fixture(scope="module")
def twin():
    return _robot_settings()[1]


@pytest.fixture(scope="module")
def zero_study(twin):
    """Every range 0 %: every rod is the nominal rod."""
    return montecarlo_study(twin, _zero(5), workers=1)


@pytest.fixture(scope="module")
def spread_studies(twin):
    """The default spreads on 40 rods, in this process and on two forked workers."""
    mc = MonteCarloSettings.from_config({**SECTION, "n": 40, "seed": 7})
    return montecarlo_study(twin, mc, workers=1), montecarlo_study(twin, mc, workers=2)


class TestMonteCarloSettings:
    def test_defaults(self):
        mc = MonteCarloSettings.from_config(SECTION)
        assert mc.n == 1000 and mc.iterations >= 1
        assert [g for g, _ in mc.spreads] == list(GROUPS)
        assert MonteCarloSettings.from_config(SECTION, n=12).n == 12
        check_config(CFG)

    @pytest.mark.parametrize(
        "change,match",
        [
            ({"n": 0}, r"studies\.montecarlo\.n must be an integer in \[1, 100000\], got 0"),
            ({"n": True}, r"studies\.montecarlo\.n must be an integer .* got True"),
            ({"n": 2.5}, r"studies\.montecarlo\.n must be an integer .* got 2\.5"),
            ({"seed": -1}, r"studies\.montecarlo\.seed must be an integer .* got -1"),
            ({"iterations": 0}, r"studies\.montecarlo\.iterations must be an integer in \[1, 50\]"),
            ({"extra": 1}, r"studies\.montecarlo: unknown key\(s\) extra"),
            (
                {"stiffness": {"range_pct": 10.0, "distribution": "lognormal"}},
                r"studies\.montecarlo\.stiffness\.distribution must be one of uniform, normal, "
                r"got 'lognormal'",
            ),
            (
                {"damping": {"range_pct": 95.0, "distribution": "uniform"}},
                r"studies\.montecarlo\.damping\.range_pct \(the half-width of a uniform factor\) "
                r"must be a number in \[0, 90\] %, got 95\.0",
            ),
            (
                {"mass": {"range_pct": 40.0, "distribution": "normal"}},
                r"studies\.montecarlo\.mass\.range_pct \(the standard deviation of a normal "
                r"factor\) must be a number in \[0, 30\] %, got 40\.0",
            ),
            (
                {"length": {"range_pct": -1.0, "distribution": "uniform"}},
                r"studies\.montecarlo\.length\.range_pct .* got -1\.0",
            ),
            ({"length": 2.0}, r"studies\.montecarlo\.length must be a mapping with the keys"),
        ],
        ids=[
            "n-zero", "n-bool", "n-float", "seed-negative", "iterations-zero", "unknown-key",
            "distribution", "uniform-too-wide", "normal-too-wide", "negative-range", "not-mapping",
        ],
    )  # fmt: skip
    def test_exceptions(self, change, match):
        with pytest.raises(ConfigError, match=match):
            MonteCarloSettings.from_config({**SECTION, **change})

    def test_check_config_names_the_key(self):
        cfg = load_config()
        cfg["studies"]["montecarlo"]["stiffness"]["range_pct"] = 120
        with pytest.raises(ConfigError, match=r"studies\.montecarlo\.stiffness\.range_pct"):
            check_config(cfg)
        cfg = load_config()
        cfg["studies"]["montecarlo"]["n"] = 10**6
        with pytest.raises(ConfigError, match=r"studies\.montecarlo\.n"):
            check_config(cfg)


class TestDrawScales:
    def test_seeds_reproducible(self):
        mc = MonteCarloSettings.from_config({**SECTION, "n": 50, "seed": 3})
        np.testing.assert_array_equal(draw_scales(mc), draw_scales(mc))
        other = replace(mc, seed=4)
        assert not np.array_equal(draw_scales(mc), draw_scales(other))

    def test_zero_ranges_are_ones(self):
        np.testing.assert_array_equal(draw_scales(_zero(20)), np.ones((20, len(GROUPS))))

    def test_uniform_and_normal(self):
        sec = _section(stiffness=(10.0, "uniform"), damping=(20.0, "normal"))
        mc = MonteCarloSettings.from_config({**sec, "n": 20000, "seed": 11})
        s = draw_scales(mc)
        k, c = s[:, 0], s[:, 1]
        assert k.min() >= 0.9 and k.max() <= 1.1
        assert np.std(k) == pytest.approx(0.1 / np.sqrt(3), rel=0.03)  # U(-r, r): sd r / sqrt 3
        # truncated at 3 sd: every factor within 1 +- 0.6, sd ~0.2 (0.986 x for the truncation)
        assert c.min() >= 0.4 and c.max() <= 1.6
        assert np.mean(c) == pytest.approx(1.0, abs=0.01)
        assert np.std(c) == pytest.approx(0.2 * 0.986, rel=0.03)

    def test_a_group_does_not_move_another(self):
        a = draw_scales(MonteCarloSettings.from_config({**SECTION, "n": 30, "seed": 5}))
        sec = _section(damping=(10.0, "normal"))
        b = draw_scales(MonteCarloSettings.from_config({**sec, "n": 30, "seed": 5}))
        np.testing.assert_array_equal(a[:, 0], b[:, 0])  # stiffness: drawn first, the same


class TestScaledRod:
    def test_known_scaling(self, twin):
        rod = twin.rod
        r = scaled_rod(rod, [1.1, 0.5, 1.2, 0.9])
        np.testing.assert_allclose(r.stiffness, rod.stiffness * 1.1)
        np.testing.assert_allclose(r.damping, rod.damping * 0.5)
        np.testing.assert_allclose(r.mass, rod.mass * 1.2)
        np.testing.assert_allclose(r.length, rod.length * 0.9)
        np.testing.assert_allclose(r.com_from_base, rod.com_from_base * 0.9)
        np.testing.assert_allclose(r.inertia, rod.inertia * 1.2 * 0.81)

    def test_ones_are_the_rod(self, twin):
        r = scaled_rod(twin.rod, [1.0] * 4)
        for name in ("stiffness", "damping", "mass", "length", "com_from_base", "inertia"):
            np.testing.assert_array_equal(getattr(r, name), getattr(twin.rod, name))


class TestMontecarloStudy:
    def test_zero_ranges_every_rod_is_the_nominal_rod(self, zero_study):
        d = zero_study.to_dict()
        nominal = d["nominal_rod"]["reduction_pct"]
        assert set(d["methods"]) == {"robot", "zvd", "ei"}
        for m, vals in d["per_rod"]["reduction_pct"].items():
            assert vals == [nominal[m]] * 5
            summ = d["methods"][m]
            assert summ["min_pct"] == summ["max_pct"] == pytest.approx(nominal[m], rel=1e-12)
        assert (
            d["per_rod"]["baseline_peak_to_peak_m"]
            == [d["nominal_rod"]["baseline_peak_to_peak_m"]] * 5
        )

    def test_zero_ranges_equal_the_robustness_cells(self, twin, zero_study):
        """The nominal rod's reductions are the robustness study's (0 %, twin_1, zvd, ei)."""
        robust, _ = _robot_settings()
        rob = robustness_study(
            robust, robust, twin, n=1, omega_errors_pct=(0.0,), zeta_scales=(),
            methods=("twin_1", "zvd", "ei"),
        )  # fmt: skip
        nominal = zero_study.to_dict()["nominal_rod"]
        assert nominal["baseline_peak_to_peak_m"] == pytest.approx(
            rob.baseline_m["omega"][0], rel=1e-9
        )
        for ours, theirs in (("robot", "twin_1"), ("zvd", "zvd"), ("ei", "ei")):
            assert nominal["reduction_pct"][ours] == pytest.approx(
                100 * rob.methods[theirs]["reduction"][0], rel=1e-9
            )

    def test_measurement_is_tip_p2p(self, twin, zero_study):
        """Each cast's p2p is what tip_p2p (the robustness study's) measures on one cast."""
        base, _ = tip_p2p(twin.rod, twin.arm, zero_study.trajectories["nominal"], window_s=1.2)
        assert zero_study.baseline_m[0] == pytest.approx(base, rel=1e-9)
        for m in ("robot", "zvd", "ei"):
            p, _ = tip_p2p(twin.rod, twin.arm, zero_study.trajectories[m], window_s=1.2)
            assert zero_study.peak_to_peak_m[m][0] == pytest.approx(p, rel=1e-9)

    def test_casts_counted(self, zero_study):
        casts = zero_study.to_dict()["casts_simulated"]
        # 6 rods (the nominal one and 5 drawn) x 4 files, and the robot's loop before them
        assert casts["casts"] > 4 * 6
        assert casts["casts"] == casts["single"] + casts["batched"]

    def test_percentiles_ordered_and_bracketed(self, spread_studies):
        d = spread_studies[0].to_dict()
        for m, summ in d["methods"].items():
            p = [summ["percentiles_pct"][f"p{q}"] for q in (5, 10, 25, 50, 75, 90, 95)]
            assert p == sorted(p), m
            assert summ["min_pct"] <= p[0] and p[-1] <= summ["max_pct"]
            assert summ["min_pct"] < summ["max_pct"]  # the rods do differ

    def test_fractions_and_worst_rod_from_the_rods(self, spread_studies):
        d = spread_studies[0].to_dict()
        for m, summ in d["methods"].items():
            r = np.array(d["per_rod"]["reduction_pct"][m], dtype=float)
            assert summ["rods"] == 40
            assert summ["fraction_above_85_pct"] == pytest.approx(np.mean(r > 85.0))
            assert summ["fraction_above_95_pct"] == pytest.approx(np.mean(r > 95.0))
            assert summ["fraction_above_95_pct"] <= summ["fraction_above_85_pct"]
            assert summ["mean_pct"] == pytest.approx(np.mean(r))
            w = summ["worst_rod"]
            assert w["rod"] == int(np.argmin(r)) and w["reduction_pct"] == summ["min_pct"]
            for g in GROUPS:
                assert w["scales"][g] == d["per_rod"]["scales"][g][w["rod"]]
            p = d["per_rod"]["peak_to_peak_m"][m][w["rod"]]
            b = d["per_rod"]["baseline_peak_to_peak_m"][w["rod"]]
            assert w["reduction_pct"] == pytest.approx(100 * (1 - p / b), rel=1e-12)

    def test_workers_give_the_same_numbers(self, spread_studies):
        one, two = (s.to_dict() for s in spread_studies)
        assert one["per_rod"] == two["per_rod"]
        assert one["methods"] == two["methods"]
        # the workers' casts reach the parent's count
        assert one["casts_simulated"]["casts"] == two["casts_simulated"]["casts"]

    def test_exceptions(self, twin):
        with pytest.raises(ConfigError, match=r"workers must be an integer >= 1, got 0"):
            montecarlo_study(twin, _zero(2), workers=0)


class TestMontecarloCommand:
    def test_json_and_files(self, tmp_path, capsys):
        out = tmp_path / "mc.json"
        code = main(["study", "montecarlo", "-o", str(out), "--n", "3", "--json", "--quiet"])
        assert code == 0
        printed = capsys.readouterr().out
        d = json.loads(printed[printed.index("{") :])
        assert d == json.loads(out.read_text())
        assert d["n_rods"] == 3 and len(d["per_rod"]["scales"]["stiffness"]) == 3
        assert (tmp_path / "mc.csv").read_text().splitlines()[0].startswith("rod,stiffness_scale")

    def test_bad_n(self, tmp_path, capsys):
        assert main(["study", "montecarlo", "-o", str(tmp_path / "mc.json"), "--n", "0"]) == 1
        assert "--n must be an integer >= 1, got 0" in capsys.readouterr().err
        assert list(tmp_path.iterdir()) == []


class TestMontecarloFigure:
    def test_cdf(self, spread_studies, tmp_path):
        from flycast_analysis.report._study_figures import montecarlo_figure, save_figure

        d = json.loads(json.dumps(spread_studies[0].to_dict()))  # as read back from its JSON
        d["per_rod"]["reduction_pct"]["ei"][0] = None  # a rod not measured is left out
        fig = montecarlo_figure(d)
        ax = fig.axes[0]
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        assert labels == ["robot's design", "ZVD shaper", "EI shaper (1 not measured)"]
        # each CDF (a step line, then its nominal rod's dot) climbs to 100 % of the rods
        steps = ax.lines[0:6:2]
        assert all(line.get_ydata()[-1] == pytest.approx(100.0) for line in steps)
        assert all(p.stat().st_size > 0 for p in save_figure(fig, tmp_path / "mc"))
