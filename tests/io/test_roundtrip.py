"""Round trip: simulate a cast, export it as Motive CSV, analyse it.

One forward cast (2 s) is simulated once; it is exported with 0.1 mm noise and a
short tip gap, in m and mm, formats 1.23 and 1.25, casting plane at yaw 30 deg.
The analysis of each export must agree with the same measures taken on the
simulation itself (1 kHz, noise free): RSP within one frame (1/120 s), f_d within
0.5 %, zeta within 0.005, peak-to-peak within 2 %.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from flycast_analysis.analysis import (
    AnalysisSettings,
    analyze_file,
    detect_arm_stop,
    detect_rod_straight,
    fit_second_order,
    residual_peak_to_peak,
)
from flycast_analysis.config import load_config
from flycast_analysis.errors import DataQualityWarning
from flycast_analysis.io import export_motive_csv
from flycast_analysis.sim import ArmParams, RodParams, cast_from_config, simulate_cast

VARIANTS = [("1.23", "m"), ("1.23", "mm"), ("1.25", "m"), ("1.25", "mm")]
RATE_HZ = 120.0


@pytest.fixture(scope="module")
def cfg():
    return load_config()


@pytest.fixture(scope="module")
def sim(cfg):
    rod = RodParams.from_config(cfg["rod"])
    arm = ArmParams.from_config(cfg["arm"])
    res = simulate_cast(rod, arm, cast_from_config(cfg, "forward"), dt_s=1e-3, duration_s=2.0)
    return res.to_frame()


@pytest.fixture(scope="module")
def reference(sim, cfg):
    """The same measures on the simulation's own 1 kHz, noise-free rod."""
    kw = AnalysisSettings.from_config(cfg)
    n = max(int(c[3:]) for c in sim.columns if c.startswith("x_J"))
    t = sim["t"].to_numpy()
    th = sim["theta_1"].to_numpy()
    dx = sim[f"x_J{n}"].to_numpy() - sim["x_J0"].to_numpy()
    dy = sim[f"y_J{n}"].to_numpy() - sim["y_J0"].to_numpy()
    rsp = detect_rod_straight(t, th, np.arctan2(dy, dx))
    lag = -(np.cos(th) * dy - np.sin(th) * dx)  # lag convention, as analysis._tracks
    sel = (t >= rsp.t_s) & (t <= rsp.t_s + kw.fit_window_s)
    fit = fit_second_order(t[sel] - rsp.t_s, lag[sel], np.hypot(dx, dy)[sel])
    stop = detect_arm_stop(t, th, after_t_s=rsp.t_s, fallback_t_s=rsp.t_s + kw.shaping_interval_s)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataQualityWarning)  # the 2 s record clips W
        ptp = residual_peak_to_peak(
            sim[f"x_J{n}"].to_numpy(), sim[f"y_J{n}"].to_numpy(), t, stop.t_s, kw.window_s
        )
    return {"rsp": rsp, "fit": fit, "stop": stop, "ptp": ptp}


@pytest.fixture(scope="module", params=VARIANTS, ids=[f"v{v}-{u}" for v, u in VARIANTS])
def analysed(request, sim, tmp_path_factory):
    version, units = request.param
    seed = VARIANTS.index(request.param)  # independent noise per variant
    path = tmp_path_factory.mktemp("rt") / f"forward_{version}_{units}.csv"
    export_motive_csv(
        sim,
        path,
        format_version=version,
        units=units,
        noise_mm=0.1,
        seed=seed,
        yaw_deg=30.0,
        gaps=[("Rod:Tip", 1.2, 1.23)],  # 4 frames: filled
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataQualityWarning)
        return analyze_file(path)


class TestRoundTrip:
    def test_rsp_within_one_frame(self, analysed, reference):
        assert abs(analysed.rsp.t_s - reference["rsp"].t_s) < 1 / RATE_HZ

    def test_f_d_and_zeta(self, analysed, reference):
        assert analysed.fit.f_d_hz == pytest.approx(reference["fit"].f_d_hz, rel=0.005)
        assert analysed.fit.zeta == pytest.approx(reference["fit"].zeta, abs=0.005)

    def test_peak_to_peak(self, analysed, reference):
        assert analysed.peak_to_peak.value_m == pytest.approx(reference["ptp"].value_m, rel=0.02)

    def test_plane_and_gap(self, analysed):
        info = analysed.track_info
        assert info.yaw_deg == pytest.approx(30.0, abs=0.5)
        assert info.n_filled >= 4 and info.n_long_gaps == 0
        json.dumps(analysed.to_dict(), allow_nan=False)
