"""Tests of the C3D reader, writer and the take dispatcher (flycast_analysis.io).

Known answers: the fixtures of ``tests/data/c3d/make_fixtures.py`` (every
coordinate by a formula), the c3d package's own frame-by-frame reader (an
independent decoding of the same files), the format variants of the shared
samples (the same data stored as Intel/DEC/MIPS, integer/float), and a
simulated cast written both as a Motive CSV and as a C3D file.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import paths
import pytest

from flycast_analysis.analysis import AnalysisSettings, analyze_file
from flycast_analysis.cli import main
from flycast_analysis.errors import (
    C3DFormatError,
    ConfigError,
    DataQualityWarning,
    MotiveFormatError,
    TakeFormatError,
)
from flycast_analysis.io import (
    LABEL_SYNTAXES,
    TAKE_SUFFIXES,
    C3DMeta,
    MotiveTake,
    export_c3d,
    export_motive_csv,
    marker_positions,
    read_c3d_take,
    read_motive_take,
    read_take,
)

SHARED = paths.SHARED
SAMPLES = SHARED / "c3d_samples"
DATA = paths.DATA / "c3d"
MOTIVE_FIXTURES = paths.DATA / "motive"
sys.path.insert(0, str(DATA))
from make_fixtures import GAPS, LABELS, N_FRAMES, coordinates  # noqa: E402

#: What each shared sample gives: (points, frames, rate [Hz]) or the refusal's words.
SAMPLE_OUTCOMES: dict[str, tuple[int, int, float] | str] = {
    "Eb015pi.c3d": (26, 450, 50.0),
    "Eb015pr.c3d": (26, 450, 50.0),
    "Eb015si.c3d": (26, 450, 50.0),
    "Eb015vi.c3d": (26, 450, 50.0),
    "pc_int.c3d": (36, 89, 50.0),
    "dec_real.c3d": (36, 89, 50.0),
    "sgi_real.c3d": (36, 89, 50.0),
    "Walk1.c3d": (49, 151, 60.0),
    "codamotion_gaitwands_19970212.c3d": (24, 512, 200.0),
    "golfswing.c3d": (29, 514, 107.52688),
    "golfswing1.c3d": (29, 513, 107.52688),
    "basketball.c3d": "every point of every frame is marked invalid",
}


def shared(name: str) -> Path:
    path = SAMPLES / name
    if not path.is_file():
        pytest.skip(f"shared C3D sample {path} absent")
    return path


def quiet_read(path: Path | str, **kw):
    """read_c3d_take, asserting it issues no Python warning (notes go to meta.warnings)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return read_c3d_take(path, **kw)


# --------------------------------------------------------------- shared samples


class TestSharedSamples:
    @pytest.mark.parametrize("name", sorted(SAMPLE_OUTCOMES))
    def test_read_or_refused(self, name):
        """Every shared file is read with the counts of the README, or refused with its reason."""
        path = shared(name)
        outcome = SAMPLE_OUTCOMES[name]
        if isinstance(outcome, str):
            with pytest.raises(C3DFormatError, match=outcome) as err:
                quiet_read(path)
            assert str(err.value).startswith(str(path)) and "\n" not in str(err.value)
            return
        take, meta = quiet_read(path)
        n_points, n_frames, rate = outcome
        assert isinstance(take, MotiveTake) and isinstance(meta, C3DMeta)
        assert take.shape == (n_frames, 3 * n_points)
        assert meta.n_frames == n_frames and len(meta.names) == n_points
        np.testing.assert_allclose(meta.export_rate_hz, rate, rtol=1e-6)
        np.testing.assert_allclose(take.t, np.arange(n_frames) / meta.export_rate_hz, rtol=0)
        assert meta.length_units.strip() == "mm" and meta.length_scale_to_m == 1e-3
        assert {k[0] for k in take.keys} == {"Marker"} and {k[2] for k in take.keys} == {"Position"}
        finite = take.values[np.isfinite(take.values)]
        assert 0.005 < np.abs(finite).max() < 10.0  # metres: a lab, not millimetres

    @pytest.mark.parametrize(
        "family",
        [("Eb015pi", "Eb015pr", "Eb015si", "Eb015vi"), ("pc_int", "dec_real", "sgi_real")],
        ids=["Eb015", "pc_int-dec_real-sgi_real"],
    )
    def test_variants_give_the_same_positions(self, family):
        """Intel/DEC/MIPS, integer/float copies of one recording agree to one integer step.

        (The README lists six Eb015 files; the four here are those the shared folder holds.)
        """
        ref_take, ref_meta = quiet_read(shared(family[0] + ".c3d"))
        step_m = abs(ref_meta.point_scale) * ref_meta.length_scale_to_m
        seen = {ref_meta.processor + "/" + ref_meta.storage}
        for name in family[1:]:
            take, meta = quiet_read(shared(name + ".c3d"))
            seen.add(meta.processor + "/" + meta.storage)
            assert take.keys == ref_take.keys
            np.testing.assert_array_equal(meta.frames, ref_meta.frames)
            np.testing.assert_array_equal(take.t, ref_take.t)
            np.testing.assert_array_equal(np.isnan(take.values), np.isnan(ref_take.values))
            np.testing.assert_allclose(take.values, ref_take.values, rtol=0, atol=step_m)
        assert len(seen) == len(family)  # each file is another variant

    @pytest.mark.parametrize("name", sorted(SAMPLE_OUTCOMES))
    def test_agrees_with_the_packages_frame_reader(self, name):
        """The one-pass numpy decoding equals c3d.Reader.read_frames (an independent decoding)."""
        import c3d

        path = shared(name)
        with path.open("rb") as fh, warnings.catch_warnings():
            warnings.simplefilter("ignore")
            frames = np.stack([p for _, p, _ in c3d.Reader(fh).read_frames()])
        if isinstance(SAMPLE_OUTCOMES[name], str):
            assert (frames[:, :, 3] < 0).all()
            return
        take, meta = quiet_read(path)
        frames = frames[: meta.n_frames]
        ref = frames[:, :, :3].astype(np.float64) * meta.length_scale_to_m
        ref[frames[:, :, 3] < 0] = np.nan
        ours = take.values.reshape(meta.n_frames, -1, 3)
        np.testing.assert_array_equal(np.isnan(ours), np.isnan(ref))
        # the package scales integers in float32: ~6e-8 relative
        np.testing.assert_allclose(ours, ref, rtol=2e-7, atol=1e-9)
        assert meta.n_gaps == int((frames[:, :, 3] < 0).sum())

    def test_golfswing_faults_are_notes(self):
        """POINT:DATA_START 0 and a missing last frame are read and noted, not refused."""
        _, meta = quiet_read(shared("golfswing.c3d"))
        joined = " | ".join(meta.warnings)
        assert "POINT:DATA_START is 0" in joined
        assert "ends after 514 of the 515 frames" in joined
        assert meta.frames_announced == 515 and meta.n_frames == 514

    def test_golfswing_non_integer_rate(self):
        take, meta = quiet_read(shared("golfswing1.c3d"))
        assert meta.export_rate_hz == float(np.float32(107.52688))
        np.testing.assert_allclose(np.diff(take.t), 1.0 / meta.export_rate_hz, rtol=1e-12)

    def test_walk1_repeated_labels(self):
        _, meta = quiet_read(shared("Walk1.c3d"))
        assert meta.labels.count("RKNE") == 2
        assert "RKNE" in meta.names and "RKNE#2" in meta.names
        assert len(set(meta.names)) == len(meta.names)
        assert any("more than once" in w for w in meta.warnings)

    def test_up_axis_from_the_file(self):
        """The old samples say POINT:Y_SCREEN +Z (the Codamotion one says nothing)."""
        _, meta = quiet_read(shared("Walk1.c3d"), up_axis="Z")
        assert (meta.up_axis, meta.up_axis_source, meta.screen_axes) == ("Z", "file", ("+Y", "+Z"))
        repeated = "LANK, LKNE, RANK, RKNE, VLAN, ...; the later ones are named <label>#2, #3, ..."
        assert meta.warnings == (f"point label(s) used more than once: {repeated}",)
        _, meta = quiet_read(shared("codamotion_gaitwands_19970212.c3d"), up_axis="Y")
        assert (meta.up_axis, meta.up_axis_source, meta.screen_axes) == ("Y", "argument", ("", ""))

    @pytest.mark.parametrize("name", sorted(SAMPLE_OUTCOMES))
    def test_analyze_command_says_one_line(self, name, tmp_path, capsys):
        """``flycast analyze`` on a sample (none shows a rod): exit 1 and one clear line."""
        path = shared(name)
        rc = main(["analyze", str(path), "-o", str(tmp_path / "a.json")])
        err = capsys.readouterr().err.strip()
        assert rc == 1
        assert err.startswith("flycast analyze: error: ") and str(path) in err
        assert "\n" not in err and "Traceback" not in err


# ---------------------------------------------------------------- own fixtures


class TestUnits:
    @pytest.mark.parametrize(
        ("name", "units", "scale_to_m", "value_scale", "inferred"),
        [
            ("units_mm.c3d", "mm", 1e-3, 1.0, False),
            ("units_m.c3d", "m", 1.0, 0.01, False),
            ("integer.c3d", "mm", 1e-3, 1.0, False),
            ("units_missing_mm.c3d", "", 1e-3, 1.0, True),
            ("units_missing_m.c3d", "", 1.0, 0.01, True),
        ],
        ids=["mm", "m", "integer-mm", "missing-mm", "missing-m"],
    )
    def test_known_values(self, name, units, scale_to_m, value_scale, inferred):
        take, meta = quiet_read(DATA / name)
        assert (meta.length_units, meta.length_scale_to_m, meta.units_inferred) == (
            units,
            scale_to_m,
            inferred,
        )
        expected = coordinates(len(LABELS), value_scale) * scale_to_m
        for a, label in enumerate(LABELS):
            np.testing.assert_allclose(
                marker_positions(take, label), expected[:, a], rtol=1e-7, atol=0
            )
        notes = [w for w in meta.warnings if "POINT:UNITS" in w]
        assert len(notes) == int(inferred)
        if inferred:
            assert f"taken as {'mm' if scale_to_m == 1e-3 else 'm'}" in notes[0]

    def test_integer_storage_is_exact(self):
        take, meta = quiet_read(DATA / "integer.c3d")
        assert meta.storage == "integer" and meta.point_scale == 0.5
        np.testing.assert_array_equal(
            marker_positions(take, "Rod:Tip"), coordinates(1)[:, 0] * 1e-3
        )

    @pytest.mark.parametrize(
        ("name", "match"),
        [
            ("units_deg.c3d", r"POINT:UNITS 'deg' is not a length unit"),
            ("units_missing_cm.c3d", r"POINT:UNITS is missing and the values do not tell"),
            ("units_m_implausible.c3d", r"POINT:UNITS 'm' is implausible: .* span 3025 m"),
            ("units_mm_implausible.c3d", r"POINT:UNITS 'mm' is implausible: .* 0.003025 m"),
        ],
        ids=["not-a-length", "missing-ambiguous", "m-too-large", "mm-too-small"],
    )
    def test_refused(self, name, match):
        with pytest.raises(C3DFormatError, match=match) as err:
            read_c3d_take(DATA / name)
        assert str(err.value).startswith(str(DATA / name))


class TestGaps:
    def test_residual_below_zero_is_nan(self):
        take, meta = quiet_read(DATA / "gaps.c3d")
        expected = coordinates(len(LABELS)) * 1e-3
        mask = np.zeros((N_FRAMES, len(LABELS)), dtype=bool)
        for a, f0, f1 in GAPS:
            mask[f0:f1, a] = True
        expected[mask] = np.nan
        got = take.values.reshape(N_FRAMES, len(LABELS), 3)
        np.testing.assert_array_equal(np.isnan(got), np.isnan(expected))
        np.testing.assert_allclose(got, expected, rtol=1e-7)
        assert meta.n_gaps == int(mask.sum())
        # residual 0 (modelled data) is a valid point
        assert np.isfinite(got[0, 1]).all()

    def test_all_invalid_refused(self):
        with pytest.raises(C3DFormatError, match=r"every point of every frame is marked invalid"):
            read_c3d_take(DATA / "all_invalid.c3d")


class TestRate:
    def test_non_integer_rate(self):
        take, meta = quiet_read(DATA / "rate_107.c3d")
        rate = float(np.float32(107.527))
        assert meta.export_rate_hz == rate
        np.testing.assert_array_equal(take.t, np.arange(N_FRAMES) / rate)
        np.testing.assert_array_equal(meta.frames, np.arange(1, N_FRAMES + 1))
        assert meta.duration_s == pytest.approx((N_FRAMES - 1) / rate, rel=1e-15)


class TestLabels:
    def test_syntaxes_are_documented(self):
        assert set(LABEL_SYNTAXES) == {":", "_", ""}

    @pytest.mark.parametrize(
        ("name", "syntax", "names"),
        [
            ("units_mm.c3d", ":", LABELS),
            (
                "labels_underscore.c3d",
                "_",
                ("Rod:Tip", "Rod:J0", "Rod:J1", "Arm:Shoulder", "Unlabeled _0001"),
            ),
            ("labels_plain.c3d", "", ("Tip", "J0", "J1", "Shoulder")),
            (
                "labels_odd.c3d",
                ":",
                ("Rod:Tip", "Rod:Tip#2", "Unlabeled 3", "Unlabeled *7", "Rod:J0"),
            ),
        ],
        ids=["colon", "underscore", "plain", "repeated-empty-unlabeled"],
    )
    def test_names(self, name, syntax, names):
        take, meta = quiet_read(DATA / name)
        assert meta.label_syntax == syntax
        assert meta.names == names
        assert [k[1] for k in take.keys[::3]] == list(names)
        assert len(meta.labels) == len(names)

    def test_odd_labels_are_noted(self):
        _, meta = quiet_read(DATA / "labels_odd.c3d")
        assert meta.labels == ("Rod:Tip", "Rod:Tip", "", "*7", "Rod:J0")
        assert any("Rod:Tip" in w and "more than once" in w for w in meta.warnings)


class TestUpAxis:
    @pytest.mark.parametrize(
        ("name", "given", "up", "source", "note"),
        [
            ("screen_y.c3d", None, "Y", "file", None),
            ("screen_z.c3d", "Z", "Z", "file", None),
            ("screen_z.c3d", "Y", "Z", "file", r"up axis Z from the file's .* not the given Y"),
            ("units_mm.c3d", "Y", "Y", "argument", None),
            ("units_mm.c3d", "Z", "Z", "argument", None),
            ("units_mm.c3d", None, None, "", None),
            ("screen_minus_z.c3d", "Y", "Y", "argument", r"Y_SCREEN '-Z': the analysis takes \+Y"),
            ("screen_bad.c3d", "Z", "Z", "argument", r"'\+Z'/'\+Z' are not two different axes"),
        ],
        ids=["file-Y", "file-Z-agrees", "file-Z-over-Y", "none-Y", "none-Z", "none-none",
             "file-minus-Z", "file-inconsistent"],
    )  # fmt: skip
    def test_file_then_argument(self, name, given, up, source, note):
        _, meta = quiet_read(DATA / name, up_axis=given)
        assert (meta.up_axis, meta.up_axis_source) == (up, source)
        if note is None:
            assert meta.warnings == ()
        else:
            assert len(meta.warnings) == 1
            assert re.search(note, meta.warnings[0])

    def test_bad_argument(self):
        with pytest.raises(ConfigError, match=r"up_axis must be 'Y', 'Z' or None, got 'X'"):
            read_c3d_take(DATA / "units_mm.c3d", up_axis="X")


class TestReadTake:
    def test_suffixes(self):
        assert TAKE_SUFFIXES == (".csv", ".c3d")

    def test_upper_case_c3d(self, tmp_path):
        path = tmp_path / "TAKE.C3D"
        shutil.copy(DATA / "units_mm.c3d", path)
        take, meta = read_take(path, up_axis="Y")
        assert isinstance(meta, C3DMeta) and meta.up_axis == "Y"
        ref, _ = read_c3d_take(DATA / "units_mm.c3d")
        np.testing.assert_array_equal(take.values, ref.values)

    def test_csv(self, tmp_path):
        path = tmp_path / "take.CSV"
        shutil.copy(MOTIVE_FIXTURES / "v1_23_mm.csv", path)
        take, meta = read_take(path, up_axis="Z")  # a CSV states no up axis: ignored
        ref, _ = read_motive_take(MOTIVE_FIXTURES / "v1_23_mm.csv")
        assert take.keys == ref.keys and not hasattr(meta, "up_axis")
        np.testing.assert_array_equal(take.values, ref.values)

    @pytest.mark.parametrize(
        "name", ["take.txt", "take.c3d.bak", "take"], ids=["txt", "bak", "none"]
    )
    def test_other_suffix_refused(self, tmp_path, name):
        path = tmp_path / name
        path.write_bytes((DATA / "units_mm.c3d").read_bytes())
        with pytest.raises(TakeFormatError, match=r"is not a take file suffix .*\.csv, \.c3d"):
            read_take(path)

    def test_a_csv_is_not_a_c3d(self, tmp_path):
        """The suffix decides: a C3D named .csv is refused by the Motive reader, and back."""
        wrong = tmp_path / "take.csv"
        wrong.write_bytes((DATA / "units_mm.c3d").read_bytes())
        with pytest.raises(MotiveFormatError):
            read_take(wrong)
        wrong = tmp_path / "take.c3d"
        shutil.copy(MOTIVE_FIXTURES / "v1_23_mm.csv", wrong)
        with pytest.raises(C3DFormatError, match="not a C3D file"):
            read_take(wrong)


# ------------------------------------------------------------- broken inputs


def fixture_bytes(name: str = "units_mm.c3d") -> bytes:
    return (DATA / name).read_bytes()


class TestBrokenFiles:
    @pytest.mark.parametrize(
        ("content", "match"),
        [
            (b"", r"0 bytes: too short for a C3D file"),
            (b"Format Version,1.25\r\n" * 40, r"not a C3D file \(byte 2 is 0x6F, not 0x50\)"),
            (bytes([9, 0x50]) + bytes(510), r"parameter section at block 9, outside the file"),
            (
                bytes([2, 0x50]) + bytes(510) + bytes([0, 0, 1, 99]) + bytes(508),
                r"processor type 99",
            ),
        ],
        ids=["empty", "text", "parameter-pointer", "processor"],
    )
    def test_header(self, tmp_path, content, match):
        path = tmp_path / "bad.c3d"
        path.write_bytes(content)
        with pytest.raises(C3DFormatError, match=match):
            read_c3d_take(path)

    def test_not_a_regular_file(self, tmp_path):
        with pytest.raises(C3DFormatError, match=r"not a regular file \(a directory\)"):
            read_c3d_take(tmp_path)
        fifo = tmp_path / "pipe.c3d"
        os.mkfifo(fifo)
        with pytest.raises(
            C3DFormatError, match=r"not a regular file \(a device, FIFO or socket\)"
        ):
            read_c3d_take(fifo)

    def test_over_the_size_cap(self, tmp_path, monkeypatch):
        import flycast_analysis.io._c3d as c3d_module
        import flycast_analysis.io._motive as motive_module

        assert c3d_module.MAX_TAKE_BYTES == motive_module.MAX_TAKE_BYTES  # the same cap
        monkeypatch.setattr(c3d_module, "MAX_TAKE_BYTES", 1000)
        with pytest.raises(C3DFormatError, match=r"3072 bytes: larger than 1000 bytes"):
            read_c3d_take(DATA / "units_mm.c3d")

    def test_truncated_data_is_read_and_noted(self, tmp_path):
        raw = fixture_bytes()
        # 4 markers x 4 float32 words = 64 bytes a frame; header word 9: the data's first block
        start = (int.from_bytes(raw[16:18], "little") - 1) * 512
        path = tmp_path / "cut.c3d"
        path.write_bytes(raw[: start + 4 * 64 + 10])
        take, meta = quiet_read(path)
        assert meta.n_frames == 4 and meta.frames_announced == N_FRAMES
        assert meta.warnings == (
            f"the file ends after 4 of the {N_FRAMES} frames it announces (truncated); "
            "the whole frames are read",
        )
        np.testing.assert_allclose(marker_positions(take, "Rod:Tip"), coordinates(1)[:4, 0] * 1e-3)

    @pytest.mark.parametrize("cut", [600, 0, 30], ids=["in-parameters", "no-data", "partial-frame"])
    def test_truncated_early_refused(self, tmp_path, cut):
        raw = fixture_bytes()
        start = (int.from_bytes(raw[16:18], "little") - 1) * 512
        path = tmp_path / "cut.c3d"
        path.write_bytes(raw[:cut] if cut > 512 else raw[: start + cut])
        with pytest.raises(C3DFormatError):
            read_c3d_take(path)

    def test_fuzzed_files_never_raise_anything_else(self, tmp_path):
        """Random byte changes: read, or refused with a C3DFormatError line (seeded, no timing)."""
        rng = np.random.default_rng(0)
        sources = [fixture_bytes(n) for n in ("units_mm.c3d", "integer.c3d", "gaps.c3d")]
        outcomes = {"read": 0, "refused": 0}
        path = tmp_path / "fuzz.c3d"
        for k in range(300):
            raw = bytearray(sources[k % len(sources)])
            region = (0, 512) if k % 3 == 0 else (512, 1024) if k % 3 == 1 else (0, len(raw))
            for _ in range(int(rng.integers(1, 6))):
                raw[int(rng.integers(*region))] = int(rng.integers(0, 256))
            if k % 10 == 0:
                raw = raw[: int(rng.integers(0, len(raw)))]
            path.write_bytes(bytes(raw))
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                try:
                    take, meta = read_c3d_take(path)
                except C3DFormatError as exc:
                    assert "\n" not in str(exc) and str(exc).startswith(str(path))
                    outcomes["refused"] += 1
                    continue
            assert take.values.shape == (meta.n_frames, 3 * len(meta.names))
            outcomes["read"] += 1
        assert outcomes["read"] > 30 and outcomes["refused"] > 30, outcomes


# ------------------------------------------------------ simulated cast, both formats


@pytest.fixture(scope="module")
def sim():
    """The bundled simulator's forward cast (default config): frame and metadata."""
    from flycast_analysis.config import load_config
    from flycast_analysis.sim import ArmParams, RodParams, cast_from_config, simulate_cast

    cfg = load_config(None)
    res = simulate_cast(
        RodParams.from_config(cfg["rod"]),
        ArmParams.from_config(cfg["arm"]),
        cast_from_config(cfg, "forward"),
        cfg["simulation"]["dt_s"],
        cfg["simulation"]["duration_s"],
    )
    return res.to_frame(), res.metadata


def summary(res) -> dict[str, float]:
    return {
        "rsp_time_s": res.rsp.t_s,
        "f_d_hz": res.fit.f_d_hz,
        "zeta": res.fit.zeta,
        "peak_to_peak_m": res.peak_to_peak.value_m,
        "peak_to_peak_from_rsp_m": res.peak_to_peak_from_rsp.value_m,
    }


#: Relative agreement of the C3D and CSV analyses. The C3D stores float32
#: coordinates: at the take's ~4.4 m the rounding is up to 2.4e-7 m (every
#: coordinate within half a float32 step of the CSV's, test_positions_within_float32).
#: Against that (benchmarks/diag_c3d_precision.py), the rod-straight time, f_d and
#: the peak-to-peak agree to < 7e-8, zeta (~0.01) to 8e-8 with noise but 1.2e-6
#: (120 Hz) and 2.0e-6 (107.527 Hz) exact: zeta is held to 1e-5, the rest to 1e-6.
RTOL = {"rsp_time_s": 1e-6, "f_d_hz": 1e-6, "zeta": 1e-5, "peak_to_peak_m": 1e-6,
        "peak_to_peak_from_rsp_m": 1e-6}  # fmt: skip


class TestSimulatedCast:
    @pytest.mark.parametrize(
        ("noise_mm", "rate_hz", "options"),
        [
            (0.0, 120.0, {}),
            (0.1, 120.0, {}),
            (0.1, 120.0, {"up_axis": "Z"}),
            (0.1, 120.0, {"label_separator": "_"}),
            (0.0, 107.527, {}),
        ],
        ids=["exact", "noise", "z-up", "underscore-labels", "rate-107.527"],
    )
    def test_same_analysis_as_the_motive_csv(self, sim, tmp_path, noise_mm, rate_hz, options):
        frame, meta = sim
        kw = {"noise_mm": noise_mm, "seed": 7, "rate_hz": rate_hz, "meta": meta}
        export_motive_csv(frame, tmp_path / "cast.csv", **kw)
        info = export_c3d(frame, tmp_path / "cast.c3d", **kw, **options)
        a = analyze_file(tmp_path / "cast.csv")
        settings = AnalysisSettings(up_axis="Y")
        if options.get("up_axis") == "Z":
            with pytest.warns(DataQualityWarning, match="up axis Z from the file's POINT:Y_SCREEN"):
                b = analyze_file(tmp_path / "cast.c3d", settings=settings)
        else:
            b = analyze_file(tmp_path / "cast.c3d", settings=settings)
        sa, sb = summary(a), summary(b)
        for key, rtol in RTOL.items():
            np.testing.assert_allclose(sb[key], sa[key], rtol=rtol, err_msg=key)
        assert b.rsp_frame == a.rsp_frame + 1  # C3D frames count from 1
        assert b.track_info.tip_marker == a.track_info.tip_marker == "Rod:Tip"
        assert b.track_info.rod_markers == a.track_info.rod_markers
        assert b.track_info.handle == a.track_info.handle
        assert b.track_info.up_axis == options.get("up_axis", "Y")
        np.testing.assert_allclose(b.track_info.yaw_deg, a.track_info.yaw_deg, atol=1e-6)
        assert "up axis =" in b.track_info.choices and "up axis" not in a.track_info.choices
        assert info.n_frames == a.n_frames == b.n_frames

    def test_positions_within_float32(self, sim, tmp_path):
        frame, meta = sim
        export_motive_csv(frame, tmp_path / "cast.csv", seed=2, meta=meta)
        info = export_c3d(frame, tmp_path / "cast.c3d", seed=2, meta=meta)
        a, _ = read_take(tmp_path / "cast.csv")
        b, bm = read_take(tmp_path / "cast.c3d")
        assert a.keys == b.keys and info.markers == bm.names == bm.labels
        np.testing.assert_array_equal(a.t, b.t)
        half_step = np.spacing(np.float32(np.abs(a.values) * 1000)).astype(np.float64) / 2000
        assert (np.abs(a.values - b.values) <= half_step * (1 + 1e-6)).all()

    def test_gaps_and_integer_storage(self, sim, tmp_path):
        frame, meta = sim
        gaps = (("Rod:Tip", 0.9, 0.95),)
        kw = {"seed": 1, "meta": meta, "gaps": gaps}
        export_motive_csv(frame, tmp_path / "cast.csv", **kw)
        info = export_c3d(frame, tmp_path / "cast.c3d", storage="integer", **kw)
        a, _ = read_take(tmp_path / "cast.csv")
        b, bm = read_take(tmp_path / "cast.c3d")
        assert bm.storage == "integer" and bm.point_scale == info.point_scale > 0
        np.testing.assert_array_equal(np.isnan(a.values), np.isnan(b.values))
        assert 0 < bm.n_gaps == int(np.isnan(marker_positions(a, "Rod:Tip")[:, 0]).sum())
        np.testing.assert_allclose(
            b.values, a.values, rtol=0, atol=info.point_scale * 1e-3 / 2 * 1.001
        )

    def test_plain_labels_still_find_the_rod(self, sim, tmp_path):
        """Labels without an asset (``Tip``): the tip and the J0/J1 handle are still found."""
        frame, meta = sim
        export_c3d(frame, tmp_path / "cast.c3d", noise_mm=0.0, meta=meta, label_separator="",
                   arm_markers=False)  # fmt: skip
        export_motive_csv(frame, tmp_path / "cast.csv", noise_mm=0.0, meta=meta, arm_markers=False)
        b = analyze_file(tmp_path / "cast.c3d")
        a = analyze_file(tmp_path / "cast.csv")
        assert b.track_info.tip_marker == "Tip" and b.track_info.handle == "markers J0,J1"
        np.testing.assert_allclose(b.fit.f_d_hz, a.fit.f_d_hz, rtol=1e-6)

    def test_z_up_without_screen_axes_needs_the_config(self, sim, tmp_path):
        """A Z-up file that does not say so is analysed with tracks.up_axis: Z gives the CSV's."""
        frame, meta = sim
        kw = {"noise_mm": 0.0, "meta": meta}
        export_motive_csv(frame, tmp_path / "cast.csv", **kw)
        export_c3d(frame, tmp_path / "cast.c3d", up_axis="Z", screen_axes=False, **kw)
        a = analyze_file(tmp_path / "cast.csv")
        b = analyze_file(tmp_path / "cast.c3d", settings=AnalysisSettings(up_axis="Z"))
        np.testing.assert_allclose(summary(b)["f_d_hz"], summary(a)["f_d_hz"], rtol=1e-6)
        assert b.track_info.up_axis == "Z"
        assert b.track_info.choices.endswith("up axis = Z (tracks.up_axis; the file states none)")

    def test_export_options_refused(self, sim, tmp_path):
        frame, meta = sim
        for kw, match in (
            ({"up_axis": "X"}, "up_axis must be Y or Z"),
            ({"label_separator": "-"}, "label_separator must be"),
            ({"storage": "double"}, "storage must be float or integer"),
            ({"units": "cm"}, "export.units must be m or mm"),
            ({"rate_hz": 0.0}, "export.rate_hz must be > 0"),
        ):
            with pytest.raises(ConfigError, match=match):
                export_c3d(frame, tmp_path / "x.c3d", meta=meta, **kw)
        assert not (tmp_path / "x.c3d").exists()

    def test_export_info(self, sim, tmp_path):
        frame, meta = sim
        info = export_c3d(frame, tmp_path / "cast.c3d", meta=meta, units="m", label_separator="_")
        d = info.to_dict()
        json.dumps(d)
        assert d["labels"][0] == "Rod_J0" and d["markers"][0] == "Rod:J0"
        assert (info.units, info.up_axis, info.storage) == ("m", "Y", "float")
        _, bm = read_take(tmp_path / "cast.c3d")
        assert bm.length_units == "m" and bm.manufacturer == "flycast_analysis.io.export_c3d"
        assert json.loads(json.dumps(bm.to_dict()))["names"][0] == "Rod:J0"


# ------------------------------------------------------------------ start-up


def test_c3d_package_loads_only_for_c3d(tmp_path):
    """``flycast --help`` and reading a CSV take never import the c3d package."""
    code = (
        "import contextlib, io, sys\nfrom flycast_analysis.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    try:\n        main(['--help'])\n    except SystemExit:\n        pass\n"
        "from flycast_analysis.io import read_take\n"
        f"read_take({str(MOTIVE_FIXTURES / 'v1_23_mm.csv')!r})\n"
        "print('c3d' in sys.modules)\n"
        f"read_take({str(DATA / 'units_mm.c3d')!r})\n"
        "print('c3d' in sys.modules, 'pandas' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "True", "False"]
