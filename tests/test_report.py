"""Tests of flycast_analysis.report (content model, views, HTML, PDF) on fabricated results.

The fabricated results (tests/report_fixtures.py) have two casts, every study
of the default workflow plus the robustness study, one trajectory sidecar
with a simulated playback, and one rejected trial. The browser and PDF page
checks are in tests/test_report_render.py.
"""

from __future__ import annotations

import csv
import json
import math
import re
import shutil
import subprocess

import matplotlib

matplotlib.use("Agg")

import pandas as pd
import pytest
from report_fixtures import (
    MARKERS,
    ROBUSTNESS,
    analysis,
    assert_rows_equal_summary,
    fake_track,
    make_results,
    reject_study,
)

from flycast_analysis.cli import main
from flycast_analysis.config import load_config
from flycast_analysis.report import (
    STUDY_VIEWS,
    build_content,
    modal_values,
    render_html,
    track_view,
    write_report,
    write_tables,
)
from flycast_analysis.report._first_page import (
    NOT_SIMULATED,
    PAPER_TABLE3,
    at_a_glance_table,
    playback_summary,
)
from flycast_analysis.report._model import FigureItem, Heading, Table, Text, is_placeholder
from flycast_analysis.report._pdf import layout_pages
from flycast_analysis.report._study_views import generic_summary, study_blocks

_STAMP = re.compile(r"\d{4}-\d\d-\d\d \d\d:\d\d:\d\d")


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """Fabricated workflow results in a temp folder: (folder, build_content kwargs)."""
    tmp = tmp_path_factory.mktemp("results")
    return tmp, make_results(tmp)


@pytest.fixture(scope="module")
def content(results):
    """The report content of :func:`results`, built once (figures are slow to draw)."""
    return build_content(**results[1])


def _tables(content):
    return [b for s in content.sections for b in s.blocks if isinstance(b, Table)]


def _table(content, key):
    return next(t for t in _tables(content) if t.key == key)


def _read(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


class TestTrackView:
    def test_empty(self):
        assert track_view(pd.DataFrame({"t": []})) is None
        assert track_view(pd.DataFrame()) is None

    def test_columns(self):
        v = track_view(fake_track(0.01))
        assert v is not None
        assert v.rod.shape[1:] == (len(MARKERS), 2) and v.arm.shape[1:] == (1, 2)
        assert (v.rod[:, -1] == v.tip).all()


class TestModalValues:
    def test_from_omega_n(self):
        wn, wn_se, z, z_se = modal_values(analysis("a_before_1", 0.01, wn=20.0))
        assert (wn, wn_se) == (20.0, 0.012) and (z, z_se) == (0.0105, 0.0008)

    def test_from_f_n(self):
        rec = {"f_n_hz": 2.0, "zeta": 0.1, "stderr": {"f_n_hz": 0.01}}
        wn, wn_se, _, z_se = modal_values(rec)
        assert wn == pytest.approx(4 * math.pi) and wn_se == pytest.approx(0.02 * math.pi)
        assert math.isnan(z_se)

    def test_missing(self):
        assert all(math.isnan(v) for v in modal_values({}))


class TestPaperTable3:
    def test_reductions_from_raw_values(self):
        # Table 3: 1.163 -> 0.179 m; section 6.2 back: 1.22 -> 0.0768 m (printed 93.2 %).
        assert 100 * PAPER_TABLE3["forward"].reduction() == pytest.approx(84.6, abs=0.05)
        assert 100 * PAPER_TABLE3["back"].reduction() == pytest.approx(93.70, abs=0.01)
        assert PAPER_TABLE3["back"].printed_reduction == "93.2 %"


class TestAtAGlance:
    def test_empty(self):
        assert at_a_glance_table([]).rows == ()

    def test_numbers_equal_the_summary_table(self, results, content):
        """Every number of this run's rows is the one in peak_to_peak_summary.csv (rounded)."""
        _, kw = results
        summ = {(r["cast"], r["condition"]): r for r in _read(kw["summary"])}
        tab = _table(content, "at-a-glance")
        ours = [r for r in tab.rows if r[1].startswith("this run")]
        assert [r[0] for r in ours] == ["forward", "back"]  # the paper's order
        assert_rows_equal_summary(ours, summ)

    def test_paper_rows(self, content):
        tab = _table(content, "at-a-glance")
        paper = {r[0]: r for r in tab.rows if r[1].startswith("paper")}
        assert paper["forward"][2:] == (
            "1.16 ± 0.093 (n = 3)",
            "0.179 ± 0.011 (n = 3)",
            "84.6 % (printed ≈ 85 %)",
        )
        assert paper["back"][2:] == ("1.22 (n = 1)", "0.0768 (n = 1)", "93.7 % (printed 93.2 %)")

    def test_first_page_blocks(self, content):
        first = content.sections[0]
        assert first.key == "at-a-glance"
        lead = first.blocks[0]
        assert isinstance(lead, Text) and lead.style == "lead"
        assert "forward 2.627 → 0.148 m" in lead.text
        keys = [b.key for b in first.blocks if isinstance(b, Table)]
        assert keys == ["at-a-glance", "model", "trajectories", "flagged"]
        model = _table(content, "model")
        assert model.rows[0][:4] == ("forward", "before", "3", "11.30 ± 0.00")
        traj = {r[0]: r for r in _table(content, "trajectories").rows}
        assert traj["forward"][6] == "passed"
        assert (
            traj["forward"][7] == "2.630 → 0.151 m (94.3 % less), terminal velocity, ends at rest"
        )
        assert traj["back"][7] == NOT_SIMULATED
        flagged = _table(content, "flagged").rows
        assert ("junk", "rejected") == flagged[0][:2] and "not a Motive CSV" in flagged[0][2]
        assert flagged[1] == ("back_before_2", "flagged", "tip occluded for 3 frames")


class TestNoPlaceholder:
    def test_no_cell_is_a_placeholder(self, content):
        for tab in _tables(content):
            assert tab.rows, tab.title
            for row in tab.rows:
                assert len(row) == len(tab.columns), tab.title
                bad = [c for c in row if is_placeholder(c)]
                assert not bad, (tab.title, row)

    @pytest.mark.parametrize("cell", ["", " ", "…", "...", "nan", "NaN", "None", "null"])
    def test_is_placeholder(self, cell):
        assert is_placeholder(cell)

    def test_not_placeholder(self):
        assert not is_placeholder("not available") and not is_placeholder("0.0")


class TestStudyViews:
    def test_registry(self):
        assert list(STUDY_VIEWS) == [
            "fig6",
            "iterations",
            "sweep",
            "terminal-angle",
            "rebound",
            "robustness",
        ]

    def test_table2(self, content):
        tab = _table(content, "table2")
        assert tab.columns[:5] == (
            "n_max",
            "ours [m]",
            "ours vs n_max = 0",
            "paper [m]",
            "paper vs n_max = 0",
        )
        assert tab.rows[3][:5] == ("3", "0.443", "−87.1 %", "0.470", "−83.2 %")
        assert "least at n_max = 3 (0.443 m, −87.1 %)" in tab.note

    def test_every_figure_has_a_two_part_caption(self, content):
        figs = [b for s in content.sections for b in s.blocks if isinstance(b, FigureItem)]
        # two casts, omega/zeta, two trajectories, six studies
        assert len(figs) == 11
        for f in figs:
            assert f.png.startswith(b"\x89PNG") and f.alt and f.caption.count(". ") >= 1, f.title

    def test_captions_compare_with_the_paper(self, content):
        caps = {
            f.title.split(":")[0]: f.caption
            for s in content.sections
            for f in s.blocks
            if isinstance(f, FigureItem)
        }
        assert "Slope 1.080 against the paper's 1.261 (−14 %)" in caps["Fig. 9"]
        assert "0.442 m at γ_in = 0.700, β = 0.486 (−87.1 % from 3.434 m)" in caps["Fig. 8"]
        assert "re-accelerates by 0.63 rad/s" in caps["Fig. 10"]

    def test_robustness(self, tmp_path):
        png = tmp_path / "robustness_sensitivity.png"
        png.write_bytes(b"\x89PNG fake")
        blocks = study_blocks("robustness", ROBUSTNESS, [png])
        assert isinstance(blocks[0], Heading) and "Robustness" in blocks[0].text
        fig = blocks[1]
        assert isinstance(fig, FigureItem) and fig.png == b"\x89PNG fake"
        assert "from −20 to +20 %" in fig.caption and "kkt keeps ≥ 65 %" in fig.caption
        sens, cost = (b for b in blocks if isinstance(b, Table))
        assert sens.columns == ("method", "−20 %", "−10 %", "0 %", "+10 %", "+20 %")
        assert sens.rows[0] == (
            "kkt",
            "65 % less",
            "82 % less",
            "87 % less",
            "83 % less",
            "68 % less",
        )
        assert len(sens.rows) == 2
        assert cost.rows[1] == ("zv", "20.10", "0.601", "0.270", "7.2", "95")

    def test_robustness_absent_figure(self):
        blocks = study_blocks("robustness", {"omega_error_pct": []}, [])
        assert any(isinstance(b, Text) and "no figure" in b.text for b in blocks)

    def test_unknown_study_gets_the_generic_view(self, tmp_path):
        blocks = study_blocks("new-study", {"slope": 1.5, "settings": {"a": 1}, "xs": [1]}, [])
        assert isinstance(blocks[0], Heading)
        tab = next(b for b in blocks if isinstance(b, Table))
        assert tab.rows == (("slope", "1.5"),)
        assert generic_summary({}, []) == [blocks[1]]

    def test_study_settings_not_repeated(self, content):
        html = render_html(content)
        # Every study JSON has a settings block; the report prints the config once.
        assert "dt_s = 0.001" in html and "settings.dt_s" not in html


class TestPlayback:
    def test_absent(self):
        assert playback_summary({}) == ""

    def test_simulated_block(self):
        """The block flycast shape --simulate writes (tests/test_cli_shape.py makes a real one)."""
        text = playback_summary(
            {
                "simulated": {
                    "nominal_peak_to_peak_m": 2.0,
                    "file_peak_to_peak_m": 0.5,
                    "file_terminal": "velocity",
                    "studies_peak_to_peak_m": 0.4,
                    "studies_terminal": "paper",
                    "studies_iteration": 3,
                    "file_window_clipped": False,
                }
            }
        )
        assert text == (
            "2.000 → 0.500 m (75.0 % less), terminal velocity, ends at rest; "
            "the studies' reading (paper terminal, iteration 3): 0.400 m"
        )

    def test_real_sidecar(self, tmp_path):
        """The sidecar of a real flycast shape --simulate file gives its own numbers."""
        from flycast_analysis.cli import main

        out = tmp_path / "t.csv"
        assert main(["shape", "--simulate", "--iteration", "1", "--out", str(out)]) == 0
        meta = json.loads(out.with_suffix(".json").read_text())
        sim = meta["simulated"]
        text = playback_summary(meta)
        assert f"{sim['nominal_peak_to_peak_m']:.3f} → {sim['file_peak_to_peak_m']:.3f} m" in text


class TestFlagColumns:
    def test_warning_and_flag_columns_shown(self, tmp_path):
        kw = make_results(tmp_path, flag_columns=True)
        content = build_content(**kw)
        flagged = {r[0]: r for r in _table(content, "flagged").rows}
        assert flagged["junk"][2].endswith("; tip marker guessed")
        assert flagged["back_after_2"] == ("back_after_2", "flagged", "tip = farthest marker")
        trials = _table(content, "trials")
        assert trials.columns[-1] == "flag"
        assert {r[0]: r[-1] for r in trials.rows}["back_after_2"] == "tip = farthest marker"


class TestBuildContent:
    def test_sections(self, content):
        keys = [s.key for s in content.sections]
        assert keys == ["at-a-glance", "trials", "trajectories", "studies", "provenance"]
        assert content.sections[-1].appendix

    def test_provenance(self, content):
        run = dict(_table(content, "run").rows)
        assert run["Snakemake version"] == "9.27.1"
        assert re.fullmatch(r"[0-9a-f]{16}", run["config hash (resolved config)"])
        sha = _table(content, "inputs").rows[0][1]
        assert re.fullmatch(r"[0-9a-f]{64}", sha)
        settings = dict(_table(content, "settings").rows)
        assert list(settings)[:3] == ["rod", "arm", "casts"]
        assert "gamma_in = 0.7" in settings["shaping"]

    def test_failed_and_missing_study(self, tmp_path):
        kw = make_results(tmp_path)
        reject_study(kw["studies_dir"], "rebound", tmp_path)
        kw["studies"] = [*kw["studies"], "absent"]
        content = build_content(**kw)
        studies = content.sections[3].blocks
        failed = next(b for b in studies if isinstance(b, Table) and "failed" in b.title)
        assert failed.rows == (("rebound", "analysis failed with no message"),)
        assert any(
            isinstance(b, Text) and "Missing study results: absent" in b.text for b in studies
        )

    def test_studies_off(self, results):
        _, kw = results
        content = build_content(**{**kw, "studies": []})
        assert "switched off" in content.sections[3].blocks[0].text


class TestWriteReport:
    def test_html_self_contained(self, results, content):
        tmp, _ = results
        text = render_html(content, tmp / "reports")
        srcs = re.findall(r'<img src="([^"]+)" alt="([^"]+)"', text)
        assert len(srcs) == 11 and all(s.startswith("data:image/png;base64,") for s, _ in srcs)
        assert "<script" not in text and "<link" not in text
        assert "https://" not in text and "http://" not in text
        assert "junk.csv: line 1: not a Motive CSV &lt;export&gt;" in text  # escaped
        # Sidecars linked relative to the HTML file.
        assert 'href="../trajectories/forward_iter1.json"' in text

    def test_order_independent_and_same_order(self, results, tmp_path):
        """PDF first or HTML first: the same files; the PDF's headings in the HTML's order."""
        _, kw = results
        content = build_content(**kw)
        a_html, a_pdf = tmp_path / "a" / "s.html", tmp_path / "a" / "s.pdf"
        b_html, b_pdf = tmp_path / "b" / "s.html", tmp_path / "b" / "s.pdf"
        from flycast_analysis.report import write_html, write_pdf

        write_html(content, a_html)
        write_pdf(content, a_pdf)
        write_pdf(content, b_pdf)
        write_html(content, b_html)
        assert a_html.read_text() == b_html.read_text()
        assert a_pdf.read_bytes() == b_pdf.read_bytes()
        if shutil.which("pdftotext") is None:
            pytest.fail("pdftotext is required: run .ci/install-system-deps")
        pdf_text = subprocess.run(
            ["pdftotext", "-raw", str(a_pdf), "-"], capture_output=True, text=True, check=True
        ).stdout
        html_text = re.sub(r"data:image/png;base64,[^\"]+", "", a_html.read_text())
        titles = [b.title for s in content.sections for b in s.blocks if isinstance(b, Table)]
        titles += [s.title for s in content.sections]
        pos_pdf = [pdf_text.find(t) for t in titles]
        body = html_text.index("</nav>")  # after the table of contents
        pos_html = [html_text.find(t.replace("'", "&#39;"), body) for t in titles]
        assert min(pos_pdf) >= 0 and min(pos_html) >= 0, (titles, pos_pdf, pos_html)
        order = sorted(range(len(titles)), key=lambda i: pos_html[i])
        assert sorted(range(len(titles)), key=lambda i: pos_pdf[i]) == order

    def test_html_deterministic_except_timestamp(self, results, content):
        _, kw = results
        a = render_html(content)
        b = render_html(build_content(**kw))
        assert _STAMP.sub("", a) == _STAMP.sub("", b)

    def test_pdf_pages(self, content):
        pages = layout_pages(content)
        assert 5 <= len(pages) <= 15

    def test_cli(self, results, tmp_path):
        _, kw = results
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
                str(tmp_path / "c.html"),
                "--pdf",
                str(tmp_path / "c.pdf"),
            ]
        )
        assert rc == 0
        text = (tmp_path / "c.html").read_text()
        assert "switched off" in text and "No trajectory was" in text

    def test_no_trials(self, tmp_path):
        write_tables(
            [],
            sheet=None,
            peak_to_peak=tmp_path / "p.csv",
            summary=tmp_path / "s.csv",
            rejected=tmp_path / "r.csv",
        )
        content = write_report(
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
        assert "No accepted trial" in (tmp_path / "e.html").read_text()
        for tab in _tables(content):
            assert not any(is_placeholder(c) for r in tab.rows for c in r), tab.title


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


class TestSnakemakeReportCaptions:
    """workflow/report/figure.rst has a caption for every figure name the report writes."""

    def test_every_study_view_has_a_caption(self):
        from pathlib import Path

        rst = (Path(__file__).parents[1] / "workflow" / "report" / "figure.rst").read_text()
        for name in STUDY_VIEWS:
            assert f'"study-{name}":' in rst, name
        assert '"modal":' in rst and '"cast-"' in rst and '"trajectory-"' in rst

    def test_figure_files(self, content, tmp_path):
        from flycast_analysis.report import write_figures

        paths = write_figures(content, tmp_path / "figures")
        names = [p.name for p in paths]
        assert names[:3] == ["01-cast-forward.png", "02-cast-back.png", "03-modal.png"]
        assert "11-study-robustness.png" in names and len(names) == 11
        assert all(p.read_bytes().startswith(b"\x89PNG") for p in paths)
