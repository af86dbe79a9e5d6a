"""Tests of flycast_analysis.io (synthetic Motive exports) and ``flycast export-motive``.

The input is an analytic motion in the simulator's column convention: a
straight rod of the Table 1 link lengths rotating about a fixed wrist with a
damped oscillation, theta(t) = TH0 + A exp(-t / TAU) sin(W t), so every exported
coordinate has a closed-form truth. The CSV is parsed here with a few lines of
code independent of the package's reader (the round trip through the reader
is a separate test).
"""

from __future__ import annotations

import hashlib
import json
import math
import re

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from scipy.spatial.transform import Rotation

from flycast_analysis.cli import main
from flycast_analysis.errors import ConfigError, SimulationError
from flycast_analysis.io import ExportInfo, export_motive_csv, parse_gaps, parse_stations

L = np.array([0.328, 0.760, 0.559, 0.623, 0.388])  # Table 1 link lengths [m]
WRIST = (0.45, 0.10)  # J0 in the cast frame [m]
ELBOW = (0.25, -0.05)
TH0, A, TAU, W = 0.4, 0.15, 0.5, 2 * np.pi * 3.0  # [rad], [rad], [s], [rad/s]
DEFAULT_MARKERS = (
    "Rod:J0", "Rod:J1", "Rod:J2", "Rod:J3", "Rod:J4", "Rod:Tip", "Arm:Shoulder", "Arm:Elbow",
)  # fmt: skip


def _theta(t):
    return TH0 + A * np.exp(-t / TAU) * np.sin(W * t)


def _cast_points(t):
    """Exact cast-frame joints J0..J5, shape (6, len(t), 2) [m]."""
    th = _theta(np.asarray(t, dtype=float))
    arc = np.concatenate([[0.0], np.cumsum(L)])
    return np.stack(
        [np.stack([WRIST[0] + s * np.cos(th), WRIST[1] + s * np.sin(th)], axis=1) for s in arc]
    )


def _sim(duration_s=2.0, dt_s=1e-3):
    t = np.arange(round(duration_s / dt_s) + 1) * dt_s
    j = _cast_points(t)
    cols = {"t": t}
    for i in range(j.shape[0]):
        cols[f"x_J{i}"] = j[i, :, 0]
        cols[f"y_J{i}"] = j[i, :, 1]
    cols["x_elbow"] = np.full_like(t, ELBOW[0])
    cols["y_elbow"] = np.full_like(t, ELBOW[1])
    cols["handle_angle"] = _theta(t)
    return pd.DataFrame(cols)


@pytest.fixture(scope="module")
def sim():
    return _sim()


def _read(path):
    """Independent parse: (lines, {name: (F, k) array}, frames, times); '' -> NaN."""
    raw = path.read_bytes()
    lines = raw.decode("utf-8").split("\r\n")
    assert lines[-1] == ""
    lines = lines[:-1]
    i_frame = next(i for i, ln in enumerate(lines) if ln.startswith("Frame,"))
    names = lines[3].split(",")
    rows = [ln.split(",") for ln in lines[i_frame + 1 :]]
    values = np.array([[float(c) if c else np.nan for c in r[2:]] for r in rows])
    out = {}
    for j, name in enumerate(names[2:]):
        out.setdefault(name, []).append(values[:, j])
    data = {k: np.stack(v, axis=1) for k, v in out.items()}
    frames = np.array([int(r[0]) for r in rows])
    times = np.array([float(r[1]) for r in rows])
    return lines, data, frames, times


def _world(xy, yaw_deg, origin):
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    return np.stack(
        [origin[0] + xy[..., 0] * c, origin[1] + xy[..., 1], origin[2] - xy[..., 0] * s], axis=-1
    )


EXACT = {"noise_mm": 0.0, "units": "m", "yaw_deg": 0.0, "origin_m": (0.0, 0.0, 0.0)}


class TestExportMotiveCsv:
    def test_default_markers_and_info(self, sim, tmp_path):
        info = export_motive_csv(sim, tmp_path / "a.csv")
        assert info.markers == DEFAULT_MARKERS
        assert info.n_frames == 241  # 2 s at 120 Hz, frames 0..240
        assert info.rigid_bodies == ()
        assert (info.format_version, info.units, info.rate_hz) == ("1.25", "mm", 120.0)
        assert info.origin_m == (0.0, 1.4, 0.0)
        d = info.to_dict()
        assert json.loads(json.dumps(d)) == d
        assert isinstance(info, ExportInfo)

    def test_known_positions(self, sim, tmp_path):
        info = export_motive_csv(sim, tmp_path / "a.csv", **EXACT)
        _, data, frames, _ = _read(tmp_path / "a.csv")
        truth = _cast_points(frames / 120.0)
        for k, name in enumerate(DEFAULT_MARKERS[:6]):
            got = data[name]
            np.testing.assert_allclose(got[:, :2], truth[k], atol=1e-6, rtol=0)
            np.testing.assert_allclose(got[:, 2], 0.0, atol=1e-6)
        np.testing.assert_allclose(data["Arm:Elbow"], np.tile([*ELBOW, 0.0], (info.n_frames, 1)))
        np.testing.assert_allclose(data["Arm:Shoulder"], 0.0, atol=1e-12)

    def test_linear_interpolation_error(self, sim, tmp_path):
        # Linear: equals np.interp of the sim columns (to the 6-decimal rounding), and
        # its error against the truth is within the bound h^2/8 max|a|.
        export_motive_csv(sim, tmp_path / "a.csv", interpolation="linear", **EXACT)
        _, data, frames, _ = _read(tmp_path / "a.csv")
        t_out = frames / 120.0
        tip = data["Rod:Tip"]
        np.testing.assert_allclose(tip[:, 0], np.interp(t_out, sim.t, sim.x_J5), atol=1e-6, rtol=0)
        truth = _cast_points(t_out)[5]
        t_fine = np.linspace(0, 2, 200001)
        acc = np.gradient(np.gradient(_cast_points(t_fine)[5], t_fine, axis=0), t_fine, axis=0)
        bound = 1e-3**2 / 8 * np.abs(acc).max() + 1e-6
        err_lin = np.abs(tip[:, :2] - truth).max()
        assert err_lin <= bound
        assert err_lin > 1e-6  # measurable: ~1e-5 m at |a| ~ 100 m/s^2
        # ... and the cubic default is far better on the same motion.
        export_motive_csv(sim, tmp_path / "c.csv", **EXACT)
        err_cub = np.abs(_read(tmp_path / "c.csv")[1]["Rod:Tip"][:, :2] - truth).max()
        assert err_cub < 1e-6 < err_lin / 10

    def test_mm_scaling(self, sim, tmp_path):
        kw = {**EXACT, "noise_mm": 0.1}
        export_motive_csv(sim, tmp_path / "m.csv", **kw)
        export_motive_csv(sim, tmp_path / "mm.csv", **{**kw, "units": "mm"})
        lm, dm, _, _ = _read(tmp_path / "m.csv")
        lmm, dmm, _, _ = _read(tmp_path / "mm.csv")
        assert "Length Units,Meters," in lm[0]
        assert "Length Units,Millimeters," in lmm[0]
        for name in DEFAULT_MARKERS:  # same noise draw: mm = 1000 m up to the m file's rounding
            np.testing.assert_allclose(dmm[name], 1000.0 * dm[name], atol=1e-3, rtol=0)

    @pytest.mark.parametrize("yaw_deg", [0.0, 30.0, 90.0, -45.0], ids=["0", "30", "90", "-45"])
    def test_yaw_rotation(self, sim, tmp_path, yaw_deg):
        origin = (1.0, 1.5, -2.0)
        kw = {**EXACT, "yaw_deg": yaw_deg, "origin_m": origin}
        export_motive_csv(sim, tmp_path / "a.csv", **kw)
        _, data, frames, _ = _read(tmp_path / "a.csv")
        truth = _world(_cast_points(frames / 120.0), yaw_deg, origin)
        for k, name in enumerate(DEFAULT_MARKERS[:6]):
            np.testing.assert_allclose(data[name], truth[k], atol=1e-6, rtol=0)
        # A point at cast x = 1 (y = 0) lands at origin + (cos yaw, 0, -sin yaw).
        np.testing.assert_allclose(
            _world(np.array([1.0, 0.0]), yaw_deg, (0, 0, 0)),
            [math.cos(math.radians(yaw_deg)), 0.0, -math.sin(math.radians(yaw_deg))],
        )

    def test_yaw_90_points_cast_x_to_minus_z(self, tmp_path):
        s = _sim(0.1)
        export_motive_csv(s, tmp_path / "a.csv", **{**EXACT, "yaw_deg": 90.0})
        _, data, _, _ = _read(tmp_path / "a.csv")
        j0 = data["Rod:J0"][0]
        np.testing.assert_allclose(j0, [0.0, WRIST[1], -WRIST[0]], atol=1e-6)

    def test_default_origin_from_meta(self, sim, tmp_path):
        info = export_motive_csv(sim, tmp_path / "a.csv", meta={"arm": {"shoulder_height_m": 1.2}})
        assert info.origin_m == (0.0, 1.2, 0.0)
        _, data, _, _ = _read(tmp_path / "a.csv")
        assert abs(np.mean(data["Arm:Shoulder"][:, 1]) - 1200.0) < 0.05  # [mm], noise averaged

    def test_noise_sd(self, sim, tmp_path):
        kw = {**EXACT, "units": "mm"}
        export_motive_csv(sim, tmp_path / "exact.csv", **kw)
        export_motive_csv(sim, tmp_path / "noisy.csv", **{**kw, "noise_mm": 0.1, "seed": 7})
        _, d0, _, _ = _read(tmp_path / "exact.csv")
        _, d1, _, _ = _read(tmp_path / "noisy.csv")
        res = np.concatenate([(d1[n] - d0[n]).ravel() for n in DEFAULT_MARKERS])
        assert res.size == 241 * 8 * 3
        assert abs(res.std() - 0.1) < 0.01  # within 10 % of noise_mm
        assert abs(res.mean()) < 0.01
        # independent per coordinate: X and Z residuals uncorrelated
        assert abs(np.corrcoef(res[0::3], res[2::3])[0, 1]) < 0.1

    def test_gaps(self, sim, tmp_path):
        gaps = [("Rod:Tip", 0.9, 0.95), ("Rod:J3", 1.2, 1.3)]
        export_motive_csv(sim, tmp_path / "a.csv", gaps=gaps)
        lines, data, frames, _ = _read(tmp_path / "a.csv")
        t = frames / 120.0
        for name in DEFAULT_MARKERS:
            empty = np.isnan(data[name])
            assert (empty.all(axis=1) == empty.any(axis=1)).all()  # whole triples
            want = np.zeros(t.size, bool)
            for g, a, b in gaps:
                if g == name:
                    want |= (t >= a) & (t <= b)
            np.testing.assert_array_equal(empty[:, 0], want, err_msg=name)
        assert np.isnan(data["Rod:Tip"][:, 0]).sum() == 7  # frames 108..114, both ends inclusive
        # empty cells, not missing ones: every row keeps the Frame row's width
        width = lines[7].count(",")
        assert all(ln.count(",") == width for ln in lines[8:])

    def test_gap_on_rigid_body(self, sim, tmp_path):
        export_motive_csv(
            sim, tmp_path / "a.csv", rigid_body_handle=True, gaps=[("Handle", 0, 0.1)]
        )
        _, data, frames, _ = _read(tmp_path / "a.csv")
        hb = data["Handle"]
        assert np.isnan(hb[frames <= 12]).all() and not np.isnan(hb[frames > 12]).any()

    def test_deterministic_bytes(self, sim, tmp_path):
        kw = {"rigid_body_handle": True, "gaps": [("Rod:Tip", 0.5, 0.6)]}
        export_motive_csv(sim, tmp_path / "a.csv", seed=3, **kw)
        export_motive_csv(sim, tmp_path / "b.csv", seed=3, **kw)
        export_motive_csv(sim, tmp_path / "c.csv", seed=4, **kw)
        a, b, c = ((tmp_path / f"{x}.csv").read_bytes() for x in "abc")
        assert a == b
        assert a != c
        # header identical, data differ
        assert a.split(b"\r\n")[:8] == c.split(b"\r\n")[:8]

    def test_rigid_body_does_not_change_marker_noise(self, sim, tmp_path):
        export_motive_csv(sim, tmp_path / "a.csv", seed=5)
        export_motive_csv(sim, tmp_path / "b.csv", seed=5, rigid_body_handle=True)
        da, db = _read(tmp_path / "a.csv")[1], _read(tmp_path / "b.csv")[1]
        for name in DEFAULT_MARKERS:
            np.testing.assert_array_equal(da[name], db[name])

    def test_header_1_25(self, tmp_path):
        s = _sim(0.05)
        info = export_motive_csv(
            s, tmp_path / "a.csv", stations=("J0", "tip"), arm_markers=False, rate_hz=120.0
        )
        raw = (tmp_path / "a.csv").read_bytes()
        assert raw.count(b"\n") == raw.count(b"\r\n")  # CRLF only
        assert not raw.startswith(b"\xef\xbb\xbf")
        lines = raw.decode().split("\r\n")
        ids = ['"{}:{}"'.format(*_split(_hex("Marker", n))) for n in ("Rod:J0", "Rod:Tip")]
        expected = [
            "Format Version,1.25,Take Name,Take 2026-01-01 12.00.00 PM,Take Notes,,"
            "Capture Frame Rate,120.000000,Export Frame Rate,120.000000,"
            "Capture Start Time,2026-01-01 12.00.00.000 PM,Capture Start Frame,0,"
            "Total Frames in Take,7,Total Exported Frames,7,Rotation Type,Quaternion,"
            "Length Units,Millimeters,Coordinate Space,Global",
            "",
            ",Type,Marker,Marker,Marker,Marker,Marker,Marker",
            ",Name,Rod:J0,Rod:J0,Rod:J0,Rod:Tip,Rod:Tip,Rod:Tip",
            ",ID," + ",".join([ids[0]] * 3 + [ids[1]] * 3),
            ",Parent,,,,,,",
            ",,Position,Position,Position,Position,Position,Position",
            "Frame,Time (Seconds),X,Y,Z,X,Y,Z",
        ]
        assert lines[:8] == expected
        assert info.n_frames == 7
        assert lines[8].startswith("0,0.000000,")
        assert lines[9].startswith("1,0.008333,")
        assert lines[10].startswith("2,0.016667,")
        assert len(lines) == 8 + 7 + 1 and lines[-1] == ""
        assert re.fullmatch(r"(-?\d+\.\d{6},){5}-?\d+\.\d{6}", lines[8].split(",", 2)[2])

    def test_header_1_23(self, tmp_path):
        s = _sim(0.05)
        export_motive_csv(
            s, tmp_path / "a.csv", stations=("J0",), arm_markers=False, format_version="1.23",
            units="m", take_name="cast 1", rigid_body_handle=True,
        )  # fmt: skip
        lines = (tmp_path / "a.csv").read_bytes().decode().split("\r\n")
        rb, mk = _hex("Rigid Body", "Handle"), _hex("Marker", "Rod:J0")
        expected = [
            "Format Version,1.23,Take Name,cast 1,Take Notes,,"
            "Capture Frame Rate,120.000000,Export Frame Rate,120.000000,"
            "Capture Start Time,2026-01-01 12.00.00.000 PM,Capture Start Frame,0,"
            "Total Frames in Take,7,Total Exported Frames,7,Rotation Type,Quaternion,"
            "Length Units,Meters,Coordinate Space,Global",
            "",
            ",Type," + ",".join(["Rigid Body"] * 8 + ["Marker"] * 3),
            ",Name," + ",".join(["Handle"] * 8 + ["Rod:J0"] * 3),
            ",ID," + ",".join([f'"{rb}"'] * 8 + [f'"{mk}"'] * 3),
            ",,Rotation,Rotation,Rotation,Rotation,Position,Position,Position,Mean Marker Error,"
            "Position,Position,Position",
            "Frame,Time (Seconds),X,Y,Z,W,X,Y,Z,,X,Y,Z",
        ]
        assert lines[:7] == expected  # no Parent row in 1.23
        # late 1.23 (Motive 2.3): Time rounded to milliseconds
        times = [ln.split(",")[1] for ln in lines[7:-1]]
        assert times == ["0.000000", "0.008000", "0.017000", "0.025000", "0.033000",
                         "0.042000", "0.050000"]  # fmt: skip

    def test_rigid_body_quaternion(self, sim, tmp_path):
        yaw = 30.0
        kw = {**EXACT, "yaw_deg": yaw, "origin_m": (0.2, 1.0, 0.3), "rigid_body_handle": True}
        export_motive_csv(sim, tmp_path / "a.csv", **kw)
        _, data, frames, _ = _read(tmp_path / "a.csv")
        hb = data["Handle"]
        q, p, err = hb[:, :4], hb[:, 4:7], hb[:, 7]
        assert (q[:, 3] >= 0).all()
        np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-5)
        j = _world(_cast_points(frames / 120.0), yaw, kw["origin_m"])
        np.testing.assert_allclose(p, j[0], atol=1e-6)  # position = J0
        d = (j[1] - j[0]) / np.linalg.norm(j[1] - j[0], axis=1, keepdims=True)
        rot = Rotation.from_quat(q)  # scipy: scalar-last (x, y, z, w), like Motive
        np.testing.assert_allclose(rot.apply([1.0, 0.0, 0.0]), d, atol=2e-6)
        normal = [math.sin(math.radians(yaw)), 0.0, math.cos(math.radians(yaw))]
        np.testing.assert_allclose(
            rot.apply([0.0, 0.0, 1.0]), np.tile(normal, (len(q), 1)), atol=2e-6
        )
        np.testing.assert_allclose(err, 0.0)

    def test_rigid_body_noise(self, sim, tmp_path):
        kw = {**EXACT, "rigid_body_handle": True, "units": "mm"}
        export_motive_csv(sim, tmp_path / "a.csv", **kw)
        export_motive_csv(sim, tmp_path / "b.csv", **{**kw, "noise_mm": 0.1})
        h0, h1 = _read(tmp_path / "a.csv")[1]["Handle"], _read(tmp_path / "b.csv")[1]["Handle"]
        assert abs((h1[:, 4:7] - h0[:, 4:7]).std() - 0.1) < 0.015
        ang = (Rotation.from_quat(h1[:, :4]) * Rotation.from_quat(h0[:, :4]).inv()).magnitude()
        rms = np.sqrt(np.mean(ang**2))  # 3 components of sd 0.1 mm / 328 mm
        assert rms == pytest.approx(math.sqrt(3) * 1e-4 / 0.328, rel=0.15)
        np.testing.assert_allclose(h1[:, 7], 0.1 * math.sqrt(8 / math.pi), atol=1e-6)

    def test_fraction_stations(self, sim, tmp_path):
        info = export_motive_csv(
            sim, tmp_path / "a.csv", stations=(0.0, 0.5, 1.0, 0.125), arm_markers=False, **EXACT
        )
        assert info.markers == ("Rod:S000", "Rod:S050", "Rod:S100", "Rod:S012p5")
        _, data, frames, _ = _read(tmp_path / "a.csv")
        th = _theta(frames / 120.0)
        for name, f in zip(info.markers, (0.0, 0.5, 1.0, 0.125), strict=True):
            s = f * L.sum()
            want = np.stack([WRIST[0] + s * np.cos(th), WRIST[1] + s * np.sin(th)], axis=1)
            np.testing.assert_allclose(data[name][:, :2], want, atol=1e-6, err_msg=name)

    def test_rate_dividing_sim_rate(self, sim, tmp_path):
        info = export_motive_csv(sim, tmp_path / "a.csv", rate_hz=100.0, **EXACT)
        assert info.n_frames == 201
        data = _read(tmp_path / "a.csv")[1]
        np.testing.assert_allclose(data["Rod:Tip"][:, 0], sim.x_J5.to_numpy()[::10], atol=1e-6)

    @pytest.mark.parametrize(
        ("kwargs", "match"),
        [
            ({"format_version": "1.24"}, "format_version must be 1.23 or 1.25, got '1.24'"),
            ({"units": "cm"}, "units must be m or mm, got 'cm'"),
            ({"rate_hz": 0.0}, r"rate_hz must be > 0, got 0\.0"),
            ({"noise_mm": -1.0}, r"noise_mm must be >= 0, got -1\.0"),
            ({"stations": ("J7",)}, r"J7 does not exist \(the rod has J0...J5\)"),
            ({"stations": (1.5,)}, r"fraction 1\.5 is outside"),
            ({"stations": ("J1", "J1")}, "given twice"),
            ({"gaps": [("Rod:Nose", 0, 1)]}, "gap marker 'Rod:Nose' is not exported"),
            ({"origin_m": (0, 1)}, "origin_m must be three"),
            ({"origin_m": ("a", 1, 2)}, "origin_m must be three"),
            ({"interpolation": "akima"}, "interpolation must be cubic or linear"),
            ({"take_name": "a,b"}, "may not contain commas"),
            ({"seed": -1}, "seed must be an integer >= 0, got -1"),
        ],
        ids=["version", "units", "rate", "noise", "station", "fraction", "dup", "gap", "origin",
             "origin-text", "interp", "name", "seed"],
    )  # fmt: skip
    def test_exceptions(self, sim, tmp_path, kwargs, match):
        with pytest.raises(ConfigError, match=match):
            export_motive_csv(sim, tmp_path / "a.csv", **kwargs)
        assert not (tmp_path / "a.csv").exists()

    def test_bad_sim(self, sim, tmp_path):
        with pytest.raises(SimulationError, match="'x_elbow'"):
            export_motive_csv(sim.drop(columns="x_elbow"), tmp_path / "a.csv")
        with pytest.raises(SimulationError, match="no joint columns"):
            export_motive_csv(sim[["t"]], tmp_path / "a.csv")
        with pytest.raises(SimulationError, match="strictly increasing"):
            export_motive_csv(sim.iloc[::-1], tmp_path / "a.csv")
        bad = sim.copy()
        bad.loc[5, "y_J3"] = np.nan
        with pytest.raises(SimulationError, match="'y_J3' has non-finite"):
            export_motive_csv(bad, tmp_path / "a.csv")
        # arm markers off: the elbow is not needed
        export_motive_csv(sim.drop(columns="x_elbow"), tmp_path / "a.csv", arm_markers=False)

    def test_round_trip_reader(self, sim, tmp_path):
        import flycast_analysis.io as motive

        gaps = [("Rod:Tip", 0.9, 0.95)]
        for version in ("1.23", "1.25"):
            path = tmp_path / f"{version}.csv"
            export_motive_csv(sim, path, format_version=version, gaps=gaps,
                              rigid_body_handle=True, yaw_deg=30.0)  # fmt: skip
            data, meta = motive.read_motive_csv(path)
            assert meta.format_version == version and meta.warnings == ()
            t = data.index.to_numpy()
            np.testing.assert_allclose(t, np.arange(241) / 120.0)
            truth = _world(_cast_points(t), 30.0, (0.0, 1.4, 0.0))
            for k, name in enumerate(DEFAULT_MARKERS[:6]):
                got = motive.marker_positions(data, name)  # [m]
                ok = ~np.isnan(got[:, 0])
                assert np.abs(got[ok] - truth[k][ok]).max() < 6e-4  # 6 sd of 0.1 mm
            tip = motive.marker_positions(data, "Rod:Tip")
            assert np.isnan(tip[:, 0]).sum() == 7
            q = data.loc[:, [("Rigid Body", "Handle", "Rotation", a) for a in "XYZW"]].to_numpy()
            d = truth[1] - truth[0]
            d /= np.linalg.norm(d, axis=1, keepdims=True)
            assert np.abs(Rotation.from_quat(q).apply([1, 0, 0]) - d).max() < 1e-2

    def test_real_simulation(self, tmp_path):
        import flycast_analysis.sim as simulate
        from flycast_analysis.config import load_config
        from flycast_analysis.sim import ArmParams, RodParams, cast_from_config

        cfg = load_config()
        res = simulate.simulate_cast(
            RodParams.from_config(cfg["rod"]), ArmParams.from_config(cfg["arm"]),
            cast_from_config(cfg, "table1"), duration_s=1.5,
        )  # fmt: skip
        frame = res.to_frame()
        kw = {**EXACT, "origin_m": None, "rigid_body_handle": True}
        info = export_motive_csv(frame, tmp_path / "a.csv", meta=res.metadata, **kw)
        assert info.markers == DEFAULT_MARKERS and info.origin_m == (0.0, 1.4, 0.0)
        _, data, frames, _ = _read(tmp_path / "a.csv")
        # exact 120 Hz samples at t = k/120 between steps: the cubic spline vs the
        # sim's own steps where they coincide (k multiple of 3 -> t = 25 ms multiples)
        k = frames[frames % 3 == 0]
        step = k * 25 // 3
        np.testing.assert_allclose(
            data["Rod:Tip"][frames % 3 == 0, 0], frame.x_J5.to_numpy()[step], atol=1e-6
        )
        np.testing.assert_allclose(
            data["Rod:Tip"][frames % 3 == 0, 1] - 1.4, frame.y_J5.to_numpy()[step], atol=1e-6
        )
        # Interpolation error, measured: export from the 2 ms sub-sampled run and compare
        # with the 1 ms steps at t = 25 ms * odd (between 2 ms knots). Cubic errs far below
        # the 0.1 mm noise; linear does not (the tip's |a| reaches ~4000 m/s^2 at the stop).
        err = {}
        for how in ("cubic", "linear"):
            export_motive_csv(frame.iloc[::2].reset_index(drop=True), tmp_path / "h.csv",
                              arm_markers=False, interpolation=how, **EXACT)  # fmt: skip
            tip = _read(tmp_path / "h.csv")[1]["Rod:Tip"][frames % 3 == 0]
            truth = np.stack([frame.x_J5.to_numpy()[step], frame.y_J5.to_numpy()[step]], axis=1)
            err[how] = np.abs(tip[:, :2] - truth).max()
        assert err["cubic"] < 5e-5 < 1e-4 < err["linear"]


def _hex(kind, name):
    return hashlib.sha256(f"{kind}/{name}".encode()).hexdigest().upper()[:32]


def _split(h):
    return h[:16], h[16:]


class TestParseGaps:
    def test_parse(self):
        assert parse_gaps("Rod:Tip@0.9-0.95, Rod:J3@1.2-1.3") == (
            ("Rod:Tip", 0.9, 0.95),
            ("Rod:J3", 1.2, 1.3),
        )
        assert parse_gaps(["Arm:Elbow@1-2e0"]) == (("Arm:Elbow", 1.0, 2.0),)

    def test_empty(self):
        assert parse_gaps("") == ()
        assert parse_gaps([]) == ()

    @pytest.mark.parametrize(
        ("text", "bad"),
        [("Rod:Tip@0.9:0.95", "Rod:Tip@0.9:0.95"), ("Rod:Tip", "Rod:Tip"),
         ("Rod:Tip@a-b", "Rod:Tip@a-b"), ("@1-2", "@1-2")],
        ids=["colon", "no-times", "words", "no-name"],
    )  # fmt: skip
    def test_exceptions(self, text, bad):
        with pytest.raises(ConfigError, match=re.escape(repr(bad))):
            parse_gaps(f"Rod:J1@0-1,{text}")

    def test_reversed(self):
        with pytest.raises(ConfigError, match=r"'Rod:Tip@1.0-0.5': end 0.5 s is before start"):
            parse_gaps("Rod:Tip@1.0-0.5")


class TestParseStations:
    def test_parse(self):
        assert parse_stations("J0,j1, tip,TIP,0.5") == ("J0", "J1", "tip", "tip", 0.5)
        assert parse_stations(["J2", 0.25]) == ("J2", 0.25)
        assert parse_stations(None) is None

    def test_exceptions(self):
        with pytest.raises(ConfigError, match="station 'handle'"):
            parse_stations("J0,handle")


def _write_parquet(df, path, meta):
    table = pa.Table.from_pandas(df, preserve_index=False)
    table = table.replace_schema_metadata({b"flycast": json.dumps(meta).encode()})
    pq.write_table(table, path)


class TestCli:
    @pytest.fixture
    def parquet(self, tmp_path):
        p = tmp_path / "sim.parquet"
        _write_parquet(_sim(1.5), p, {"kind": "flycast.sim", "arm": {"shoulder_height_m": 1.3}})
        return p

    def test_defaults(self, parquet, tmp_path, capsys):
        out = tmp_path / "trial.csv"
        assert main(["export-motive", str(parquet), "--out", str(out), "--json"]) == 0
        info = json.loads(capsys.readouterr().out)
        assert info["markers"] == list(DEFAULT_MARKERS)
        assert info["origin_m"] == [0.0, 1.3, 0.0]
        assert (info["yaw_deg"], info["noise_mm"], info["rate_hz"]) == (30.0, 0.1, 120.0)
        assert out.read_bytes().startswith(b"Format Version,1.25,")

    def test_flags(self, parquet, tmp_path, capsys):
        out = tmp_path / "trial.csv"
        argv = ["export-motive", str(parquet), "--out", str(out), "--format-version", "1.23",
                "--units", "m", "--seed", "3", "--noise-mm", "0", "--rate-hz", "100",
                "--yaw-deg", "0", "--gaps", "Rod:Tip@0.9-0.95,Rod:J3@1.2-1.3",
                "--stations", "J0,J3,0.5,tip", "--no-arm-markers",
                "--rigid-body-handle"]  # fmt: skip
        assert main(argv) == 0
        assert "151 frames at 100 Hz, 4 markers, format 1.23, m" in capsys.readouterr().out
        lines, data, frames, _ = _read(out)
        assert list(data) == ["Handle", "Rod:J0", "Rod:J3", "Rod:S050", "Rod:Tip"]
        assert lines[0].startswith("Format Version,1.23,") and "Length Units,Meters" in lines[0]
        np.testing.assert_allclose(data["Rod:J0"][:, 0], WRIST[0], atol=1e-6)  # yaw 0, no noise
        t = frames / 100.0
        np.testing.assert_array_equal(np.isnan(data["Rod:Tip"][:, 0]), (t >= 0.9) & (t <= 0.95))
        np.testing.assert_array_equal(np.isnan(data["Rod:J3"][:, 0]), (t >= 1.2) & (t <= 1.3))

    def test_config_section(self, parquet, tmp_path):
        cfg = tmp_path / "c.yaml"
        cfg.write_text('export:\n  units: m\n  stations: [J0, tip]\n  gaps: ["Rod:Tip@0-0.1"]\n')
        out = tmp_path / "trial.csv"
        assert main(["export-motive", str(parquet), "--out", str(out), "--config", str(cfg)]) == 0
        data = _read(out)[1]
        assert list(data) == ["Rod:J0", "Rod:Tip", "Arm:Shoulder", "Arm:Elbow"]
        assert np.isnan(data["Rod:Tip"][:13]).all()

    @pytest.mark.parametrize(
        ("extra", "match"),
        [(["--gaps", "Rod:Tip@0.9"], "--gaps: gap 'Rod:Tip@0.9'"),
         (["--stations", "J0,butt"], "--stations: station 'butt'"),
         (["--gaps", "Rod:Nose@0-1"], "gap marker 'Rod:Nose'")],
        ids=["gap-syntax", "station", "gap-name"],
    )  # fmt: skip
    def test_errors(self, parquet, tmp_path, capsys, extra, match):
        out = tmp_path / "trial.csv"
        assert main(["export-motive", str(parquet), "--out", str(out), *extra]) == 1
        err = capsys.readouterr().err
        assert match in err and err.count("\n") == 1
        assert not out.exists()

    def test_bad_config_gaps(self, parquet, tmp_path, capsys):
        cfg = tmp_path / "c.yaml"
        cfg.write_text('export:\n  gaps: ["Rod:Tip 0-1"]\n')
        out = tmp_path / "trial.csv"
        assert main(["export-motive", str(parquet), "--out", str(out), "--config", str(cfg)]) == 1
        assert "export.gaps: gap 'Rod:Tip 0-1'" in capsys.readouterr().err
