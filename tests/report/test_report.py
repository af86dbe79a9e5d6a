"""Tests of flycast_analysis.report (content model, views, HTML, PDF) on fabricated results.

The fabricated results (tests/report_fixtures.py) are a loop of two casts:
forward measured at iterations 0-2 with iteration 3's file to play next, back
measured at 0-1 with its step to iteration 2 refused for want of a probe the
analysis rejected; every study of the default workflow plus robustness. The
browser and PDF page checks are in tests/report/test_render.py.
"""

from __future__ import annotations

import base64
import csv
import html as html_lib
import json
import math
import re
import shutil
import subprocess
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import pandas as pd
import pytest
from paths import SHARED
from report_fixtures import (
    MARKERS,
    REFUSED_REASON,
    REJECTED_ERROR,
    REJECTED_TAKE,
    ROBUSTNESS,
    UNIDENTIFIED_TAKE,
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
    loop_states,
    modal_values,
    render_html,
    robustness_label,
    robustness_sensitivity,
    round_to_uncertainty,
    track_view,
    value_pm,
    write_report,
)
from flycast_analysis.report._first_page import (
    PAPER_TABLE3,
    answer,
    paper_table,
    playback_summary,
)
from flycast_analysis.report._model import FigureItem, Heading, Links, Table, Text, is_placeholder
from flycast_analysis.report._pdf import layout_pages
from flycast_analysis.report._study_views import generic_summary, study_blocks

_STAMP = re.compile(r"\d{4}-\d\d-\d\d \d\d:\d\d:\d\d")
#: Figures of the fabricated report: the loop, two casts, ω_n/ζ, two casts' wrists, six studies.
N_FIGURES = 12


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

    def test_values_are_the_papers(self):
        """The paper's Table 3: 1.10 1.12 1.27 (1.16) before, 0.190 0.178 0.169 (0.179) after."""
        paper = SHARED / "paper"
        texts = sorted(paper.glob("*.txt")) if paper.is_dir() else []
        if not texts:
            pytest.skip("the paper's text is not in ../shared/paper")
        text = texts[0].read_text(encoding="utf-8")
        assert "Before shaping1.101.121.271.16" in text
        assert "After shaping0.1900.1780.1690.179" in text
        f = PAPER_TABLE3["forward"]
        assert f.before_m == (1.10, 1.12, 1.27) and f.after_m == (0.190, 0.178, 0.169)

    def test_paper_table(self):
        rows = {r[0]: r for r in paper_table().rows}
        assert rows["forward"][2:] == (
            "1.16 ± 0.09 (n = 3)",
            "0.179 ± 0.011 (n = 3)",
            "84.6 % (printed ≈ 85 %)",
        )
        assert rows["back"][2:] == ("1.22 (n = 1)", "0.0768 (n = 1)", "93.7 % (printed 93.2 %)")


class TestRoundToUncertainty:
    """The Particle Data Group's rule: 100-354 two digits, 355-949 one, 950-999 up to 1000."""

    @pytest.mark.parametrize(
        ("value", "sd", "expected"),
        [
            (0.0286435, 0.00047, ("0.0286", "0.0005")),
            (2.6237, 0.0062275, ("2.624", "0.006")),
            (0.179, 0.0105, ("0.179", "0.011")),
            (1.163, 0.0945, ("1.16", "0.09")),
            (0.0113, 0.0000123, ("0.011300", "0.000012")),
            (5.0, 0.00097, ("5.0000", "0.0010")),
            (11.3, 0.9996, ("11.3", "1.0")),
            (123.4, 35.0, ("123", "35")),
            (12345.0, 999.6, ("12300", "1000")),
            (-0.00001, 0.01, ("0.000", "0.010")),
            (-2.5, 0.4, ("-2.5", "0.4")),
            (-2.5, 0.3, ("-2.50", "0.30")),
        ],
        ids=[
            "one-digit",
            "metres",
            "two-digits-105",
            "one-digit-945",
            "tiny-sd",
            "round-up-950",
            "round-up-to-next-decade",
            "integer-place",
            "hundreds-place",
            "no-negative-zero",
            "negative",
            "negative-two-digits",
        ],
    )
    def test_known_answers(self, value, sd, expected):
        assert round_to_uncertainty(value, sd) == expected

    def test_empty(self):
        """No uncertainty: 3 significant digits; none of 0.0000-style zeros."""
        assert round_to_uncertainty(0.0113, math.nan) == ("0.0113", "")
        assert round_to_uncertainty(0.0113, None) == ("0.0113", "")
        assert round_to_uncertainty(0.0113, 0.0) == ("0.0113", "0")
        assert value_pm(0.0113, 0.0) == "0.0113 ± 0"
        assert value_pm(0.0113, math.nan) == "0.0113"

    @pytest.mark.parametrize("value", [math.nan, math.inf, None, "1.0", True], ids=str)
    def test_not_a_number(self, value):
        assert round_to_uncertainty(value, 0.1) == ("not available", "")

    @pytest.mark.parametrize("sd", [3.2e-7, 0.00049, 0.0123, 0.5, 7.7, 420.0])
    def test_sd_has_one_or_two_digits_and_mean_its_place(self, sd):
        v, u = round_to_uncertainty(1.2345678, sd)
        digits = u.replace(".", "").lstrip("0")
        assert 1 <= len(digits.rstrip("0") or "0") <= 2 or u.endswith("00")
        assert len(v.partition(".")[2]) == len(u.partition(".")[2])
        assert float(v) == pytest.approx(1.2345678, abs=float(u))


class TestFirstPage:
    def test_blocks(self, content):
        first = content.sections[0]
        assert first.key == "at-a-glance"
        kinds = [type(b).__name__ for b in first.blocks]
        assert kinds[:2] == ["Text", "FigureItem"]
        assert first.blocks[0].style == "lead" and first.blocks[1].name == "loop"
        keys = [b.key for b in first.blocks if isinstance(b, Table)]
        assert keys == ["iterations", "files", "next-takes", "paper"]

    def test_lead_names_best_iteration_and_next_file(self, content):
        lead = content.sections[0].blocks[0].text
        assert lead.startswith(
            "forward: best iteration 2, 2.625 → 0.0507 m (98.1 % less), play next: "
            "results/trajectories/forward_iter3.csv; back: best iteration 1, 2.535 → 0.090 m "
            "(96.4 % less), the step to iteration 2 was refused ("
        )
        assert REFUSED_REASON in lead
        assert "play next: results/trajectories/back_iter1_probe_fast.csv" in lead
        assert "forward 1.16 → 0.179 m (84.6 % less, Table 3)" in lead
        assert "19 takes accepted, 1 rejected" in lead

    def test_iteration_table_equals_the_summary_table(self, results, content):
        _, kw = results
        summ = {(r["cast"], r["iteration"]): r for r in _read(kw["summary"])}
        rows = _table(content, "iterations").rows
        measured = [r for r in rows if r[3] != "no take yet"]
        assert [(r[0], r[1]) for r in measured] == [
            ("forward", "0"),
            ("forward", "1"),
            ("forward", "2"),
            ("back", "0"),
            ("back", "1"),
        ]
        assert_rows_equal_summary(measured, summ)
        by = {(r[0], r[1]): r for r in rows}
        assert by[("forward", "2")][3:6] == ("0.0507 ± 0.0020", "98.1 %", "accepted, best so far")
        assert by[("forward", "3")][5:] == ("designed, to play next", "forward_iter3.csv")
        assert by[("back", "2")][5] == f"step refused: {REFUSED_REASON}"
        assert by[("back", "1")][5].endswith("takes still to record (listed below)")

    def test_files_table(self, content):
        rows = {r[0]: r for r in _table(content, "files").rows}
        assert rows["forward"][1:3] == (
            "forward_iter2.csv (iteration 2, 0.0507 ± 0.0020 m)",
            "results/trajectories/forward_iter3.csv",
        )
        assert rows["forward"][3] == "designed from iteration 2 (the best so far)"
        assert rows["back"][2] == "results/trajectories/back_iter1_probe_fast.csv"
        assert REFUSED_REASON in rows["back"][3]

    def test_next_takes_are_the_plan_rows(self, results, content):
        _, kw = results
        plan = _read(kw["plan"])
        cols = ("take", "cast", "iteration", "trajectory", "purpose")
        assert _table(content, "next-takes").rows == tuple(tuple(r[c] for c in cols) for r in plan)
        assert [r["take"] for r in plan] == [
            "back_iter1_probe_fast_2",
            "forward_iter3_1",
            "forward_iter3_2",
            "forward_iter3_probe_slow",
            "forward_iter3_probe_fast",
        ]

    def test_figure_on_pdf_page_one(self, content):
        pages = layout_pages(content)
        images = [ax for ax in pages[0].axes if ax.get_images()]
        assert len(images) == 1  # the loop figure, below the lead sentence

    def test_no_plan(self, results):
        """Without next_trials.csv the file to play is the last designed one without takes."""
        _, kw = results
        content = build_content(**{**kw, "plan": None})
        keys = [b.key for b in content.sections[0].blocks if isinstance(b, Table)]
        assert "next-takes" not in keys
        assert (
            "play next: results/trajectories/forward_iter3.csv"
            in content.sections[0].blocks[0].text
        )


def _summary(cast, k, n, mean, sd, red, status):
    return {
        "cast": cast,
        "iteration": str(k),
        "n": str(n),
        "mean_m": str(mean),
        "sd_m": str(sd),
        "reduction_pct": str(red) if k else "",
        "status": status,
        "trajectory": f"results/trajectories/{cast}_iter{k}.csv",
        "warning": "",
    }


class TestLoopStates:
    def test_empty(self):
        assert loop_states([], [], None, []) == []
        assert loop_states([], [], [], []) == []

    def test_refused_iteration_and_step_back(self, tmp_path):
        """An iteration measured worse is refused (the reason from a later file), not the best."""
        folder = tmp_path / "results" / "trajectories"
        folder.mkdir(parents=True)
        why = "measures 3.0 points above the best so far (0.05 m), more than 1"
        side = {
            "status": "ok",
            "loop": {
                "kind": "step_back",
                "step_fraction": 0.5,
                "why": "iteration 2 measures ...: this file is iteration 1 plus 0.5 of its step",
                "verdicts": [{"iteration": 2, "status": "refused", "why": why}],
            },
        }
        (folder / "c_iter3.json").write_text(json.dumps(side))
        summ = [
            _summary("c", 0, 2, 2.0, 0.01, "", "nominal"),
            _summary("c", 1, 2, 0.05, 0.004, 97.5, "accepted"),
            _summary("c", 2, 2, 0.11, 0.01, 94.5, "refused"),
        ]
        plan = [
            {"take": f"c_iter3_{i}", "cast": "c", "iteration": "3",
             "trajectory": "results/trajectories/c_iter3.csv", "purpose": "repeat"}
            for i in (1, 2)
        ]  # fmt: skip
        (st,) = loop_states(summ, [], plan, [folder / "c_iter3.csv"])
        assert st.best == 1 and st.next_iteration == 3 and st.refused_step is None
        refused = st.iteration(2)
        assert refused.status == "refused" and refused.why == why
        assert st.iteration(3).status == "to play"
        text = answer([st], 6, 0, synthetic=True)
        assert text.startswith(
            "c: best iteration 1, 2.000 → 0.050 m (97.5 % less), play next: "
            "results/trajectories/c_iter3.csv."
        )

    def test_nothing_measured(self, tmp_path):
        plan = [
            {
                "take": "c_iter0_1",
                "cast": "c",
                "iteration": "0",
                "trajectory": "results/trajectories/c_iter0.csv",
                "purpose": "repeat",
            }
        ]
        (st,) = loop_states([], [], plan, [])
        assert st.best is None and st.next_file == "results/trajectories/c_iter0.csv"
        assert answer([st], 0, 0, False).startswith(
            "c: no take measured yet, play next: results/trajectories/c_iter0.csv."
        )

    def test_best_is_the_commanded_cast(self):
        summ = [
            _summary("c", 0, 2, 2.0, 0.01, "", "nominal"),
            _summary("c", 1, 2, 2.5, 0.1, -25, "refused"),
        ]
        (st,) = loop_states(summ, [], [], [])
        assert st.best == 0 and st.next_file == ""
        assert answer([st], 4, 0, False).startswith(
            "c: best so far the commanded cast (iteration 0), 2.000 m, nothing left to record."
        )


class TestLoopDesign:
    def test_loop_table(self, content):
        rows = {r[0]: r for r in _table(content, "loop-forward").rows}
        cols = _table(content, "loop-forward").columns
        assert cols == ("iteration", "file", "update", "kind", "from", "peak correction", "why")
        assert rows["0"][3:6] == (
            "commanded cast",
            "the cast preset 'forward'",
            "no correction (the commanded cast)",
        )
        assert rows["2"][2:6] == ("twin", "design", "iteration 1", "80.2°, 357°/s")
        back = {r[0]: r for r in _table(content, "loop-back").rows}
        assert back["2"][3:] == ("refused", "none (no file)", "none (no file)", REFUSED_REASON)

    def test_twin_calibration_and_its_fit(self, content):
        (row,) = _table(content, "twin-forward").rows  # the same twin in files 1-3: one row
        assert row == (
            "1-3",
            "1.014, 1.011, 1.012, 1.000",
            "1.028",
            "0.0690 → 0.0429",
            "4 (57 evaluations)",
            "1.791 (1.780)",
            "0.600, 0.200",
        )
        design = {r[0]: r for r in _table(content, "design-forward").rows}
        assert design["1"][5] == "none (the first design: no takes of a shaped file yet)"
        assert design["2"][5] == (
            "repeat: 0.0204 / 0.0206; probe slow: 0.0304 / 0.0306; probe fast: 0.0404 / 0.0406"
        )

    def test_files_and_sidecars(self, content):
        files = {r[0]: r for r in _table(content, "files-forward").rows}
        assert files["1"][1:] == (
            "forward_iter1.csv",
            "801 rows at 1000 Hz to 0.800 s",
            "slow × 1.1, fast × 0.9",
            "passed",
        )
        back = {r[0]: r for r in _table(content, "files-back").rows}
        assert back["2"][2:] == ("no file (step refused)", "no probes", "not made")
        links = [b for b in content.sections[2].blocks if isinstance(b, Links)]
        assert [i.label for i in links[0].items] == [f"forward_iter{k}.json" for k in range(4)]
        assert all(i.data and json.loads(i.data) for link in links for i in link.items)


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
            "budget",
            "montecarlo",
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
        assert len(figs) == N_FIGURES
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
        assert "from −20 to +20 %" in fig.caption
        assert "twin update, 3 iterations keeps ≥ 65 %" in fig.caption
        sens, cost = (b for b in blocks if isinstance(b, Table))
        assert sens.columns == ("method", "−20 %", "−10 %", "0 %", "+10 %", "+20 %")
        assert sens.rows[0] == (
            "twin update, 3 iterations",
            "65 % less",
            "82 % less",
            "87 % less",
            "83 % less",
            "68 % less",
        )
        assert [r[0] for r in sens.rows] == ["twin update, 3 iterations", "ZV shaper"]
        assert cost.rows[1] == ("ZV shaper", "20.10", "0.601", "0.270", "7.2", "95")

    @pytest.mark.parametrize(
        ("name", "label"),
        [
            ("paper_1", "paper's update, 1 iteration"),
            ("paper_n", "paper's update, 3 iterations"),
            ("robust_n", "robust design + ILC, 3 iterations"),
            ("twin_1", "twin update, 1 iteration"),
            ("twin_n", "twin update, 3 iterations"),
            ("zv", "ZV shaper"),
            ("zvd", "ZVD shaper"),
            ("ei", "EI shaper"),
            ("new_method", "new_method"),
        ],
    )
    def test_robustness_labels(self, name, label):
        assert robustness_label(name, 3) == label

    def test_robustness_figure_in_words_and_axes_fit(self):
        """The legend names the methods in words; no y axis below 0 when no data is."""
        from flycast_analysis.studies import RobustnessStudy

        def study(reductions):
            return RobustnessStudy(
                omega_error_pct=(-10.0, 0.0, 10.0),
                zeta_scales=(),
                baseline_m={},
                methods={m: {"reduction": r} for m, r in reductions.items()},
                cast_cost={},
                identified={},
                notes=[],
                settings={"n": 3},
            )

        fig = robustness_sensitivity(study({"twin_n": [0.80, 0.97, 0.9], "zv": [0.6, 0.9, None]}))
        ax = fig.axes[0]
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        assert labels[:2] == ["twin update, 3 iterations", "ZV shaper"]
        assert not any("_" in t for t in labels)
        lo, hi = ax.get_ylim()
        assert 50 < lo < 60 and 97 < hi <= 101
        fig = robustness_sensitivity(study({"paper_1": [-0.3, 0.5, 0.2]}))
        lo, hi = fig.axes[0].get_ylim()
        assert -40 < lo < -30 and 50 < hi < 60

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
        argv = ["shape", "--simulate", "--cast", "forward", "--iteration", "1", "-o", str(out)]
        assert main(argv) == 0
        meta = json.loads(out.with_suffix(".json").read_text())
        sim = meta["simulated"]
        text = playback_summary(meta)
        assert f"{sim['nominal_peak_to_peak_m']:.3f} → {sim['file_peak_to_peak_m']:.3f} m" in text


class TestFlagColumns:
    def test_warning_and_flag_columns_shown(self, tmp_path):
        kw = make_results(tmp_path, flag_columns=True)
        content = build_content(**kw)
        flagged = {r[0]: r for r in _table(content, "flagged").rows}
        assert flagged[REJECTED_TAKE][2] == f"{REJECTED_ERROR}; tip marker guessed"
        assert flagged["back_iter1_2"] == ("back_iter1_2", "flagged", "tip = farthest marker")

    def test_flagged_and_unidentified(self, content):
        flagged = {r[0]: r for r in _table(content, "flagged").rows}
        assert flagged[REJECTED_TAKE][1:] == ("rejected", REJECTED_ERROR)
        assert flagged["back_iter0_2"] == ("back_iter0_2", "flagged", "tip occluded for 3 frames")
        assert flagged[UNIDENTIFIED_TAKE][1] == "not identified"
        takes = {r[0]: r for r in _table(content, "trials").rows}
        assert takes[UNIDENTIFIED_TAKE][5:7] == ("not identified", "not identified")
        assert takes["forward_iter0_1"][4:7] == ("2.6100", "11.300 ± 0.012", "0.0105 ± 0.0008")
        assert REJECTED_TAKE not in takes and len(takes) == 19


class TestBuildContent:
    def test_sections(self, content):
        keys = [s.key for s in content.sections]
        assert keys == ["at-a-glance", "trials", "trajectories", "studies", "provenance"]
        assert content.sections[-1].appendix

    def test_one_length_unit(self, content):
        """Metres throughout: no table column or figure caption speaks of millimetres."""
        for tab in _tables(content):
            assert not any("[mm]" in c for c in tab.columns), tab.title
        figs = [b for s in content.sections[:3] for b in s.blocks if isinstance(b, FigureItem)]
        assert not any(" mm" in f.caption or "[mm]" in f.alt for f in figs)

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
        ((name, error),) = failed.rows
        assert name == "rebound" and error.startswith("flycast study rebound: error: shaping.beta")
        assert any(
            isinstance(b, Text) and "Missing study results: absent" in b.text for b in studies
        )

    def test_studies_off(self, results):
        _, kw = results
        content = build_content(**{**kw, "studies": []})
        assert "switched off" in content.sections[3].blocks[0].text


class TestWriteReport:
    def test_html_self_contained(self, results, content):
        text = render_html(content)
        srcs = re.findall(r'<img src="([^"]+)" alt="([^"]+)"', text)
        assert len(srcs) == N_FIGURES
        assert all(s.startswith("data:image/png;base64,") for s, _ in srcs)
        assert "<script" not in text and "<link" not in text
        assert "https://" not in text and "http://" not in text
        assert "back_iter1_probe_fast.csv: line 1: not a Motive CSV &lt;export&gt;" in text

    def test_every_link_is_embedded(self, results, content):
        """Each href is an anchor of the page or a data: URI holding the linked file's bytes."""
        _, kw = results
        text = render_html(content)
        ids = set(re.findall(r'id="([^"]+)"', text))
        links = re.findall(r'<a href="([^"]+)"(?: download="([^"]+)")?', text)
        data = {}
        for href, name in links:
            href = html_lib.unescape(href)
            if href.startswith("#"):
                assert href[1:] in ids, href
                continue
            assert href.startswith("data:") and name, href[:60]
            data[name] = base64.b64decode(href.split(",", 1)[1])
        for key in ("peak_to_peak", "summary", "rejected", "plan"):
            path = Path(kw[key])
            assert data[path.name] == path.read_bytes(), path.name
        side = Path(kw["trajectories"][0]).with_suffix(".json")
        assert data[side.name] == side.read_bytes()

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
        assert 5 <= len(pages) <= 20

    def test_cli(self, results, tmp_path):
        _, kw = results
        rc = main(
            [
                "pipeline",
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
                "--plan",
                str(kw["plan"]),
                "--html",
                str(tmp_path / "c.html"),
                "--pdf",
                str(tmp_path / "c.pdf"),
            ]
        )
        assert rc == 0
        text = (tmp_path / "c.html").read_text()
        assert "switched off" in text and "No robot file was made" in text
        assert "forward_iter3_probe_fast" in text  # the takes to record next

    def test_no_takes(self, tmp_path):
        empty = {}
        for name in ("p", "s", "r", "n"):
            empty[name] = tmp_path / f"{name}.csv"
            empty[name].write_text(
                "trial\n" if name != "n" else "take,cast,iteration,trajectory,purpose\n"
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
            peak_to_peak=empty["p"],
            summary=empty["s"],
            rejected=empty["r"],
            plan=empty["n"],
        )
        text = (tmp_path / "e.html").read_text()
        assert "No accepted take" in text and "No cast has a loop" in text
        for tab in _tables(content):
            assert not any(is_placeholder(c) for r in tab.rows for c in r), tab.title


class TestSnakemakeReportCaptions:
    """workflow/report/figure.rst has a caption for every figure name the report writes."""

    def test_every_study_view_has_a_caption(self):
        from pathlib import Path

        rst = (Path(__file__).parents[2] / "workflow" / "report" / "figure.rst").read_text()
        for name in STUDY_VIEWS:
            assert f'"study-{name}":' in rst, name
        assert '"loop":' in rst and '"modal":' in rst
        assert '"cast-"' in rst and '"trajectory-"' in rst

    def test_figure_files(self, content, tmp_path):
        from flycast_analysis.report import write_figures

        paths = write_figures(content, tmp_path / "figures")
        names = [p.name for p in paths]
        assert names[:4] == [
            "01-loop.png",
            "02-cast-forward.png",
            "03-cast-back.png",
            "04-modal.png",
        ]
        assert names[4:6] == ["05-trajectory-forward.png", "06-trajectory-back.png"]
        assert "12-study-robustness.png" in names and len(names) == N_FIGURES
        assert all(p.read_bytes().startswith(b"\x89PNG") for p in paths)
