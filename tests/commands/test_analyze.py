"""Tests of ``flycast analyze`` on synthetic Motive CSV files."""

from __future__ import annotations

import json

import paths
import pytest
from synthetic_takes import sim_like

from flycast_analysis.analysis import read_track_parquet
from flycast_analysis.cli import main
from flycast_analysis.io import export_motive_csv

SHARED = paths.SHARED
EMPTY_TAKE = SHARED / "motive_samples" / "nmotive_v1.23_360Hz_mm_empty_no_assets.csv"


@pytest.fixture(scope="module")
def trial_csv(tmp_path_factory):
    p = tmp_path_factory.mktemp("cli") / "trial01.csv"
    export_motive_csv(sim_like(), p, arm_markers=False, yaw_deg=30.0)
    return p


class TestAnalyze:
    def test_writes_json(self, trial_csv, tmp_path, capsys):
        (tmp_path / "res").mkdir()
        out = tmp_path / "res" / "trial01.json"
        track = tmp_path / "trial01.parquet"
        rc = main(["analyze", str(trial_csv), "-o", str(out), "--track-out", str(track)])
        assert rc == 0
        d = json.loads(out.read_text())
        for k in ("trial", "rsp_time_s", "rsp_frame", "f_d_hz", "f_n_hz", "zeta", "L2_m",
                  "stderr", "arm_stop_time_s", "peak_to_peak_m", "peak_to_peak_from_rsp_m",
                  "warnings"):  # fmt: skip
            assert k in d
        assert d["trial"] == "trial01"
        assert d["f_d_hz"] == pytest.approx(1.8, rel=0.005)
        assert d["zeta"] == pytest.approx(0.05, abs=0.003)
        assert d["rsp_time_s"] == pytest.approx(0.3 + 1 / 7.2, abs=3e-3)
        tr, info = read_track_parquet(track)
        assert info["yaw_deg"] == pytest.approx(30.0, abs=0.5)
        assert len(tr) == d["n_frames"]
        assert "wrote" in capsys.readouterr().out

    def test_options(self, trial_csv, tmp_path):
        cfg = tmp_path / "c.yaml"
        cfg.write_text("analysis:\n  window_s: 1.0\n  method: pencil\n")
        out = tmp_path / "o.json"
        rc = main(
            ["analyze", str(trial_csv), "--config", str(cfg), "--trial", "T9", "--tip-marker",
             "Rod:Tip", "--handle-markers", "Rod:J0,Rod:J1", "-o", str(out)]
        )  # fmt: skip
        assert rc == 0
        d = json.loads(out.read_text())
        assert d["trial"] == "T9" and d["window_s"] == 1.0
        assert d["identification_method"] == "pencil"
        assert d["handle"] == "markers Rod:J0,Rod:J1"

    def test_same_bytes(self, trial_csv, tmp_path):
        a, b = tmp_path / "a.json", tmp_path / "b.json"
        assert main(["analyze", str(trial_csv), "-o", str(a)]) == 0
        assert main(["analyze", str(trial_csv), "-o", str(b)]) == 0
        assert a.read_bytes() == b.read_bytes()

    @pytest.mark.parametrize(
        ("extra", "match"),
        [
            (["--tip-marker", "Nope"], "tip marker 'Nope' not in the take"),
            (["--handle-markers", "Rod:J0"], "--handle-markers needs two names"),
            (["--handle-rigid-body", "Handle"], "rigid body 'Handle' not in the take"),
        ],
        ids=["tip", "handle-markers", "rigid-body"],
    )
    def test_errors_write_nothing(self, trial_csv, tmp_path, capsys, extra, match):
        out = tmp_path / "x.json"
        rc = main(["analyze", str(trial_csv), "-o", str(out), *extra])
        assert rc == 1
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and match in err[0]
        if "rigid" in match or "tip" in match:
            assert str(trial_csv) in err[0]
        assert not out.exists() and not list(tmp_path.iterdir())

    def test_missing_file(self, tmp_path, capsys):
        rc = main(["analyze", str(tmp_path / "none.csv"), "-o", str(tmp_path / "o.json")])
        assert rc == 1
        assert "none.csv" in capsys.readouterr().err

    @pytest.mark.skipif(not EMPTY_TAKE.exists(), reason="../shared/motive_samples absent")
    def test_zero_assets_take(self, tmp_path, capsys):
        out = tmp_path / "o.json"
        rc = main(["analyze", str(EMPTY_TAKE), "-o", str(out)])
        assert rc == 1
        err = capsys.readouterr().err
        assert "no markers in take" in err and EMPTY_TAKE.name in err
        assert "Traceback" not in err and not out.exists()
