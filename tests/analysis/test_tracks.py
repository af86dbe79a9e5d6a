"""Tests of flycast_analysis.analysis on synthetic takes built in the tests."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pandas as pd
import pytest
from synthetic_takes import FS, cast_signals, make_rod, make_take

from flycast_analysis.analysis import (
    extract_track,
    fill_short_gaps,
    read_track_parquet,
    sanitize_name,
    track_columns,
    write_track_parquet,
)
from flycast_analysis.errors import DataQualityWarning, TrackError
from flycast_analysis.io import MotiveTake


@pytest.fixture(scope="module")
def signals():
    """(t [s], handle angle [rad], bend [rad]) of the synthetic 2 s cast."""
    return cast_signals(2.0)


def truth(signals):
    t, theta, bend = signals
    return t, make_rod(t, theta, bend)


class TestExtractTrack:
    @pytest.mark.parametrize("yaw", [-170.0, -30.0, 0.0, 30.0, 95.0])
    def test_plane_and_coordinates(self, signals, yaw):
        t, pos = truth(signals)
        data, meta = make_take(t, pos, yaw_deg=yaw, origin=(0.0, 0.0, 0.0))
        track, info = extract_track(data, meta)
        assert abs((info.yaw_deg - yaw + 180) % 360 - 180) < 0.5
        n = np.asarray(info.plane_normal)
        assert np.linalg.norm(n) == pytest.approx(1.0)
        assert n[1] == pytest.approx(0.0, abs=1e-12)  # vertical plane
        np.testing.assert_allclose(track["tip_x"], pos["Rod:Tip"][:, 0], atol=1e-3)
        np.testing.assert_allclose(track["tip_y"], pos["Rod:Tip"][:, 1], atol=1e-3)
        np.testing.assert_allclose(track["handle_angle"], signals[1], atol=2e-3)
        assert info.rms_out_of_plane_m < 3e-4
        assert info.tip_marker == "Rod:Tip"
        assert info.handle_markers == ("Rod:J0", "Rod:J1")

    def test_z_up(self, signals):
        # the same take turned to a Z-up world: (X, Y, Z) -> (X, -Z, Y)
        t, pos = truth(signals)
        data, meta = make_take(t, pos, yaw_deg=30.0)
        z = data.copy()
        for name in {c[1] for c in data.columns}:
            z[("Marker", name, "Position", "Y")] = -data[("Marker", name, "Position", "Z")]
            z[("Marker", name, "Position", "Z")] = data[("Marker", name, "Position", "Y")]
        track, info = extract_track(z, meta, up_axis="Z")
        assert info.yaw_deg == pytest.approx(30.0, abs=0.5)
        np.testing.assert_allclose(track["tip_y"], pos["Rod:Tip"][:, 1], atol=1e-3)
        np.testing.assert_allclose(track["handle_angle"], signals[1], atol=2e-3)

    def test_angles_and_deflection(self, signals):
        t, pos = truth(signals)
        track, _ = extract_track(*make_take(t, pos, noise_m=0.0))
        bend = signals[2]
        chord = track["chord_angle"] - track["handle_angle"]
        np.testing.assert_allclose(track["bend_angle"], chord, atol=1e-12)
        # positive bend = tip counter-clockwise of the handle = positive deflection
        big = np.abs(bend) > 0.01
        assert np.all(np.sign(track["deflection_m"][big]) == np.sign(bend[big]))
        np.testing.assert_allclose(track["lag_deflection_m"], -track["deflection_m"])
        d = pos["Rod:Tip"] - pos["Rod:J0"]
        np.testing.assert_allclose(track["chord_length_m"], np.hypot(d[:, 0], d[:, 1]), atol=1e-9)
        assert track["t"].dtype == np.float64 and track["tip_gap"].dtype == bool
        for c in ("m_rod_j1_x", "m_rod_j2_y", "m_arm_shoulder_x"):
            assert (c in track) == c.startswith("m_rod")

    def test_gaps_short_filled_long_flagged(self, signals):
        t, pos = truth(signals)
        gaps = {"Rod:Tip": [(50, 54), (100, 130)]}  # 4 frames (33 ms) and 30 frames (0.25 s)
        data, meta = make_take(t, pos, gaps=gaps)
        with pytest.warns(DataQualityWarning, match="longer than 0.05 s"):
            track, info = extract_track(data, meta)
        assert track["tip_filled"][50:54].all() and not track["tip_filled"][:50].any()
        np.testing.assert_allclose(track["tip_x"][50:54], pos["Rod:Tip"][50:54, 0], atol=1e-3)
        assert track["tip_gap"][100:130].all() and track["tip_x"][100:130].isna().all()
        assert not track["tip_gap"][:100].any()
        assert info.n_filled == 4 and info.n_long_gaps == 1

    def test_max_gap_zero_fills_nothing(self, signals):
        t, pos = truth(signals)
        data, meta = make_take(t, pos, gaps={"Rod:Tip": [(50, 52)]})
        with pytest.warns(DataQualityWarning):
            track, info = extract_track(data, meta, max_gap_s=0.0)
        assert info.n_filled == 0 and track["tip_gap"][50:52].all()

    def test_given_markers(self, signals):
        t, pos = truth(signals)
        data, meta = make_take(t, pos)
        track, info = extract_track(
            data, meta, tip_marker="Rod:J2", handle_markers=("Rod:J0", "Rod:J1")
        )
        assert info.tip_marker == "Rod:J2"
        assert "(given)" in info.choices
        np.testing.assert_allclose(track["tip_x"], pos["Rod:J2"][:, 0], atol=1e-3)

    def test_heuristic_choice(self, signals):
        t, theta, bend = signals
        names = ("Rod:A", "Rod:B", "Rod:C", "Rod:D")
        pos = make_rod(t, theta, bend, names=names)
        with pytest.warns(DataQualityWarning, match="Rod:D chosen by heuristic"):
            track, info = extract_track(*make_take(t, pos, shoulder=None))
        assert info.tip_marker == "Rod:D"
        assert info.handle_markers == ("Rod:A", "Rod:B")
        assert "heuristic" in info.choices
        # no shoulder: +x chosen so the handle turns counter-clockwise (it does here)
        np.testing.assert_allclose(track["handle_angle"], theta, atol=2e-3)

    def test_rigid_body_handle(self, signals):
        t, pos = truth(signals)
        data, meta = make_take(t, pos, rigid_body_theta=signals[1])
        track, info = extract_track(data, meta)
        assert info.handle_source == "rigid body" and info.handle == "rigid body Handle"
        np.testing.assert_allclose(track["handle_angle"], signals[1], atol=1e-9)
        np.testing.assert_allclose(track["handle_x"], pos["Rod:J0"][:, 0], atol=1e-9)

    def test_lowpass(self, signals):
        t, pos = truth(signals)
        data, meta = make_take(t, pos, noise_m=1e-3)
        raw, _ = extract_track(data, meta)
        filt, info = extract_track(data, meta, lowpass_hz=10.0)
        err_raw = np.std(raw["tip_y"] - pos["Rod:Tip"][:, 1])
        err_f = np.std(filt["tip_y"] - pos["Rod:Tip"][:, 1])
        assert err_f < 0.6 * err_raw
        assert info.lowpass_hz == 10.0

    def test_empty(self):
        t = np.arange(10) / FS
        data = pd.DataFrame(index=pd.Index(t, name="t"))
        data.columns = pd.MultiIndex.from_tuples([], names=["type", "name", "field", "axis"])
        with pytest.raises(TrackError, match="no markers in take"):
            extract_track(data, None)

    def test_exceptions(self, signals):
        t, pos = truth(signals)
        data, meta = make_take(t, pos)
        with pytest.raises(TrackError, match=r"'Nope' not in the take.*'Rod:Tip'"):
            extract_track(data, meta, tip_marker="Nope")
        with pytest.raises(TrackError, match="handle marker 'X'"):
            extract_track(data, meta, handle_markers=("Rod:J0", "X"))
        with pytest.raises(TrackError, match="rigid body 'H'"):
            extract_track(data, meta, handle_rigid_body="H")
        with pytest.raises(TrackError, match="up_axis"):
            extract_track(data, meta, up_axis="X")
        with pytest.raises(TrackError, match=r"synthetic\.csv"):
            extract_track(data, meta, tip_marker="Nope")

    def test_warnings(self, signals):
        t, pos = truth(signals)
        data, meta = make_take(t, pos, gaps={"Rod:J0": [(0, 40)]})
        with pytest.warns(DataQualityWarning, match="gap"):
            track, _ = extract_track(data, meta)
        assert track["handle_gap"][:40].all()

    # Regressions found by tests/analysis/test_pipeline_fuzz.py: each used to
    # raise a non-project exception (or overflow downstream).
    @pytest.mark.parametrize("value", [1e305, -1e5, math.inf])
    def test_implausible_coordinate_refused(self, signals, value):
        t, pos = truth(signals)
        data, meta = make_take(t, pos)
        data.loc[data.index[7], ("Marker", "Rod:Tip", "Position", "Y")] = value
        with pytest.raises(TrackError, match=r"synthetic\.csv: marker 'Rod:Tip'.*implausible"):
            extract_track(data, meta)

    def test_implausible_value_in_other_marker_ignored(self, signals):
        t, pos = truth(signals)
        pos["Body:Knee"] = np.full((t.size, 2), 1e300)  # not a rod marker: not used
        track, _ = extract_track(*make_take(t, pos, noise_m=0.0))
        assert np.isfinite(track["tip_x"]).all()

    def test_implausible_rigid_body_rotation_refused(self, signals):
        t, pos = truth(signals)
        data, meta = make_take(t, pos, rigid_body_theta=signals[1])
        data.loc[data.index[3], ("Rigid Body", "Handle", "Rotation", "W")] = 1e308
        with pytest.raises(TrackError, match="rigid body 'Handle' rotation"):
            extract_track(data, meta)

    @pytest.mark.parametrize("rate", [1e-300, 1e308])
    def test_implausible_rate_refused(self, signals, rate):
        t, pos = truth(signals)
        data, meta = make_take(t, pos)
        meta.export_rate_hz = rate
        with pytest.raises(TrackError, match="sample rate"):
            extract_track(data, meta)

    def test_non_finite_time_refused(self, signals):
        t, pos = truth(signals)
        data, meta = make_take(t, pos)
        data.index = pd.Index(np.where(np.arange(t.size) == 5, np.nan, t), name="t")
        with pytest.raises(TrackError, match="finite, increasing time"):
            extract_track(data, meta)

    def test_heuristic_handle_without_common_samples(self, signals):
        # no J0/J1 names, and the two candidate handle markers are never tracked
        # together: used to raise "ValueError: min() arg is an empty sequence"
        t, theta, bend = signals
        pos = make_rod(t, theta, bend, names=("Rod:A", "Rod:B", "Rod:C", "Rod:Tip"))
        half = t.size // 2
        data, meta = make_take(
            t, pos, shoulder=None, gaps={"Rod:A": [(0, half)], "Rod:B": [(half, t.size)],
                                         "Rod:C": [(0, t.size)]},
        )  # fmt: skip
        with pytest.raises(TrackError, match="cannot find the handle axis automatically"):
            extract_track(data, meta)

    def test_shoulder_never_tracked(self, signals):
        # regression (fuzz): nanmean of an all-NaN shoulder ("Mean of empty slice");
        # the counter-clockwise heuristic decides instead
        t, pos = truth(signals)
        data, meta = make_take(t, pos, gaps={"Arm:Shoulder": [(0, t.size)]})
        with warnings.catch_warnings():
            warnings.simplefilter("error", RuntimeWarning)
            track, info = extract_track(data, meta)
        assert "Arm:Shoulder never tracked" in info.choices
        np.testing.assert_allclose(track["handle_angle"], signals[1], atol=2e-3)

    def test_heuristic_tip_without_common_samples(self, signals):
        t, theta, bend = signals
        pos = make_rod(t, theta, bend, names=("Rod:A", "Rod:B", "Rod:C", "Rod:D"))
        gaps = {n: [(0, t.size)] for n in ("Rod:A", "Rod:B", "Rod:C")}
        data, meta = make_take(t, pos, shoulder=None, gaps=gaps)
        with pytest.raises(TrackError, match="cannot choose the tip automatically"):
            extract_track(data, meta)


class TestFillShortGaps:
    def test_cubic_exact_on_cubic(self):
        t = np.arange(50) / FS
        x = 1 + t - 3 * t**2 + 2 * t**3
        y = x.copy()
        y[20:25] = np.nan
        f, m, n_long = fill_short_gaps(t, y, 0.05)
        np.testing.assert_allclose(f, x, atol=1e-9)
        assert m.sum() == 5 and n_long == 0

    def test_edges_not_extrapolated(self):
        t = np.arange(50) / FS
        y = np.sin(t)
        y[:2] = np.nan
        y[-1] = np.nan
        f, m, n_long = fill_short_gaps(t, y, 0.05)
        assert np.isnan(f[:2]).all() and np.isnan(f[-1]) and n_long == 2 and not m.any()

    def test_empty(self):
        f, _m, n = fill_short_gaps(np.arange(3.0), np.full(3, np.nan), 1.0)
        assert np.isnan(f).all() and n == 1

    def test_infinite_refused(self):
        # regression (fuzz): CubicSpline raised ValueError on inf samples
        y = np.sin(np.arange(20.0))
        y[[3, 10]] = [np.nan, np.inf]
        with pytest.raises(TrackError, match="infinite"):
            fill_short_gaps(np.arange(20.0), y, 5.0)


class TestWriteTrackParquet:
    def test_round_trip(self, signals, tmp_path):
        t, pos = truth(signals)
        track, info = extract_track(*make_take(t, pos))
        out = tmp_path / "sub" / "tr.parquet"
        write_track_parquet(track, info, out)
        back, md = read_track_parquet(out)
        pd.testing.assert_frame_equal(back, track)
        assert md["tip_marker"] == "Rod:Tip"
        assert md["yaw_deg"] == pytest.approx(info.yaw_deg)
        assert not list(out.parent.glob(".*tmp"))

    def test_columns_written_as_the_dataframe(self, signals, tmp_path):
        """The track's arrays (the analysis' track, no pandas) give the DataFrame's file."""
        import pyarrow.parquet as pq

        t, pos = truth(signals)
        data, meta = make_take(t, pos, gaps={"Rod:J2": [(20, 60)]})
        track, info = extract_track(data, meta)
        cols, _ = track_columns(data, meta)
        write_track_parquet(track, info, tmp_path / "frame.parquet")
        write_track_parquet(cols, info, tmp_path / "cols.parquet")
        a, b = pq.read_table(tmp_path / "frame.parquet"), pq.read_table(tmp_path / "cols.parquet")
        assert a.column("m_rod_j2_x").null_count == 40  # NaN -> null, as from_pandas
        assert a.equals(b)
        pd.testing.assert_frame_equal(
            read_track_parquet(tmp_path / "cols.parquet")[0], track, check_exact=True
        )


def test_track_of_arrays_equals_track_of_dataframe(signals):
    """track_columns on a MotiveTake: extract_track's DataFrame, column for column, bitwise."""
    t, pos = truth(signals)
    theta = signals[1]
    data, meta = make_take(t, pos, gaps={"Rod:Tip": [(50, 53)]}, rigid_body_theta=theta)
    take = MotiveTake(
        t=data.index.to_numpy(), values=data.to_numpy(), keys=tuple(tuple(k) for k in data.columns)
    )
    for kwargs in ({}, {"handle_rigid_body": "Handle"}):
        frame, info = extract_track(data, meta, **kwargs)
        cols, info2 = track_columns(take, meta, **kwargs)
        assert info2 == info and list(cols) == list(frame.columns)
        for k, v in cols.items():
            assert v.dtype == frame[k].dtype and v.tobytes() == frame[k].to_numpy().tobytes(), k


def test_sanitize_name():
    assert sanitize_name("Rod:J0") == "rod_j0"
    assert sanitize_name("Unlabeled 1036") == "unlabeled_1036"
    assert sanitize_name("::") == "marker"
    assert math.isfinite(1.0)
