"""The simulator playing the lab in batches: the same takes as one at a time, to rounding.

Every batched path of the package against its one-cast path on a small case:
the plant's ``play_many`` against ``play``, ``make_trials`` against
``make_trial``, the robustness study's ``tip_p2p_batch`` against ``tip_p2p``,
``stop_peak_to_peak`` against ``measure_sim``, the twin's bound penalty against
its per-kind definition, and ``StudySettings.run_many`` against ``run``.
"""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from flycast_analysis.analysis import (
    chain_signals,
    measure_sim,
    sim_signals,
    stop_peak_to_peak,
)
from flycast_analysis.config import load_config
from flycast_analysis.errors import DataQualityWarning, EventNotFound
from flycast_analysis.io import read_motive_csv
from flycast_analysis.iteration import (
    CorrectionBounds,
    SimulatorPlant,
    TrialSpec,
    make_trial,
    make_trials,
    time_scaled,
)
from flycast_analysis.shaping import sample_trajectory
from flycast_analysis.sim import (
    ArmParams,
    RodParams,
    base_motion_from_trajectory,
    cast_from_config,
    count_casts,
    simulate_batch,
    simulate_cast,
)
from flycast_analysis.studies import StudyVariant, study_settings, tip_p2p, tip_p2p_batch

CFG = load_config()
ROD = RodParams.from_config(CFG["rod"])
ARM = ArmParams.from_config(CFG["arm"])
TABLE1 = cast_from_config(CFG, "table1")
FORWARD = sample_trajectory(cast_from_config(CFG, "forward"), 1e-3, name="forward_iter0")
#: Agreement of a batch cast with its single cast [m] (the kernels' last bits).
TIP_ATOL_M = 1e-12


def _quiet(fn, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataQualityWarning)
        return fn(*args, **kwargs)


@pytest.fixture(scope="module")
def plant():
    return SimulatorPlant(ROD, ARM, after_end_s=2.5, jitter_frac=0.02, seed=3)


class TestPlayMany:
    def test_equals_play(self, plant):
        requests = [
            (FORWARD, "forward_iter0_1", "repeat"),
            (time_scaled(FORWARD, 1.1), "forward_iter0_probe_slow", "probe_slow"),
            (time_scaled(FORWARD, 0.9), "forward_iter0_probe_fast", "probe_fast"),
        ]
        with count_casts() as count:
            many = _quiet(plant.play_many, requests)
        assert count.batched == 3 and count.batches == 1
        for (traj, name, purpose), tk in zip(requests, many, strict=True):
            one = _quiet(plant.play, traj, name=name, purpose=purpose)
            assert (tk.name, tk.purpose) == (one.name, one.purpose)
            assert tk.t.size == one.t.size  # each take to its own record
            np.testing.assert_allclose(tk.tip_x, one.tip_x, rtol=0, atol=TIP_ATOL_M)
            assert tk.peak_to_peak_m == pytest.approx(one.peak_to_peak_m, rel=1e-9)
            assert tk.rsp_time_s == pytest.approx(one.rsp_time_s, rel=1e-9)
            assert tk.model.omega_n_rad_s == pytest.approx(one.model.omega_n_rad_s, rel=1e-7)

    def test_a_lone_take_is_played_by_play(self, plant):
        with count_casts() as count:
            (tk,) = _quiet(plant.play_many, [(FORWARD, "forward_iter0_1", "repeat")])
        assert count.single == 1 and count.batched == 0
        one = _quiet(plant.play, FORWARD, name="forward_iter0_1", purpose="repeat")
        np.testing.assert_array_equal(tk.tip_x, one.tip_x)  # the same kernel: the same bits
        always = replace(plant, batch_always=True)
        with count_casts() as count:
            _quiet(always.play_many, [(FORWARD, "forward_iter0_1", "repeat")])
        assert count.batched == 1

    def test_a_take_that_cannot_be_measured_is_its_error(self, plant):
        held = sample_trajectory(cast_from_config(CFG, "forward"), 1e-3)
        still = type(held)(held.t, np.repeat(held.q[:1], held.t.size, 0), 0 * held.qd, 0 * held.qdd)
        out = _quiet(plant.play_many, [(FORWARD, "a", "repeat"), (still, "b", "repeat")])
        assert out[0].name == "a"
        assert isinstance(out[1], EventNotFound)


class TestMakeTrials:
    def test_equals_make_trial(self, tmp_path):
        specs = [
            TrialSpec("forward_iter0_1", 5, tmp_path / "many" / "forward_iter0_1.csv"),
            TrialSpec("back_iter0_1", 6, tmp_path / "many" / "back_iter0_1.csv"),
        ]
        (tmp_path / "many").mkdir()
        (tmp_path / "one").mkdir()
        with count_casts() as count:
            sides = make_trials(CFG, specs, noise_mm=0.0)
        assert count.batched == 2 and count.batches == 1
        for spec, side in zip(specs, sides, strict=True):
            one = make_trial(
                CFG, take=spec.take, seed=spec.seed, out_path=tmp_path / "one" / f"{spec.take}.csv",
                noise_mm=0.0,
            )  # fmt: skip
            assert side == one
            a, _ = read_motive_csv(spec.out_path)
            b, _ = read_motive_csv(tmp_path / "one" / f"{spec.take}.csv")
            pd.testing.assert_frame_equal(a, b, check_exact=False, rtol=0, atol=2e-9)

    def test_checks_every_take_first(self, tmp_path):
        from flycast_analysis.errors import ConfigError

        specs = [
            TrialSpec("forward_iter0_1", 1, tmp_path / "a.csv"),
            TrialSpec("x_iter1_1", 1, tmp_path / "b.csv"),
        ]
        with pytest.raises(ConfigError, match="take 'x_iter1_1': --trajectory is needed"):
            make_trials(CFG, specs)
        assert list(tmp_path.iterdir()) == []  # nothing written before the check


class TestBatchedMeasurement:
    def test_stop_peak_to_peak_is_measure_sims(self):
        sim = simulate_cast(ROD, ARM, TABLE1, 1e-3, TABLE1.t_end_s + 1.7)
        meas = _quiet(measure_sim, sim, TABLE1.t_end_s, sysid_method=None, window_s=1.2)
        assert meas.fit is None and "not identified" in meas.fit_error
        p2p, rsp, stop = stop_peak_to_peak(sim_signals(sim), TABLE1.t_end_s, window_s=1.2)
        assert p2p.value_m == meas.p2p_stop.value_m
        assert rsp.t_s == meas.rsp.t_s and stop == meas.arm_stop_t_s
        full = _quiet(measure_sim, sim, TABLE1.t_end_s, sysid_method="free", window_s=1.2)
        assert full.p2p_stop.value_m == meas.p2p_stop.value_m  # identifying changes nothing here

    def test_chain_signals_from_a_batchs_light_tracks(self):
        d = TABLE1.t_end_s + 1.7
        sim = simulate_cast(ROD, ARM, TABLE1, 1e-3, d)
        batch = simulate_batch([ROD, ROD.with_damping_scale(2.0)], ARM, TABLE1, 1e-3, d)
        handle = base_motion_from_trajectory(ARM, ROD, TABLE1, 1e-3, d).theta[::2]
        np.testing.assert_array_equal(handle, sim.theta[:, 0])  # prescribed: the same bits
        sig = chain_signals(
            batch.t, handle, batch.wrist_x[0], batch.wrist_y[0], batch.tip_x[0], batch.tip_y[0]
        )
        ref = sim_signals(sim)
        np.testing.assert_allclose(sig.lag_deflection_m, ref.lag_deflection_m, atol=1e-12)
        a = stop_peak_to_peak(sig, TABLE1.t_end_s, window_s=1.2)[0].value_m
        b = stop_peak_to_peak(ref, TABLE1.t_end_s, window_s=1.2)[0].value_m
        assert a == pytest.approx(b, rel=1e-12)

    def test_tip_p2p_batch_is_tip_p2p(self):
        stiff = replace(ROD, stiffness=ROD.stiffness * 1.1)
        casts = [(ROD, TABLE1, True), (stiff, TABLE1, False), (ROD, FORWARD, True)]
        out = _quiet(tip_p2p_batch, casts, ARM, window_s=1.2)
        for (rod, traj, identify), (p, cost) in zip(casts, out, strict=True):
            p1, c1 = _quiet(tip_p2p, rod, ARM, traj, window_s=1.2)
            assert p == pytest.approx(p1, rel=1e-9)
            assert cost["rsp_time_s"] == pytest.approx(c1["rsp_time_s"], rel=1e-9)
            assert ("f_n_hz" in cost) is identify
            if identify:
                assert cost["f_n_hz"] == pytest.approx(c1["f_n_hz"], rel=1e-7)


class TestBoundsPenalty:
    def test_one_reduction_is_the_per_kind_maximum(self):
        rng = np.random.default_rng(0)
        kinds = tuple(rng.choice(["wrist rate", "wrist angle", "wrist jerk", "correction"], 300))
        b = CorrectionBounds(
            rng.normal(size=(300, 6)), rng.normal(size=300), 0.1 + rng.random(300), kinds,
            np.zeros(300),
        )  # fmt: skip
        for _ in range(5):
            c = 0.3 * rng.normal(size=6)
            v, k = b.violation(c), np.array(kinds)
            ref = [max(0.0, float(v[k == name].max())) for name in sorted(set(kinds))]
            np.testing.assert_array_equal(b.penalty(c), ref)


class TestRunMany:
    def test_each_variant_as_run_runs_it(self):
        st = study_settings(CFG)
        casts = []
        for sc in (70.0, 110.0):
            scale = st.cast.theta_scale.copy()
            scale[2] = np.radians(sc)
            casts.append(replace(st.cast, theta_scale=scale, name=f"w{sc:g}"))
        many = st.run_many(2, [StudyVariant(cast=c) for c in casts], on_failure="stop")
        for c, res in zip(casts, many, strict=True):
            one = st.run(2, cast=c, on_failure="stop")
            assert [r.n for r in res.records] == [r.n for r in one.records]
            for a, b in zip(res.records, one.records, strict=True):
                # the batch kernel against the single-cast one: their last bits differ
                assert a.measurement.p2p_stop.value_m == pytest.approx(
                    b.measurement.p2p_stop.value_m, rel=1e-7
                )
