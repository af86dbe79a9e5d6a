"""Tests of flycast_analysis.analysis: the per-trial pipeline on synthetic takes."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
from synthetic_takes import FS, cast_signals, make_rod, make_take

from flycast_analysis.analysis import AnalysisSettings, analyze_take, point_set_diameter
from flycast_analysis.config import load_config
from flycast_analysis.errors import (
    ConfigError,
    DataQualityWarning,
    EventNotFound,
    IdentificationError,
    TrackError,
)

F_D, ZETA, T_MAX = 1.8, 0.05, 0.3
REQUIRED = {
    "trial", "source_file", "rsp_time_s", "rsp_frame", "rsp_confidence", "f_d_hz", "f_n_hz",
    "zeta", "omega_n_rad_s", "omega_d_rad_s", "L2_m", "delta0", "delta_dot0", "stderr",
    "arm_stop_time_s", "arm_stop_method", "peak_to_peak_m", "peak_to_peak_from_rsp_m",
    "deflection_range_m", "rms_m", "decay_rate_1_s", "window_s", "identification_method",
    "fit_window_s", "n_frames", "rate_hz", "tip_marker", "handle", "warnings",
}  # fmt: skip


@pytest.fixture(scope="module")
def take():
    t, theta, bend = cast_signals(2.5, t_max=T_MAX, f_d=F_D, zeta=ZETA)
    pos = make_rod(t, theta, bend)
    data, meta = make_take(t, pos)
    return data, meta, pos


@pytest.fixture(scope="module")
def result(take):
    data, meta, _ = take
    return analyze_take(data, meta, trial="T1", settings=AnalysisSettings(method="nls"))


class TestAnalyzeTake:
    def test_known_answers(self, result):
        # RSP = first zero of the bend after its maximum: t_max + 1 / (4 f_d)
        assert result.rsp.t_s == pytest.approx(T_MAX + 1 / (4 * F_D), abs=3e-3)
        assert result.fit.f_d_hz == pytest.approx(F_D, rel=0.005)
        assert result.fit.zeta == pytest.approx(ZETA, abs=0.003)
        assert result.fit.L2_m == pytest.approx(2.658, rel=1e-3)
        assert result.fit_window_s == pytest.approx(1.0, abs=1 / FS)
        assert result.arm_stop.method == "threshold"  # the handle stops at 0.3 s < RSP
        assert result.arm_stop.t_s == pytest.approx(result.rsp.t_s, abs=1 / FS)

    def test_peak_to_peak_vs_truth(self, take, result):
        data, _, pos = take
        t = np.asarray(data.index)
        sel = (t >= result.arm_stop.t_s) & (t <= result.arm_stop.t_s + 1.2)
        ref, *_ = point_set_diameter(pos["Rod:Tip"][sel])
        assert result.peak_to_peak.value_m == pytest.approx(ref, rel=0.01)
        assert result.peak_to_peak_from_rsp.value_m >= 0.9 * ref

    def test_to_dict(self, result):
        d = result.to_dict()
        assert REQUIRED <= set(d)
        assert d["rsp_frame"] == 1000 + result.rsp.index  # Motive frame, not the row
        assert d["trial"] == "T1" and d["source_file"] == "synthetic.csv"
        assert d["handle"] == "markers Rod:J0,Rod:J1" and d["tip_marker"] == "Rod:Tip"
        assert set(d["stderr"]) >= {"f_d_hz", "f_n_hz", "zeta", "L2_m", "omega_n_rad_s"}
        assert d["window_s"] == 1.2 and d["identification_method"] == "nls"
        json.dumps(d, allow_nan=False)

    def test_deterministic_json(self, take, result):
        data, meta, _ = take
        again = analyze_take(data, meta, trial="T1", settings=AnalysisSettings(method="nls"))
        assert again.to_json() == result.to_json()

    @pytest.mark.parametrize("method", ["pencil", "paper"])
    def test_methods(self, take, method):
        data, meta, _ = take
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DataQualityWarning)
            r = analyze_take(data, meta, trial="T1", settings=AnalysisSettings(method=method))
        assert r.fit.method == method
        assert r.fit.f_d_hz == pytest.approx(F_D, rel=0.03)

    def test_warnings_collected(self, take):
        data, meta, _ = take
        with pytest.warns(DataQualityWarning, match="clipped"):
            r = analyze_take(data, meta, trial="T1", settings=AnalysisSettings(window_s=5.0))
        assert any("clipped" in w for w in r.warnings)
        assert r.peak_to_peak.clipped

    def test_never_straightens(self):
        t = np.arange(300) / FS
        bend = 0.1 * np.exp(-((t - 0.5) ** 2) / 0.02) + 0.02
        data, meta = make_take(t, make_rod(t, np.full(t.size, 1.2), bend))
        with pytest.raises(EventNotFound, match=r"synthetic.csv: the rod never straightens"):
            analyze_take(data, meta, trial="x")

    def test_too_short_record_keeps_the_take_without_a_model(self):
        """A record too short to identify the model still measures the take; the model is
        None and the reason is a warning and a field (not a rejection)."""
        t, theta, bend = cast_signals(0.55)
        data, meta = make_take(t, make_rod(t, theta, bend))
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", DataQualityWarning)
            r = analyze_take(data, meta, trial="x", settings=AnalysisSettings(method="nls"))
        assert any("model was not identified" in str(w.message) for w in caught)
        assert r.fit is None and "too short" in (r.fit_error or "")
        d = r.to_dict()
        assert (
            d["zeta"] is None
            and d["omega_n_rad_s"] is None
            and "too short" in d["identification_error"]
        )
        assert d["peak_to_peak_m"] > 0

    def test_missing_tip_marker(self, take):
        data, meta, _ = take
        with pytest.raises(TrackError, match="available markers: 'Rod:J0'"):
            analyze_take(data, meta, trial="x", settings=AnalysisSettings(tip_marker="Rod:Tipp"))

    def test_exceptions(self, take):
        data, meta, _ = take
        with pytest.raises(IdentificationError, match="method"):
            analyze_take(data, meta, trial="x", settings=AnalysisSettings(method="fft"))  # type: ignore[arg-type]
        with pytest.raises(IdentificationError, match="window_s"):
            analyze_take(data, meta, trial="x", settings=AnalysisSettings(window_s=0.0))


class TestAnalysisSettingsFromConfig:
    def test_defaults(self):
        s = AnalysisSettings.from_config(load_config())
        assert s.window_s == 1.2 and s.fit_window_s == 1.0 and s.method == "free"
        # one source of every default: the dataclass's own equal defaults.yaml's
        assert s == AnalysisSettings()
        assert s.max_gap_s == 0.05 and s.lowpass_hz is None
        assert s.arm_stop_threshold_rad_s == 0.05
        assert math.isclose(s.min_bend_deg, 3.0)

    @pytest.mark.parametrize(
        ("section", "key", "value", "match"),
        [
            ("analysis", "method", "fft", "analysis.method"),
            ("analysis", "window_s", -1.0, "analysis.window_s"),
            ("tracks", "lowpass_hz", 0.0, "tracks.lowpass_hz"),
            ("tracks", "handle_markers", ["A"], "tracks.handle_markers"),
            ("tracks", "up_axis", "X", "tracks.up_axis"),
        ],
    )
    def test_exceptions(self, section, key, value, match):
        cfg = load_config()
        cfg[section][key] = value
        with pytest.raises(ConfigError, match=match):
            AnalysisSettings.from_config(cfg)

    def test_exclusive_handle(self):
        cfg = load_config()
        cfg["tracks"]["handle_markers"] = "A,B"
        cfg["tracks"]["handle_rigid_body"] = "H"
        with pytest.raises(ConfigError, match="exclusive"):
            AnalysisSettings.from_config(cfg)
