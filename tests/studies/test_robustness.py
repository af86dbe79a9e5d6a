"""The robustness study against values stored before its casts ran in one batch.

The classic shapers' cells need no loop (only the nominal cast's identified
mode), so they check the batched measurement of the whole table cheaply: the
numbers below are those of ``flycast study robustness`` on the package defaults
computed one cast at a time (``simulate_cast``), before the batch simulator
measured them; the batch kernel agrees with it to ~1e-15 m.
"""

from __future__ import annotations

import pytest

from flycast_analysis.config import load_config
from flycast_analysis.studies import robustness_study, study_settings

#: First-mode errors of the stored cells [%] and the zeta scales.
OMEGA = (-20.0, -10.0, 0.0, 20.0)
ZETA = (0.5, 2.0)
#: Stored values (package defaults, one cast at a time): p2p [m] per rod.
STORED = {
    "baseline_omega": [
        3.809625405345722,
        3.5643399386149524,
        3.4337391665051897,
        3.2332691908966584,
    ],
    "baseline_zeta": [3.5369548103522956, 3.3636678371634186],
    "zvd": [0.7894045940709676, 0.2620740989560096, 0.08120965877731437, 0.5215017019765684],
    "zvd_zeta": [0.09344378416938348, 0.06850784248512432],
    "ei": [0.45421374179650775, 0.20310914259129037, 0.34272522662676463, 0.24068673458061846],
    "ei_zeta": [0.3576233395021153, 0.32237628797730933],
}
STORED_MODE = {"f_n_hz": 1.821392661250365, "zeta": 0.006267600546614313}
#: The ZVD file on the nominal rod: its identified mode and events (cost numbers).
STORED_ZVD_COST = {
    "f_n_hz": 1.7657198541501697,
    "rsp_time_s": 0.6392964347958249,
    "arm_stop_s": 1.2530000000000001,
    "tip_speed_at_rsp_m_s": 10.104729689056574,
}


@pytest.fixture(scope="module")
def study():
    st = study_settings(load_config())
    return robustness_study(
        st, st, None, omega_errors_pct=OMEGA, zeta_scales=ZETA, methods=("zvd", "ei")
    )


class TestRobustnessStudy:
    def test_stored_cells(self, study):
        assert study.baseline_m["omega"] == pytest.approx(STORED["baseline_omega"], rel=1e-9)
        assert study.baseline_m["zeta"] == pytest.approx(STORED["baseline_zeta"], rel=1e-9)
        for m in ("zvd", "ei"):
            d = study.methods[m]
            assert d["peak_to_peak_m"] == pytest.approx(STORED[m], rel=1e-9)
            assert d["zeta_peak_to_peak_m"] == pytest.approx(STORED[f"{m}_zeta"], rel=1e-9)
            red = [1 - p / b for p, b in zip(STORED[m], STORED["baseline_omega"], strict=True)]
            assert d["reduction"] == pytest.approx(red, rel=1e-9)
        assert study.identified["f_n_hz"] == pytest.approx(STORED_MODE["f_n_hz"], rel=1e-12)

    def test_cost_numbers(self, study):
        cost = study.cast_cost["zvd"]
        for key, value in STORED_ZVD_COST.items():
            assert cost[key] == pytest.approx(value, rel=1e-7), key
        # only the nominal rod's casts are identified: its mode is in the cost numbers
        assert "f_n_hz" in study.cast_cost["nominal"]

    def test_methods_without_a_loop_run_none(self, study):
        assert set(study.methods) == {"zvd", "ei"} and study.notes == []
