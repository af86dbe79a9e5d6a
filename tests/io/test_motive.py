"""Tests of flycast_analysis.io (the Motive CSV reader) and ``flycast inspect``.

Fixtures in tests/data/motive/ are written by make_fixtures.py there: every value
is ``100 * (asset + 1) + 10 * slot + 0.5 * frame`` in file units (quaternions
(0, 0.6, 0, 0.8), Marker Quality 1, errors 1e-4 * (asset + 1)), so the expected
numbers below follow from that formula. Real exports are read from
../shared/motive_samples (skipped when absent).
"""

from __future__ import annotations

import json
import math
from datetime import datetime
from pathlib import Path

import numpy as np
import pandas as pd
import paths
import pytest

from flycast_analysis.cli import main as cli_main
from flycast_analysis.errors import MotiveFormatError, TrackError
from flycast_analysis.io import _motive_block as motive_block
from flycast_analysis.io import (
    list_markers,
    marker_positions,
    parse_capture_start,
    parse_header,
    read_motive_csv,
    read_motive_take,
)

DATA = paths.DATA / "motive"
SAMPLES = paths.SHARED / "motive_samples"


@pytest.fixture(scope="module")
def samples() -> Path:
    if not SAMPLES.is_dir():
        pytest.skip(f"real Motive samples not found at {SAMPLES} (../shared absent)")
    return SAMPLES


def fixture(name: str) -> Path:
    return DATA / name


def write(tmp_path: Path, text: str | bytes, name: str = "take.csv") -> Path:
    path = tmp_path / name
    path.write_bytes(text.encode("utf-8") if isinstance(text, str) else text)
    return path


def lines_of(name: str) -> list[str]:
    return fixture(name).read_bytes().decode("utf-8-sig").splitlines()


def counts(meta) -> dict[str, int]:
    out: dict[str, int] = {}
    for a in meta.assets:
        out[a.type] = out.get(a.type, 0) + 1
    return out


class TestReadMotiveCsvSamples:
    """Every real export in ../shared/motive_samples loads with the README's numbers."""

    @pytest.mark.parametrize(
        ("name", "frames", "rate", "units", "assets", "n_cols"),
        [
            (
                "hmv-s16_v1.21_120Hz_m_quat_rb_rbmarkers_markers.csv",
                250,
                120.0,
                "Meters",
                {"Rigid Body": 1, "Rigid Body Marker": 3, "Marker": 9},
                47,
            ),
            (
                "apple_gripper_v1.21_50Hz_m_euler_unlabeled_markers.csv",
                734,
                50.0,
                "Meters",
                {"Marker": 6},
                18,
            ),
            (
                "apple_gripper_v1.21_50Hz_m_quat_rb_rbmarkers_markers.csv",
                1654,
                50.0,
                "Meters",
                {"Rigid Body": 1, "Rigid Body Marker": 5, "Marker": 31},
                121,
            ),
            (
                "pathviewr_v1.23_100Hz_m_quat_rigidbodies.csv",
                934,
                100.0,
                "Meters",
                {"Rigid Body": 3},
                24,
            ),
            (
                "pathviewr_v1.23_100Hz_m_euler_unlabeled.csv",
                826,
                100.0,
                "Meters",
                {"Marker": 5},
                15,
            ),
            (
                "pathviewr_v1.23_30Hz_mm_markers_only.csv",
                2032,
                30.0,
                "Millimeters",
                {"Marker": 11},
                33,
            ),
            (
                "nmotive_v1.23_360Hz_mm_unlabeled_markers.csv",
                1353,
                360.0,
                "Millimeters",
                {"Marker": 18},
                54,
            ),
            ("nmotive_v1.23_360Hz_mm_empty_no_assets.csv", 1353, 360.0, "Millimeters", {}, 0),
        ],
        ids=[
            "hmv-1.21",
            "apple-euler",
            "apple-quat",
            "pathviewr-rb",
            "pathviewr-euler",
            "pathviewr-mm",
            "nmotive",
            "nmotive-empty",
        ],
    )
    def test_loads(self, samples, name, frames, rate, units, assets, n_cols):
        data, meta = read_motive_csv(samples / name)
        assert meta.n_frames == frames == len(data)
        assert meta.export_rate_hz == rate
        assert meta.length_units == units
        assert counts(meta) == assets
        assert data.shape[1] == n_cols
        assert data.columns.names == ["type", "name", "field", "axis"]
        assert (data.dtypes == np.float64).all()
        assert data.index.name == "t"
        np.testing.assert_allclose(np.diff(data.index[:3]), 1 / rate, rtol=1e-12)

    def test_hmv_values(self, samples):
        data, meta = read_motive_csv(
            samples / "hmv-s16_v1.21_120Hz_m_quat_rb_rbmarkers_markers.csv"
        )
        rb = ("Rigid Body", "Rigid Body 1")
        assert data[(*rb, "Rotation", "X")].iloc[0] == pytest.approx(0.000035)
        assert data[(*rb, "Rotation", "W")].iloc[0] == pytest.approx(-1.0)
        assert data[(*rb, "Error Per Marker", "")].iloc[0] == pytest.approx(0.000004)
        assert data[("Rigid Body Marker", "Rigid Body 1_1", "Marker Quality", "")].iloc[0] == (
            pytest.approx(0.998795)
        )
        assert meta.assets[0].fields == ("Rotation", "Position", "Error Per Marker")
        assert meta.capture_start == datetime(2016, 1, 5, 15, 49, 50, 755000)
        assert meta.take_name == "Take 2016-01-05 03.49.50 PM"
        assert "Take Notes" not in meta.extra

    def test_pathviewr_gaps_and_blank_body(self, samples):
        data, meta = read_motive_csv(samples / "pathviewr_v1.23_100Hz_m_quat_rigidbodies.csv")
        assert meta.frame_gaps == ((72838, 76400), (76552, 87499), (87551, 97401), (97449, 105051))
        assert meta.frames[0] == 72210 and meta.frames[-1] == 105100
        assert data.index[0] == pytest.approx(722.1)
        assert meta.total_exported_frames == 190951
        assert any("4 jump(s)" in w for w in meta.warnings)
        assert any("Total Exported Frames is 190951" in w for w in meta.warnings)
        row = data.iloc[72229 - 72210]  # the excerpt starts at frame 72210, contiguous here
        assert row.xs("device05", level="name").isna().all()
        assert row.xs("device02", level="name").notna().all()

    def test_nmotive_mm_to_m_and_ms_time(self, samples):
        data, meta = read_motive_csv(samples / "nmotive_v1.23_360Hz_mm_unlabeled_markers.csv")
        x = data[("Marker", "Unlabeled 1036", "Position", "X")].iloc[0]
        assert x == pytest.approx(2.659741943, rel=1e-12)
        assert meta.length_scale_to_m == 0.001
        assert 0.0003 < meta.time_column_max_error_s <= 0.0005 + 1e-9  # ms-rounded Time
        assert meta.capture_start == datetime(2023, 11, 28, 22, 27, 58, 765000)  # "DU." = PM
        assert meta.capture_start_frame == 78593
        assert meta.warnings == ()

    def test_pathviewr_markers_mm(self, samples):
        data, _ = read_motive_csv(samples / "pathviewr_v1.23_30Hz_mm_markers_only.csv")
        xyz = marker_positions(data, "Ard_her_20-317L_4jt7wing:cmc")
        np.testing.assert_allclose(xyz[0], [0.107554214, 0.208315002, -0.003679659], rtol=1e-12)

    def test_empty_sample(self, samples):
        data, meta = read_motive_csv(samples / "nmotive_v1.23_360Hz_mm_empty_no_assets.csv")
        assert data.shape == (1353, 0)
        assert meta.assets == ()
        assert data.index[-1] == pytest.approx(1352 / 360)


class TestReadMotiveCsvVersions:
    """Own fixtures, one per format version, with known values."""

    def test_v1_21_unlabelled_rows(self):
        data, meta = read_motive_csv(fixture("v1_21_quat_rb.csv"))
        assert meta.format_version == "1.21"
        assert counts(meta) == {"Rigid Body": 1, "Rigid Body Marker": 1, "Marker": 2}
        rb = ("Rigid Body", "Rigid Body 1")
        assert data[(*rb, "Position", "X")].iloc[2] == pytest.approx(141.0)
        assert data[(*rb, "Rotation", "W")].iloc[2] == pytest.approx(0.8)
        assert data[(*rb, "Error Per Marker", "")].iloc[0] == pytest.approx(1e-4)
        assert meta.assets[0].id == "CF5107FCB3ED11E565670A50E6808782"
        assert np.isnan(marker_positions(data, "Unlabeled:108")[3]).all()
        assert np.isfinite(marker_positions(data, "Unlabeled:108")[[2, 4]]).all()
        assert meta.warnings == ()

    def test_v1_22_cm_with_frame_gap(self):
        data, meta = read_motive_csv(fixture("v1_22_markers_cm.csv"))
        assert meta.length_scale_to_m == 0.01
        np.testing.assert_allclose(data.index, [0.0, 0.01, 0.02, 0.05, 0.06])
        np.testing.assert_array_equal(meta.frames, [0, 1, 2, 5, 6])
        assert meta.frame_gaps == ((2, 5),)
        tip = marker_positions(data, "Rod:Tip")
        np.testing.assert_allclose(tip[3], [1.025, 1.125, 1.225], rtol=1e-12)
        assert meta.capture_start == datetime(2018, 10, 5, 12, 5, 3, 445000)  # 12 P.M. = noon
        assert any("jump" in w for w in meta.warnings)
        assert any("Total Exported Frames is 7 but the file has 5 rows" in w for w in meta.warnings)

    def test_v1_23_mm_same_name_two_types(self):
        data, meta = read_motive_csv(fixture("v1_23_mm.csv"))
        handle = ("Rigid Body", "Handle")
        assert data[(*handle, "Position", "X")].iloc[0] == pytest.approx(0.14)
        assert data[(*handle, "Mean Marker Error", "")].iloc[0] == pytest.approx(1e-7)
        rbm = ("Rigid Body Marker", "Handle:Marker1", "Marker Quality", "")
        assert data[rbm].iloc[0] == 1.0  # unitless, not scaled
        np.testing.assert_allclose(marker_positions(data, "Handle:Marker1")[0], [0.3, 0.31, 0.32])
        solved = marker_positions(data, "Handle:Marker1", type="Rigid Body Marker")
        np.testing.assert_allclose(solved[0], [0.2, 0.21, 0.22])
        assert meta.capture_start == datetime(2023, 3, 29, 18, 23, 40, 520000)  # 下午 = PM
        assert meta.capture_start_frame == 87471

    def test_v1_24_timecode_column(self):
        data, meta = read_motive_csv(fixture("v1_24_timecode_cm.csv"))
        assert data.shape == (6, 6)
        assert "TimeCode" not in data.columns.get_level_values("axis")
        z = data[("Marker", "Oak-D-Kamera:Marker 002", "Position", "Z")].iloc[4]
        assert z == pytest.approx(2.22)
        assert meta.capture_start == datetime(2026, 8, 4, 2, 58, 35, 546000)
        assert meta.capture_start_time == "2026-08-04 02.58.35.546 "
        assert any("no AM/PM designator" in w for w in meta.warnings)

    def test_v1_25_parent_row(self):
        data, meta = read_motive_csv(fixture("v1_25_parent_mm.csv"))
        by_name = {a.name: a for a in meta.assets}
        assert by_name["763:Hip"].parent == "Root"
        assert by_name["763:Ab"].parent == "763:Hip"
        assert by_name["763:HipFront"].type == "Bone Marker"
        assert by_name["763:HipFront"].parent == "763:Hip"
        assert by_name["Rod:Tip"].parent == ""
        assert by_name["Unlabeled 3001"].id == "2BA9:D6DF4E53E16911F0"
        assert by_name["Handle"].fields == ("Rotation", "Position", "Mean Marker Error")
        tip = marker_positions(data, "Rod:Tip")
        assert np.isnan(tip[2]).all()
        np.testing.assert_allclose(tip[5], [0.5025, 0.5125, 0.5225], rtol=1e-12)
        assert np.isnan(marker_positions(data, "Unlabeled 3001")[4]).all()  # trailing empties
        assert data[("Bone", "763:Ab", "Rotation", "W")].iloc[0] == pytest.approx(0.8)
        assert meta.format_version == "1.25" and meta.warnings == ()


class TestReadMotiveCsvQuirks:
    def test_bom_and_lf(self):
        data, meta = read_motive_csv(fixture("quirk_bom_lf.csv"))
        assert meta.format_version == "1.23"
        assert data[("Marker", "Rod:Tip", "Position", "X")].iloc[0] == 100.0

    def test_spreadsheet_resave(self):
        data, meta = read_motive_csv(fixture("quirk_spreadsheet.csv"))
        assert meta.export_rate_hz == 120.0
        assert data.shape == (6, 3)
        assert meta.assets[0].id == "85EF:90AF"
        np.testing.assert_allclose(marker_positions(data, "Rod:Tip")[3], [0.1015, 0.1115, 0.1215])
        assert meta.time_column_max_error_s < 1e-6

    def test_ms_rounded_time(self):
        data, meta = read_motive_csv(fixture("quirk_ms_time.csv"))
        f = np.arange(12)
        expected = np.max(np.abs(np.round(f / 120, 3) - f / 120))
        assert meta.time_column_max_error_s == pytest.approx(expected, abs=1e-12)
        assert meta.warnings == ()
        np.testing.assert_allclose(data.index, f / 120)  # from Frame, not from Time
        _, strict = read_motive_csv(fixture("quirk_ms_time.csv"), time_tolerance_s=1e-4)
        assert any("Time column differs" in w for w in strict.warnings)

    def test_euler_degrees_to_radians_and_zero_pose(self):
        data, meta = read_motive_csv(fixture("quirk_euler_deg.csv"))
        wrist = ("Rigid Body", "Wrist")
        assert meta.rotation_type == "XYZ"
        assert data[(*wrist, "Rotation", "X")].iloc[2] == pytest.approx(math.radians(101.0))
        assert data[(*wrist, "Position", "Z")].iloc[2] == pytest.approx(0.151)
        assert data.iloc[:2].isna().all().all()  # all-zero pose = not tracked
        assert data.iloc[2:].notna().all().all()
        assert any("2 frame(s)" in w for w in meta.warnings)

    def test_zero_assets(self):
        data, _meta = read_motive_csv(fixture("zero_assets.csv"))
        assert data.shape == (4, 0)
        assert data.columns.nlevels == 4
        np.testing.assert_allclose(data.index, np.arange(4) / 120)
        assert list_markers(data) == []

    def test_lone_cr_line_ends(self, tmp_path):
        text = fixture("quirk_bom_lf.csv").read_bytes().replace(b"\n", b"\r")
        data, _ = read_motive_csv(write(tmp_path, text))
        assert data.shape == (6, 6)

    def test_cp1252_name(self, tmp_path):
        raw = fixture("quirk_bom_lf.csv").read_bytes()[3:].replace(b"Rod:Tip", b"Rod:Tip\xe9")
        data, _ = read_motive_csv(write(tmp_path, raw))
        assert "Rod:Tip\u00e9" in list_markers(data)

    def test_quoted_numbers_take_the_careful_path(self, tmp_path):
        lines = lines_of("quirk_bom_lf.csv")
        lines[7] = ",".join(f'"{c}"' for c in lines[7].split(","))
        data, _ = read_motive_csv(write(tmp_path, "\n".join(lines) + "\n"))
        ref, _ = read_motive_csv(fixture("quirk_bom_lf.csv"))
        pd.testing.assert_frame_equal(data, ref)

    def test_blank_and_empty_rows_skipped(self, tmp_path):
        lines = lines_of("quirk_bom_lf.csv")
        lines.insert(9, "")
        lines.insert(11, ",,,,,,,")
        _data, meta = read_motive_csv(write(tmp_path, "\n".join(lines) + "\n"))
        assert meta.n_frames == 6

    def test_newer_version_warns(self, tmp_path):
        text = fixture("quirk_bom_lf.csv").read_bytes().replace(b"Version,1.23", b"Version,1.30")
        _, meta = read_motive_csv(write(tmp_path, text))
        assert any("newer than 1.25" in w for w in meta.warnings)

    def test_same_result_on_every_parser_path(self):
        for path in sorted(DATA.glob("*.csv")):
            if path.name in ("header_off.csv", "truncated.csv"):
                continue
            read_motive_csv(path)
            buf = path.read_bytes()
            buf = buf[3:] if buf.startswith(b"\xef\xbb\xbf") else buf
            header, offset = parse_header(buf, str(path))
            used = [0, 1] + [c.index for c in header.columns[2:] if c.type]
            fast = motive_block.parse_block(
                buf, offset, header.axis_line + 1, header.n_cols, used, "utf-8", "x", str
            )
            slow = motive_block._parse_careful(
                buf[offset:], header.axis_line + 1, header.n_cols, used, "utf-8", "x", str
            )
            np.testing.assert_array_equal(fast[0], slow[0], err_msg=path.name)
            np.testing.assert_array_equal(fast[1], slow[1], err_msg=path.name)

    def test_numpy_and_pandas_fast_paths_agree(self):
        """Both fast readers of a plain block give the same values, to the bit (empty cells too)."""
        seen = 0
        for path in sorted(DATA.glob("*.csv")):
            buf = path.read_bytes()
            buf = buf[3:] if buf.startswith(b"\xef\xbb\xbf") else buf
            try:
                header, offset = parse_header(buf, str(path))
            except MotiveFormatError:
                continue
            block = buf[offset:]
            variants = [block, block.replace(b"\n", b"\r\n")]
            variants.append(block.replace(b",0.", b",").replace(b"\n0,", b"\n,"))  # empty cells
            for blk in variants:
                fast = motive_block._numpy_floats(blk, header.n_cols)
                ref = motive_block._read_floats(
                    blk, 0, header.n_cols, list(range(header.n_cols)), exact=True
                )
                if fast is None or ref is None:
                    continue
                seen += 1
                assert fast.tobytes() == ref.tobytes(), path.name
        assert seen >= 3

    def test_take_of_arrays_equals_the_dataframe(self):
        for path in sorted(DATA.glob("*.csv")):
            try:
                data, meta = read_motive_csv(path)
            except MotiveFormatError:
                continue
            take, meta2 = read_motive_take(path)
            pd.testing.assert_frame_equal(take.to_frame(), data, check_exact=True)
            assert meta2.warnings == meta.warnings and meta2.n_frames == meta.n_frames
            assert list_markers(take) == list_markers(data)
            for name in list_markers(data, "Marker"):
                np.testing.assert_array_equal(
                    marker_positions(take, name), marker_positions(data, name)
                )


class TestReadMotiveCsvErrors:
    def test_header_off(self):
        with pytest.raises(MotiveFormatError, match=r"header_off\.csv: line 1: not a Motive CSV"):
            read_motive_csv(fixture("header_off.csv"))

    def test_truncated(self):
        with pytest.raises(MotiveFormatError, match=r"truncated\.csv: line 13: truncated row"):
            read_motive_csv(fixture("truncated.csv"))

    def test_no_name_row(self, tmp_path):
        lines = lines_of("quirk_bom_lf.csv")
        del lines[3]
        with pytest.raises(MotiveFormatError, match=r"no 'Name' descriptor row"):
            read_motive_csv(write(tmp_path, "\n".join(lines) + "\n"))

    def test_no_type_row(self, tmp_path):
        lines = lines_of("quirk_bom_lf.csv")
        del lines[2]
        with pytest.raises(MotiveFormatError, match=r"no 'Type' descriptor row"):
            read_motive_csv(write(tmp_path, "\n".join(lines) + "\n"))

    def test_duplicate_descriptor_row(self, tmp_path):
        lines = lines_of("quirk_bom_lf.csv")
        lines.insert(4, lines[3])
        with pytest.raises(MotiveFormatError, match=r"line 5: second 'Name' descriptor row"):
            read_motive_csv(write(tmp_path, "\n".join(lines) + "\n"))

    def test_non_numeric_cell_names_line_and_column(self, tmp_path):
        lines = lines_of("quirk_bom_lf.csv")
        cells = lines[9].split(",")
        cells[3] = "abc"
        lines[9] = ",".join(cells)
        path = write(tmp_path, "\n".join(lines) + "\n")
        with pytest.raises(MotiveFormatError) as info:
            read_motive_csv(path)
        msg = str(info.value)
        assert msg.startswith(f"{path}: line 10: column D (4; Marker 'Rod:Tip' Position Y)")
        assert "'abc'" in msg

    @pytest.mark.parametrize(
        ("cell", "match"),
        [("nan", "non-numeric"), ("inf", "non-numeric"), ("1e999", "overflows"), ("0x1", "non")],
        ids=["nan", "inf", "overflow", "hex"],
    )
    def test_bad_numbers(self, tmp_path, cell, match):
        lines = lines_of("quirk_bom_lf.csv")
        cells = lines[8].split(",")
        cells[5] = cell
        lines[8] = ",".join(cells)
        with pytest.raises(MotiveFormatError, match=rf"line 9: column F .*{match}"):
            read_motive_csv(write(tmp_path, "\n".join(lines) + "\n"))

    def test_enormous_cell_fails_fast(self, tmp_path):
        # A regex with overlapping quantifiers would take ~1e10 steps here (a hang).
        lines = lines_of("quirk_bom_lf.csv")
        cells = lines[8].split(",")
        cells[4] = "9" * 100_000 + "x"
        lines[8] = ",".join(cells)
        with pytest.raises(MotiveFormatError, match=r"line 9: column E .*non-numeric"):
            read_motive_csv(write(tmp_path, "\n".join(lines) + "\n"))

    def test_cell_beyond_header(self, tmp_path):
        lines = lines_of("quirk_bom_lf.csv")
        lines[8] += ",,5"
        with pytest.raises(MotiveFormatError, match=r"line 9: column J .*beyond the last header"):
            read_motive_csv(write(tmp_path, "\n".join(lines) + "\n"))

    def test_frames_must_increase(self, tmp_path):
        lines = lines_of("quirk_bom_lf.csv")
        lines[9] = "0" + lines[9][1:]
        with pytest.raises(
            MotiveFormatError, match=r"line 10: column A \(Frame\): frame 0 after 1"
        ):
            read_motive_csv(write(tmp_path, "\n".join(lines) + "\n"))

    def test_binary_junk(self, tmp_path):
        junk = bytes(range(256)) * 4
        with pytest.raises(MotiveFormatError, match="line 1"):
            read_motive_csv(write(tmp_path, junk))
        with pytest.raises(MotiveFormatError, match="not text"):
            read_motive_csv(write(tmp_path, b"Format Version,\x81\x8d\x8f\n"))

    def test_empty_file(self, tmp_path):
        with pytest.raises(MotiveFormatError, match="empty file"):
            read_motive_csv(write(tmp_path, b""))

    @pytest.mark.parametrize(
        ("old", "new", "match"),
        [
            (b"Millimeters", b"Inches", "Length Units 'Inches' not understood"),
            (b",Length Units,Millimeters", b"", "no 'Length Units'"),
            (b"Export Frame Rate,120.000000", b"Export Frame Rate,0", "Export Frame Rate '0'"),
            (b"Export Frame Rate,120.000000", b"Export Frame Rate,nan", "not a positive"),
            (b"Export Frame Rate,120.000000", b"Export Frame Rate,1e-310", "non-finite"),
            (b"Version,1.23", b"Version,1.2", "older than 1.21"),
            (b"Version,1.23", b"Version,abc", "not a number"),
            (b"Rotation Type,Quaternion", b"Rotation Type,XYZ", "do not fit Rotation Type"),
        ],
        ids=[
            "units",
            "no-units",
            "rate-0",
            "rate-nan",
            "rate-tiny",
            "old",
            "version-text",
            "rotation",
        ],
    )
    def test_bad_metadata(self, tmp_path, old, new, match):
        text = fixture("v1_23_mm.csv").read_bytes()
        assert old in text
        with pytest.raises(MotiveFormatError, match=match):
            read_motive_csv(write(tmp_path, text.replace(old, new)))

    def test_missing_file_is_oserror(self, tmp_path):
        with pytest.raises(FileNotFoundError):
            read_motive_csv(tmp_path / "absent.csv")


class TestMarkerPositions:
    def test_shape_and_units(self):
        data, _ = read_motive_csv(fixture("v1_23_mm.csv"))
        xyz = marker_positions(data, "Rod:Tip")
        assert xyz.shape == (6, 3)
        np.testing.assert_allclose(xyz[:, 0], 0.4 + 0.0005 * np.arange(6))

    def test_missing_lists_available(self):
        data, _ = read_motive_csv(fixture("v1_23_mm.csv"))
        with pytest.raises(TrackError, match=r"no Marker named 'Rod:Butt'.*'Rod:Tip'"):
            marker_positions(data, "Rod:Butt")

    def test_empty(self):
        data, _ = read_motive_csv(fixture("zero_assets.csv"))
        with pytest.raises(TrackError, match="available: none"):
            marker_positions(data, "Rod:Tip")


class TestListMarkers:
    def test_types(self):
        data, _ = read_motive_csv(fixture("v1_23_mm.csv"))
        assert list_markers(data, "Marker") == ["Handle:Marker1", "Rod:Tip", "Unlabeled 2001"]
        assert list_markers(data, "Rigid Body Marker") == ["Handle:Marker1"]
        assert list_markers(data) == ["Handle:Marker1", "Rod:Tip", "Unlabeled 2001"]
        assert list_markers(data, "Rigid Body") == ["Handle"]

    def test_empty(self):
        assert list_markers(pd.DataFrame()) == []


class TestParseCaptureStart:
    @pytest.mark.parametrize(
        ("text", "expected"),
        [
            ("2016-01-05 03.49.50.755 PM", datetime(2016, 1, 5, 15, 49, 50, 755000)),
            ("2024-08-16 12.34.34.939 AM", datetime(2024, 8, 16, 0, 34, 34, 939000)),
            ("2018-10-05 12.05.03.445 P.M.", datetime(2018, 10, 5, 12, 5, 3, 445000)),
            ("2023-03-29 06.23.40.520 下午", datetime(2023, 3, 29, 18, 23, 40, 520000)),
            ("2023-03-29 06.23.40.520 上午", datetime(2023, 3, 29, 6, 23, 40, 520000)),
            ("2023-11-28 10.27.58.765 DU.", datetime(2023, 11, 28, 22, 27, 58, 765000)),
            ("2023-11-28 10.27.58.765 DE.", datetime(2023, 11, 28, 10, 27, 58, 765000)),
            ("2026-08-04 14.58.35.546 ", datetime(2026, 8, 4, 14, 58, 35, 546000)),
        ],
        ids=["pm", "12am", "p.m.", "xiawu", "shangwu", "du", "de", "24h"],
    )
    def test_known(self, text, expected):
        value, note = parse_capture_start(text)
        assert value == expected
        assert note == ""

    @pytest.mark.parametrize(
        "text", ["garbage", "2026-13-40 01.02.03.000 PM", "2026-01-01 01.02.03 XX"]
    )
    def test_unparsed(self, text):
        value, note = parse_capture_start(text)
        assert value is None and note

    def test_empty(self):
        assert parse_capture_start("") == (None, "")


class TestInspect:
    def test_text(self, capsys):
        assert cli_main(["inspect", str(fixture("v1_22_markers_cm.csv"))]) == 0
        out = capsys.readouterr().out
        assert "format version:  1.22" in out
        assert "Rod:Tip" in out and "2->5" in out
        assert "Centimeters" in out

    def test_json(self, capsys):
        assert cli_main(["inspect", str(fixture("v1_25_parent_mm.csv")), "--json"]) == 0
        out = json.loads(capsys.readouterr().out)
        assert out["n_frames"] == 6 and out["export_rate_hz"] == 120.0
        tip = next(a for a in out["assets"] if a["name"] == "Rod:Tip")
        assert tip["frames_present"] == 5
        assert tip["longest_gap_frames"] == 1
        assert tip["missing_pct"] == pytest.approx(100 / 6, abs=0.01)

    def test_error_one_line(self, capsys):
        assert cli_main(["inspect", str(fixture("truncated.csv"))]) == 1
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "truncated.csv: line 13" in err
