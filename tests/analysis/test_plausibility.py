"""Tests of flycast_analysis.analysis.check_plausibility: is a take a plausible cast of the rod?

Takes are simulated casts of the Table 1 rod (:func:`simulate_cast`) exported
by :func:`export_motive_csv` (0.1 mm noise, yaw 30 deg, Y up) and then made
wrong the way a lab's take goes wrong: a Z-up export (world coordinates
rotated here), a header whose Length Units or Export Frame Rate is not the
data's, swapped marker labels, two casts in one take. Each wrong take was
accepted by the pipeline before the checks (silently wrong numbers); each must
now be refused with the message named in the task, and the good takes, a back
cast, shaped casts (a wrist correction after the RSP, tests/data/shaped/) and a
take with occluded frames must pass. Known answers: the straight rod is
sum(rod.length_mm) = 2.658 m, the handle 0.328 m; 0.1 mm noise gives 1e-4 m out
of plane, the wrong up axis 0.55 m.
"""

from __future__ import annotations

import json
import math
import warnings
from dataclasses import replace

import numpy as np
import paths
import pytest

from flycast_analysis.analysis import (
    AnalysisSettings,
    analyze_file,
    analyze_take,
    check_plausibility,
    track_columns,
)
from flycast_analysis.cli import main
from flycast_analysis.config import load_config
from flycast_analysis.errors import ConfigError, DataQualityWarning, TrackError
from flycast_analysis.io import MotiveTake, export_motive_csv, read_motive_take
from flycast_analysis.run import check_config
from flycast_analysis.sim import (
    ArmParams,
    RodParams,
    SampledTrajectory,
    cast_from_config,
    simulate_cast,
)

SHAPED = paths.DATA / "shaped"
ROD_M, HANDLE_M = 2.658, 0.328


# ------------------------------------------------------------------ takes
class Then:
    """Cast ``a``, then cast ``b`` from ``t2_s`` on (``b`` starts where ``a`` ends): two casts."""

    name = "two casts"

    def __init__(self, a, b, t2_s):
        self.a, self.b, self.t2 = a, b, t2_s

    @property
    def t_end_s(self):
        return self.t2 + self.b.t_end_s

    def evaluate(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        qa, qda, qdda = self.a.evaluate(t)
        qb, qdb, qddb = self.b.evaluate(t - self.t2)
        qb0 = self.b.evaluate(np.zeros(1))[0][0]
        late = (t >= self.t2)[:, None]
        return (
            np.where(late, qa + qb - qb0, qa),
            np.where(late, qda + qdb, qda),
            np.where(late, qdda + qddb, qdda),
        )


@pytest.fixture(scope="module")
def cfg():
    return load_config()


@pytest.fixture(scope="module")
def settings(cfg):
    return AnalysisSettings.from_config(cfg)


def _simulate(cfg, traj, duration_s=2.0):
    rod = RodParams.from_config(cfg["rod"])
    arm = ArmParams.from_config(cfg["arm"])
    return simulate_cast(rod, arm, traj, dt_s=1e-3, duration_s=duration_s).to_frame()


@pytest.fixture(scope="module")
def takes(tmp_path_factory):
    return tmp_path_factory.mktemp("plausible")


@pytest.fixture(scope="module")
def forward(cfg, takes):
    """A good forward cast: 2 s, mm, format 1.25 (6-decimal Time)."""
    path = takes / "forward.csv"
    export_motive_csv(_simulate(cfg, cast_from_config(cfg, "forward")), path)
    return path


def _analyze(path_or_take, settings, meta=None):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataQualityWarning)
        if meta is None:
            return analyze_file(path_or_take, settings=settings)
        return analyze_take(path_or_take, meta, trial="t", settings=settings)


def _z_up(take):
    """The take as a Z-up export: world (x, y, z) -> (x, -z, y), a rotation about +X."""
    v = take.values.copy()
    where = {k: i for i, k in enumerate(take.keys)}
    for (typ, name, field, axis), i in where.items():
        if field == "Position" and axis == "Y":
            j = where[(typ, name, field, "Z")]
            v[:, i], v[:, j] = -take.values[:, j], take.values[:, i]
    return MotiveTake(t=take.t, values=v, keys=take.keys)


def _relabel(take, mapping):
    keys = tuple((k[0], mapping.get(k[1], k[1]), k[2], k[3]) for k in take.keys)
    return MotiveTake(t=take.t, values=take.values, keys=keys)


def _edit_header(src, dst, old, new):
    text = src.read_text()
    assert old in text.splitlines()[0]
    dst.write_text(text.replace(old, new, 1))
    return dst


def _rate_100(src, dst):
    """The take with Export Frame Rate 100 in its header; its data are at 120 Hz."""
    return _edit_header(src, dst, "Export Frame Rate,120.000000", "Export Frame Rate,100.000000")


# ------------------------------------------------------------------ good takes
class TestGoodTakes:
    def test_forward(self, forward, settings):
        res = _analyze(forward, settings)
        p = res.plausibility
        assert p.rod_length_m == pytest.approx(ROD_M, rel=2e-3)
        assert p.rod_length_ratio == pytest.approx(1.0, abs=2e-3)
        assert p.rms_out_of_plane_m == pytest.approx(1e-4, rel=0.2)
        assert p.rate_mismatch < 1e-4 and len(p.stroke_times_s) == 1
        assert 0.4 < p.stroke_times_s[0] < res.rsp.t_s  # the stroke comes before the RSP
        d = res.to_dict()["details"]["plausibility"]
        assert d["stroke_times_s"] == list(p.stroke_times_s)
        assert res.peak_to_peak.value_m == pytest.approx(2.63, rel=0.01)

    def test_back_cast(self, cfg, takes, settings):
        path = takes / "back.csv"
        export_motive_csv(_simulate(cfg, cast_from_config(cfg, "back")), path, units="m")
        res = _analyze(path, settings)
        assert res.plausibility.rod_length_ratio == pytest.approx(1.0, abs=2e-3)
        assert len(res.plausibility.stroke_times_s) == 1

    def test_occluded_frames(self, cfg, takes, settings):
        """A few frames lost on the tip (filled) and a long gap on a mid-rod marker pass."""
        path = takes / "occluded.csv"
        gaps = [("Rod:Tip", 0.9, 0.93), ("Rod:J0", 0.5, 0.52), ("Rod:J2", 1.0, 1.4)]
        sim = _simulate(cfg, cast_from_config(cfg, "forward"))
        export_motive_csv(sim, path, gaps=gaps, seed=3)
        res = _analyze(path, settings)
        assert res.track_info.n_filled > 0
        assert res.plausibility.rod_length_ratio == pytest.approx(1.0, abs=2e-3)

    def test_z_up_take_read_as_z_up(self, forward, settings):
        take, meta = read_motive_take(forward)
        res = _analyze(_z_up(take), replace(settings, up_axis="Z"), meta)
        assert res.plausibility.rms_out_of_plane_m < 2e-4

    @pytest.mark.parametrize("name", ["forward_iter1", "back_iter1", "table1_iter3"])
    def test_shaped_casts(self, cfg, takes, settings, name):
        """A cast and its wrist correction (the rebound) are one cast.

        Analysed as the workflow does: 4 s records and the free decay, as
        config/config.yaml (the correction lasts to 1.725 s; a 2 s record cannot
        identify the model after it).
        """
        traj = SampledTrajectory.from_csv(SHAPED / f"{name}.csv")
        path = takes / f"shaped_{name}.csv"
        export_motive_csv(_simulate(cfg, traj, duration_s=4.0), path)
        res = _analyze(path, replace(settings, method="free"))
        assert len(res.plausibility.stroke_times_s) == 1
        assert res.arm_stop.t_s > 1.7  # the arm stops after the correction, not before it
        assert res.peak_to_peak.value_m < 0.1  # shaped: far below the nominal cast's 2.6 m

    def test_consistent_lower_rate(self, cfg, takes, settings):
        """Capture = export = 100 Hz, Time column at 100 Hz: a different rate is not a mismatch."""
        path = takes / "rate100.csv"
        export_motive_csv(_simulate(cfg, cast_from_config(cfg, "forward")), path, rate_hz=100.0)
        assert _analyze(path, settings).rate_hz == 100.0

    def test_ms_rounded_time_column(self, cfg, takes, settings):
        """Format 1.23 rounds Time to 1 ms: its rate is still the export rate (< 1e-4 off)."""
        path = takes / "v123.csv"
        export_motive_csv(
            _simulate(cfg, cast_from_config(cfg, "forward")), path, format_version="1.23"
        )
        res = _analyze(path, settings)
        assert res.plausibility.rate_mismatch < 1e-4

    def test_no_meta(self, forward, settings):
        """A take without Motive metadata (no Time-column rate): the rate check is skipped."""
        take, _ = read_motive_take(forward)
        res = _analyze(take.to_frame(), settings, meta=object())
        assert math.isnan(res.plausibility.rate_mismatch)


# ------------------------------------------------------------------ 1. the up axis
class TestUpAxis:
    def test_z_up_read_as_y_up(self, forward, settings):
        take, meta = read_motive_take(forward)
        with pytest.raises(TrackError) as exc:
            _analyze(_z_up(take), settings, meta)
        msg = str(exc.value)
        assert msg.startswith(f"{forward}: the rod markers are 0.5")  # file and value
        assert "analysis.max_out_of_plane_m = 0.05 m" in msg
        assert "tracks.up_axis is 'Y' but the take fits a Z-up plane (0.0001 m)" in msg
        assert msg.endswith("set tracks.up_axis: Z")

    def test_y_up_read_as_z_up(self, forward, settings):
        with pytest.raises(
            TrackError, match=r"is 'Z' but the take fits a Y-up plane .*: set tracks\.up_axis: Y$"
        ):
            _analyze(forward, replace(settings, up_axis="Z"))

    def test_neither_axis_fits(self, forward, settings):
        """The casting plane tilted 40 deg from vertical (about world X): no up axis fits."""
        take, meta = read_motive_take(forward)
        c, s = math.cos(math.radians(40)), math.sin(math.radians(40))
        v = take.values.copy()
        where = {k: i for i, k in enumerate(take.keys)}
        for (typ, name, field, axis), i in where.items():
            if field == "Position" and axis == "Y":
                j = where[(typ, name, field, "Z")]
                y, z = take.values[:, i], take.values[:, j]
                v[:, i], v[:, j] = c * y - s * z, s * y + c * z
        tilted = MotiveTake(t=take.t, values=v, keys=take.keys)
        with pytest.raises(TrackError, match=r"a Z-up plane fits no better \(0\.\d+ m\)"):
            _analyze(tilted, settings, meta)


# ------------------------------------------------------------------ 2. rod length and unit
class TestRodLength:
    def test_mm_values_in_a_meters_file(self, forward, takes, settings):
        path = _edit_header(
            forward, takes / "mm_as_m.csv", "Length Units,Millimeters", "Length Units,Meters"
        )
        with pytest.raises(TrackError) as exc:
            _analyze(path, settings)
        msg = str(exc.value)
        assert msg.startswith(f"{path}: the rod measures 265")
        assert "1000 times the configured rod (rod.length_mm, 2.658 m" in msg
        assert "analysis.rod_length_tolerance = 0.2" in msg
        assert "Length Units is 'Meters' but the values fit Millimeters" in msg

    def test_meters_values_in_a_centimeters_file(self, cfg, takes, settings):
        path = takes / "m.csv"
        export_motive_csv(_simulate(cfg, cast_from_config(cfg, "forward")), path, units="m")
        bad = _edit_header(
            path, takes / "m_as_cm.csv", "Length Units,Meters", "Length Units,Centimeters"
        )
        with pytest.raises(TrackError, match=r"0\.01 times .* values fit Meters"):
            _analyze(bad, settings)

    def test_another_rod_configured(self, forward, cfg):
        """rod.length_mm of a 5 m rod: the measured 2.66 m is refused (no unit blamed)."""
        other = dict(cfg, rod=dict(cfg["rod"], length_mm=[328, 1200, 1200, 1200, 1072]))
        with pytest.raises(TrackError) as exc:
            _analyze(forward, AnalysisSettings.from_config(other))
        msg = str(exc.value)
        assert "0.532 times the configured 5 m (rod.length_mm)" in msg
        assert "outside 1 +- analysis.rod_length_tolerance = 0.2" in msg
        assert "rod.length_mm is not this rod's" in msg and "Length Units" not in msg

    def test_tip_marker_mid_rod(self, forward, settings):
        """The tip given as Rod:J2 (1.088 m out): refused, naming the marker at the tip."""
        with pytest.raises(TrackError) as exc:
            _analyze(forward, replace(settings, tip_marker="Rod:J2"))
        msg = str(exc.value)
        assert "to the tip marker 'Rod:J2' when straight" in msg and "0.409 times" in msg
        assert "marker 'Rod:Tip' reaches 2.65" in msg

    def test_farthest_fallback_on_a_take_without_its_tip(self, cfg, takes, settings):
        """tip_fallback farthest picks Rod:J2 (1.088 m of 2.658): refused, saying it was a guess."""
        path = takes / "tipless.csv"
        sim = _simulate(cfg, cast_from_config(cfg, "forward"))
        export_motive_csv(sim, path, stations=["J0", "J1", "J2"], arm_markers=False)
        with pytest.raises(TrackError) as exc:
            _analyze(path, replace(settings, tip_fallback="farthest"))
        msg = str(exc.value)
        assert "to the tip marker 'Rod:J2' when straight" in msg
        assert "the tip marker (chosen by heuristic: no marker is named like *tip*) is not" in msg


# ------------------------------------------------------------------ 3. the tip on the handle
class TestTipOnHandle:
    @pytest.mark.parametrize(
        ("swap", "where"),
        [("Rod:J1", "the handle butt"), ("Rod:J0", "'Rod:J1'")],
        ids=["tip-label-on-J1", "tip-label-on-J0"],
    )
    def test_swapped_labels(self, forward, settings, swap, where):
        """The Tip label on a handle marker (and that marker's label on the tip)."""
        take, meta = read_motive_take(forward)
        bad = _relabel(take, {"Rod:Tip": swap, swap: "Rod:Tip"})
        with pytest.raises(TrackError) as exc:
            _analyze(bad, settings, meta)
        msg = str(exc.value)
        assert msg.startswith(f"{forward}: the tip marker 'Rod:Tip' is 0.328 m from {where}")
        assert "it is on the handle, not at the rod tip" in msg
        assert "farther than the handle is long: one of them is not on the handle" in msg
        assert "rod.length_mm[0]" in msg and "analysis.rod_length_tolerance = 0.2" in msg
        assert "arm never stops" not in msg

    def test_tip_marker_on_the_handle(self, cfg, takes, settings):
        """A marker named Rod:Tip 0.16 m along the handle, none at the tip."""
        path = takes / "handle_tip.csv"
        sim = _simulate(cfg, cast_from_config(cfg, "forward"))
        export_motive_csv(sim, path, stations=["J0", "J1", "J2", "J3", "J4", 0.06])
        take, meta = read_motive_take(path)
        bad = _relabel(take, {"Rod:S006": "Rod:Tip"})
        with pytest.raises(
            TrackError, match=r"'Rod:Tip' is 0\.160 m from the handle butt: it is on"
        ):
            _analyze(bad, settings, meta)


# ------------------------------------------------------------------ 4. one cast per take
class TestOneCast:
    @pytest.mark.parametrize("pause_s", [0.0, 0.7])
    def test_two_casts(self, cfg, takes, settings, pause_s):
        """A forward cast, then a back cast ``pause_s`` after its end (0: back to back)."""
        fwd, back = cast_from_config(cfg, "forward"), cast_from_config(cfg, "back")
        t2 = fwd.t_end_s + pause_s
        path = takes / f"two_{pause_s}.csv"
        export_motive_csv(_simulate(cfg, Then(fwd, back, t2), duration_s=t2 + 2.0), path)
        with pytest.raises(TrackError) as exc:
            _analyze(path, settings)
        msg = str(exc.value)
        # the strokes peak where the wrist's Gaussian does: mu_w = 0.48 s after each start
        times = [
            float(x) for x in msg.split("peak speed at t = ")[1].split(" s)")[0].split(" and ")
        ]
        np.testing.assert_allclose(times, [0.48, t2 + 0.48], atol=0.02)
        assert msg.startswith(f"{path}: 2 casts in one take")
        assert "analysis.max_stroke_pause_s = 0.15 s" in msg
        assert "analysis.arm_stop_threshold_rad_s = 0.05 rad/s" in msg
        assert "export each cast as its own take" in msg

    def test_longer_pause_allowed(self, cfg, takes, settings):
        """The same take passes the stroke check when the config allows 2 s pauses in a cast."""
        fwd, back = cast_from_config(cfg, "forward"), cast_from_config(cfg, "back")
        path = takes / "two_allowed.csv"
        export_motive_csv(_simulate(cfg, Then(fwd, back, 1.5), duration_s=3.5), path)
        take, meta = read_motive_take(path)
        s = replace(settings, max_stroke_pause_s=2.0)
        track, info = track_columns(take, meta, tip_fallback="refuse")
        assert len(check_plausibility(take, meta, track, info, s).stroke_times_s) == 1


# ------------------------------------------------------------------ 5. frame rate
class TestFrameRate:
    def test_export_rate_100_on_120_hz_data(self, forward, takes, settings):
        path = _rate_100(forward, takes / "rate.csv")
        with pytest.raises(TrackError) as exc:
            _analyze(path, settings)
        msg = str(exc.value)
        assert msg.startswith(f"{path}: Export Frame Rate 100 Hz is not the rate of the data")
        assert "Time column advances at 120 Hz per frame" in msg
        assert "as its Capture Frame Rate 120 Hz says" in msg
        assert "mismatch of 16.7% > analysis.max_rate_mismatch = 0.01" in msg
        assert "correct Export Frame Rate in line 1" in msg

    def test_reader_records_the_time_column_rate(self, forward, takes):
        path = _rate_100(forward, takes / "rate2.csv")
        _, meta = read_motive_take(path)
        assert meta.export_rate_hz == 100.0
        assert meta.time_column_rate_hz == pytest.approx(120.0, rel=1e-5)
        assert meta.to_dict()["time_column_rate_hz"] == pytest.approx(120.0, rel=1e-5)


# ------------------------------------------------------------------ the CLI
class TestCli:
    def test_refused_take_exits_1_with_one_line(self, forward, takes, tmp_path, capsys):
        path = _edit_header(
            forward, takes / "cli_mm.csv", "Length Units,Millimeters", "Length Units,Meters"
        )
        out = tmp_path / "o.json"
        assert main(["analyze", str(path), "-o", str(out)]) == 1
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and not out.exists()
        assert err[0].startswith(f"flycast analyze: error: {path}: the rod measures")

    def test_batch_records_a_rejected_trial(self, forward, takes, tmp_path, capsys):
        """analyze-batch: the refused take gets its rejected record; the good one is analysed."""
        bad = _rate_100(forward, takes / "batch_rate.csv")
        rc = main(["pipeline", "analyze-batch", str(forward), str(bad), "--out-dir", str(tmp_path),
                   "--track-dir", str(tmp_path)])  # fmt: skip
        assert rc == 0
        rec = json.loads((tmp_path / "batch_rate.json").read_text())
        assert rec["status"] == "rejected"
        assert "Export Frame Rate 100 Hz is not the rate of the data" in rec["error"]
        good = json.loads((tmp_path / "forward.json").read_text())
        assert good["details"]["plausibility"]["rod_length_ratio"] == pytest.approx(1, abs=2e-3)
        assert "1 analysed, 1 rejected" in capsys.readouterr().out


# ------------------------------------------------------------------ settings
class TestSettings:
    def test_defaults(self, settings):
        d = AnalysisSettings()
        for key in (
            "max_rate_mismatch",
            "rod_length_tolerance",
            "max_out_of_plane_m",
            "max_stroke_pause_s",
            "rod_length_m",
            "handle_length_m",
        ):
            assert getattr(settings, key) == pytest.approx(getattr(d, key)), key
        assert settings.rod_length_m == pytest.approx(ROD_M)
        assert settings.handle_length_m == pytest.approx(HANDLE_M)
        assert (settings.max_out_of_plane_m, settings.max_stroke_pause_s) == (0.05, 0.15)

    @pytest.mark.parametrize(
        ("key", "value", "match"),
        [
            ("rod_length_tolerance", 1.5, r"analysis.rod_length_tolerance must be in \(0, 1\)"),
            ("max_rate_mismatch", 0.0, "analysis.max_rate_mismatch must be > 0"),
            ("max_out_of_plane_m", -1.0, "analysis.max_out_of_plane_m must be > 0"),
            ("max_stroke_pause_s", "x", "analysis.max_stroke_pause_s must be a number"),
        ],
    )
    def test_exceptions(self, cfg, key, value, match):
        bad = dict(cfg, analysis=dict(cfg["analysis"], **{key: value}))
        with pytest.raises(ConfigError, match=match):
            AnalysisSettings.from_config(bad)
        with pytest.raises(ConfigError, match=match):
            check_config(bad)

    def test_size_bounds(self, cfg):
        bad = dict(cfg, analysis=dict(cfg["analysis"], max_stroke_pause_s=1e6))
        with pytest.raises(ConfigError, match=r"analysis.max_stroke_pause_s must be .* <= 60"):
            check_config(bad)

    def test_rod_lengths(self, cfg):
        bad = dict(cfg, rod=dict(cfg["rod"], length_mm=[328, -1]))
        with pytest.raises(ConfigError, match=r"rod.length_mm\[1\] must be > 0"):
            AnalysisSettings.from_config(bad)
        s = AnalysisSettings.from_config({**cfg, "rod": {}})  # no rod lengths: Table 1
        assert s.rod_length_m == pytest.approx(ROD_M)
        with pytest.raises(ConfigError, match=r"missing config key analysis.window_s"):
            AnalysisSettings.from_config(
                {**cfg, "analysis": {k: v for k, v in cfg["analysis"].items() if k != "window_s"}}
            )
