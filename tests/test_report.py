"""Tests of flycast_analysis.report (content, HTML, PDF) on fabricated results."""

from __future__ import annotations

import base64
import json
import math
import re

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pandas as pd
import pytest

from flycast_analysis.cli import main
from flycast_analysis.config import load_config
from flycast_analysis.report import (
    FigureItem,
    Table,
    Text,
    build_content,
    modal_values,
    render_html,
    table3,
    track_view,
    write_report,
    write_tables,
)

MARKERS = ("Rod:J0", "Rod:J1", "Rod:J2", "Rod:J3", "Rod:J4", "Rod:Tip")
PNG_1PX = base64.b64decode(
    "iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mNk+M9QDwADhgGAWjR9awAAAABJRU5ErkJggg=="
)


def fake_track(amplitude_m: float, seed: int = 0) -> pd.DataFrame:
    """A straight rod swung up about the wrist, then a damped tip oscillation."""
    t = np.arange(0, 2.0, 1 / 120)
    angle = np.radians(95 + 35 * np.clip(t / 0.8, 0, 1))
    cols = {"t": t}
    s = np.linspace(0, 2.658, len(MARKERS))
    osc = amplitude_m * np.exp(-1.5 * t) * np.sin(2 * np.pi * 3 * t) * (t > 0.5)
    for name, si in zip(MARKERS, s, strict=True):
        frac = si / s[-1]
        cols[f"m_{name}_x"] = 0.3 + si * np.cos(angle) + frac**2 * osc * np.sin(angle)
        cols[f"m_{name}_y"] = 1.0 + si * np.sin(angle) - frac**2 * osc * np.cos(angle)
    cols["m_Arm:Elbow_x"] = np.full_like(t, 0.1)
    cols["m_Arm:Elbow_y"] = np.full_like(t, 0.8)
    cols["tip_x"], cols["tip_y"] = cols["m_Rod:Tip_x"], cols["m_Rod:Tip_y"]
    return pd.DataFrame(cols)


def _analysis(trial, p2p, wn=19.0, zeta=0.05):
    return {
        "trial": trial,
        "peak_to_peak_m": p2p,
        "f_d_hz": wn / (2 * math.pi),
        "f_n_hz": wn / (2 * math.pi),
        "zeta": zeta,
        "rsp_time_s": 0.6,
        "rsp_frame": 72,
        "L2_m": 1.5,
        "delta0": 0.1,
        "delta_dot0": 0.0,
        "arm_stop_time_s": 0.8,
        "stderr": {"f_n_hz": 0.02, "zeta": 0.004},
        "peak_to_peak_m_from_rsp": p2p,
        "warnings": ["tip occluded 3 frames"] if trial.endswith("2") else [],
    }


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """Fabricated workflow results in a temp folder (two casts, one rejected trial)."""
    tmp_path = tmp_path_factory.mktemp("results")
    ana, trk = tmp_path / "analysis", tmp_path / "tracks"
    ana.mkdir()
    trk.mkdir()
    values = {
        "forward_before_1": 0.030,
        "forward_before_2": 0.034,
        "forward_after_1": 0.010,
        "forward_after_2": 0.012,
        "back_before_1": 0.02,
        "back_after_1": 0.015,
    }
    for trial, p2p in values.items():
        (ana / f"{trial}.json").write_text(json.dumps(_analysis(trial, p2p)))
        fake_track(p2p).to_parquet(trk / f"{trial}.parquet")
    (ana / "junk.json").write_text(
        json.dumps(
            {
                "trial": "junk",
                "status": "rejected",
                "error": "flycast analyze: error: junk.csv: line 1: not a Motive CSV <export>",
            }
        )
    )
    assert (
        main(
            [
                "reject",
                "--trial",
                "junk2",
                "--log",
                str(tmp_path / "nolog"),
                "--out",
                str(tmp_path / "junk2.json"),
                "--track-out",
                str(trk / "junk.parquet"),
            ]
        )
        == 0
    )
    traj = tmp_path / "forward_iter1.csv"
    t = np.arange(0, 0.8001, 0.01)
    pd.DataFrame(
        {
            "t_s": t,
            "theta_s_rad": 0.2,
            "theta_e_rad": 1.0,
            "theta_w_rad": np.radians(95 + 35 * t / 0.8),
            "omega_s_rad_s": 0.0,
            "omega_e_rad_s": 0.0,
            "omega_w_rad_s": np.radians(35 / 0.8),
            "alpha_s_rad_s2": 0.0,
            "alpha_e_rad_s2": 0.0,
            "alpha_w_rad_s2": 0.0,
        }
    ).to_csv(traj, index=False)
    traj.with_suffix(".json").write_text(json.dumps({"cast": "forward", "iteration": 1}))
    studies = tmp_path / "studies"
    (studies / "iterations").mkdir(parents=True)
    (studies / "iterations.json").write_text(
        json.dumps(
            {
                "rows": [{"iteration": 0, "p2p_mm": 12.5}, {"iteration": 1, "p2p_mm": 3.2}],
                "omega_n_rad_s": 19.1,
            }
        )
    )
    (studies / "iterations" / "fig7.png").write_bytes(PNG_1PX)
    assert (
        main(
            [
                "reject",
                "--study",
                "rebound",
                "--log",
                str(tmp_path / "nolog"),
                "--out",
                str(studies / "rebound.json"),
                "--out-dir",
                str(studies / "rebound"),
            ]
        )
        == 0
    )
    raw = tmp_path / "raw.csv"
    raw.write_bytes(b"Format Version,1.25\n")
    tables = {k: tmp_path / f"{k}.csv" for k in ("peak", "summary", "rejected")}
    write_tables(
        sorted(ana.glob("*.json")),
        sheet=None,
        peak_to_peak=tables["peak"],
        summary=tables["summary"],
        rejected=tables["rejected"],
    )
    kwargs = dict(
        cfg=load_config(),
        config_file=None,
        analyses=sorted(ana.glob("*.json")),
        tracks=sorted(trk.glob("*.parquet")),
        trajectories=[traj],
        studies_dir=studies,
        studies=["iterations", "sweep", "rebound"],
        inputs=[raw],
        peak_to_peak=tables["peak"],
        summary=tables["summary"],
        rejected=tables["rejected"],
        snakemake_version="9.27.1",
    )
    return tmp_path, kwargs


@pytest.fixture(scope="module")
def content(results):
    """The report content of :func:`results`, built once (figures are slow to draw)."""
    return build_content(**results[1])


class TestTrackView:
    def test_empty(self):
        assert track_view(pd.DataFrame({"t": []})) is None
        assert track_view(pd.DataFrame()) is None

    def test_columns(self):
        v = track_view(fake_track(0.01))
        assert v is not None
        assert v.rod.shape[1:] == (6, 2) and v.arm.shape[1:] == (1, 2)
        np.testing.assert_allclose(v.rod[:, -1], v.tip)


class TestModalValues:
    def test_from_f_n(self):
        wn, wn_se, z, z_se = modal_values(_analysis("a", 0.01, wn=20.0))
        assert wn == pytest.approx(20.0) and wn_se == pytest.approx(2 * math.pi * 0.02)
        assert (z, z_se) == (0.05, 0.004)

    def test_missing(self):
        assert all(math.isnan(v) for v in modal_values({}))


class TestTable3:
    def test_empty(self):
        assert table3([], []) == []

    def test_rows(self, content):
        tabs = [b for s in content.sections for b in s.blocks if isinstance(b, Table)]
        fwd = next(b for b in tabs if "cast 'forward'" in b.title)
        assert fwd.rows[0] == ("trial 1", "30.00 (forward_before_1)", "10.00 (forward_after_1)")
        assert fwd.rows[2] == ("mean", "32.00", "11.00")
        assert fwd.rows[-1] == ("reduction", "", f"{100 * (1 - 0.011 / 0.032):.1f} %")


class TestBuildContent:
    def test_sections(self, content):
        titles = [s.title for s in content.sections]
        assert titles[0] == "Overview" and titles[-1] == "Provenance"
        blocks = {s.title: s.blocks for s in content.sections}
        rej = blocks["Rejected trials"][0]
        assert isinstance(rej, Table) and rej.rows[0][0] == "junk"
        assert "not a Motive CSV" in rej.rows[0][1]
        figs = [b for s in content.sections for b in s.blocks if isinstance(b, FigureItem)]
        # two casts + modal + trajectory + one study PNG
        assert len(figs) == 5
        texts = " ".join(b.text for s in content.sections for b in s.blocks if isinstance(b, Text))
        assert "Missing study results: sweep" in texts
        failed = next(b for b in blocks[titles[5]] if isinstance(b, Table) and "failed" in b.title)
        assert failed.rows == (("rebound", "analysis failed with no message"),)
        prov = dict(blocks["Provenance"][0].rows)
        assert prov["snakemake version"] == "9.27.1" and len(prov["config hash"]) == 16
        sha = blocks["Provenance"][1].rows[0][1]
        assert re.fullmatch(r"[0-9a-f]{64}", sha)


class TestWriteReport:
    def test_html_self_contained_and_pdf(self, results):
        tmp, kw = results
        html, pdf = tmp / "r" / "summary.html", tmp / "r" / "summary.pdf"
        write_report(html=html, pdf=pdf, **kw)
        text = html.read_text()
        srcs = re.findall(r'<img src="([^"]+)"', text)
        assert len(srcs) == 5 and all(s.startswith("data:image/png;base64,") for s in srcs)
        assert (
            "<script" not in text
            and "http://" not in text.replace("http://www.w3.org", "")
            and "https://" not in text
        )
        assert "junk.csv: line 1: not a Motive CSV &lt;export&gt;" in text  # escaped
        assert pdf.read_bytes().startswith(b"%PDF") and pdf.stat().st_size > 10_000

    def test_html_deterministic_except_timestamp(self, results, content):
        _, kw = results
        a = render_html(content)
        b = render_html(build_content(**kw))
        strip = re.compile(r"\d{4}-\d\d-\d\d \d\d:\d\d:\d\d")
        assert strip.sub("", a) == strip.sub("", b)

    def test_cli(self, results, tmp_path):
        tmp, kw = results
        rc = main(
            [
                "report",
                "--analyses",
                *map(str, kw["analyses"]),
                "--tracks",
                *map(str, kw["tracks"]),
                "--trajectories",
                "--studies-dir",
                str(kw["studies_dir"]),
                "--studies",
                "--inputs",
                str(kw["inputs"][0]),
                "--peak-to-peak",
                str(kw["peak_to_peak"]),
                "--summary",
                str(kw["summary"]),
                "--rejected",
                str(kw["rejected"]),
                "--html",
                str(tmp / "c.html"),
                "--pdf",
                str(tmp / "c.pdf"),
            ]
        )
        assert rc == 0
        text = (tmp / "c.html").read_text()
        assert "switched off" in text and "No trajectory was shaped" in text

    def test_no_trials(self, tmp_path):
        for n in ("p", "s", "r"):
            (tmp_path / f"{n}.csv").write_text("x\n")
        write_tables(
            [],
            sheet=None,
            peak_to_peak=tmp_path / "p.csv",
            summary=tmp_path / "s.csv",
            rejected=tmp_path / "r.csv",
        )
        write_report(
            html=tmp_path / "e.html",
            pdf=tmp_path / "e.pdf",
            cfg=load_config(),
            config_file=None,
            analyses=[],
            tracks=[],
            trajectories=[],
            studies_dir=None,
            studies=[],
            inputs=[],
            peak_to_peak=tmp_path / "p.csv",
            summary=tmp_path / "s.csv",
            rejected=tmp_path / "r.csv",
        )
        assert "0 trials" in (tmp_path / "e.html").read_text()


class TestReject:
    def test_last_line_of_log(self, tmp_path):
        log = tmp_path / "a.log"
        log.write_text("some warning\nflycast analyze: error: x.csv: line 3: bad\n\n")
        out = tmp_path / "a.json"
        assert main(["reject", "--trial", "a", "--log", str(log), "--out", str(out)]) == 0
        assert json.loads(out.read_text()) == {
            "trial": "a",
            "status": "rejected",
            "error": "flycast analyze: error: x.csv: line 3: bad",
        }

    def test_empty_track(self, tmp_path):
        out = tmp_path / "a.parquet"
        assert (
            main(
                [
                    "reject",
                    "--trial",
                    "a",
                    "--log",
                    str(tmp_path / "none"),
                    "--out",
                    str(tmp_path / "a.json"),
                    "--track-out",
                    str(out),
                ]
            )
            == 0
        )
        assert pd.read_parquet(out).empty
        assert json.loads((tmp_path / "a.json").read_text())["error"] == (
            "analysis failed with no message"
        )


class TestShapeAccepted:
    def test_all_rejected(self, tmp_path, capsys):
        rej = tmp_path / "a.json"
        rej.write_text(json.dumps({"trial": "a", "status": "rejected", "error": "x"}))
        rc = main(["shape", "--trial", str(rej), "--out", str(tmp_path / "t.csv")])
        assert rc == 1
        assert "no accepted trial to shape from" in capsys.readouterr().err
        assert not (tmp_path / "t.csv").exists()
