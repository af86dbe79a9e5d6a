"""Tests of flycast_analysis.report: trial metadata and the result tables."""

from __future__ import annotations

import csv
import json
import math

import pytest

from flycast_analysis.cli import main
from flycast_analysis.errors import ConfigError
from flycast_analysis.report import (
    build_tables,
    format_value,
    parse_trial_name,
    read_trials_sheet,
    trial_metadata,
    write_tables,
)

HEADER = "trial\tcast\tcondition\titeration\ttip_marker\thandle_markers\ttrajectory\n"


def _ok(trial, p2p, f_d=3.0, zeta=0.05, rsp=0.6):
    return {"trial": trial, "peak_to_peak_m": p2p, "f_d_hz": f_d, "zeta": zeta, "rsp_time_s": rsp}


def _write_jsons(tmp_path, records):
    paths = []
    for rec in records:
        p = tmp_path / f"{rec['trial']}.json"
        p.write_text(json.dumps(rec))
        paths.append(p)
    return paths


def _read(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


class TestParseTrialName:
    @pytest.mark.parametrize(
        ("name", "expected"),
        [
            ("forward_before_1", ("forward", "before", "1")),
            ("back_after_take_07", ("back", "after", "take_07")),
            ("table1_before_1", None),
            ("forward_during_1", None),
            ("take07", None),
            ("", None),
        ],
        ids=["forward", "underscores-in-name", "unknown-cast", "bad-condition", "plain", "empty"],
    )
    def test_cases(self, name, expected):
        assert parse_trial_name(name) == expected


class TestReadTrialsSheet:
    def test_empty(self, tmp_path):
        assert read_trials_sheet(None) == {}
        assert read_trials_sheet(tmp_path / "missing.tsv") == {}
        p = tmp_path / "t.tsv"
        p.write_text(HEADER + "# only a comment\n")
        assert read_trials_sheet(p) == {}

    def test_rows_keep_non_empty_cells(self, tmp_path):
        p = tmp_path / "t.tsv"
        p.write_text(HEADER + "take07\tforward\tafter\t2\t\tRod:J0, Rod:J1\t\n")
        assert read_trials_sheet(p) == {
            "take07": {
                "trial": "take07",
                "cast": "forward",
                "condition": "after",
                "iteration": "2",
                "handle_markers": "Rod:J0, Rod:J1",
            }
        }

    @pytest.mark.parametrize(
        ("text", "match"),
        [
            ("trial\tcolour\nx\tred\n", r"line 1: unknown column 'colour'"),
            ("cast\nforward\n", r"needs a 'trial' column"),
            (HEADER + "a b\tforward\n", r"line 2, column 'trial': bad trial name 'a b'"),
            (HEADER + "a\tforward\tduring\n", r"line 2, column 'condition'.*'during'"),
            (HEADER + "a\tforward\tafter\t-1\n", r"line 2, column 'iteration'.*'-1'"),
            (HEADER + "a\n" + "a\n", r"line 3, column 'trial': 'a' is listed twice"),
            (HEADER + "a\t\t\t\t\tRod:J0\n", r"column 'handle_markers': needs two names"),
        ],
        ids=[
            "unknown-column",
            "no-trial",
            "bad-name",
            "bad-condition",
            "bad-iteration",
            "duplicate",
            "one-handle-marker",
        ],
    )
    def test_exceptions(self, tmp_path, text, match):
        p = tmp_path / "t.tsv"
        p.write_text(text)
        with pytest.raises(ConfigError, match=match):
            read_trials_sheet(p)


class TestTrialMetadata:
    def test_sheet_over_name_over_defaults(self, tmp_path):
        p = tmp_path / "t.tsv"
        p.write_text(HEADER + "forward_before_1\tback\t\t\tTip2\n")
        sheet = read_trials_sheet(p)
        m = trial_metadata("forward_before_1", sheet)
        assert (m.cast, m.condition, m.iteration, m.tip_marker, m.source) == (
            "back",
            "before",
            0,
            "Tip2",
            "sheet",
        )
        m = trial_metadata("back_after_x", sheet)
        assert (m.cast, m.condition, m.iteration, m.source) == ("back", "after", 1, "name")
        m = trial_metadata("take07", sheet)
        assert (m.cast, m.condition, m.iteration, m.source) == ("unknown", "before", 0, "default")
        assert m.tip_marker is None and m.handle_markers is None and m.trajectory is None


class TestBuildTables:
    def test_empty(self):
        assert build_tables([], {}) == ([], [], [])

    def test_values_and_reduction_from_raw_values(self):
        recs = [
            _ok("forward_before_1", 0.030),
            _ok("forward_before_2", 0.034),
            _ok("forward_after_1", 0.010),
            _ok("forward_after_2", 0.0125),
            _ok("back_before_1", 0.02),
            {"trial": "forward_before_3", "status": "rejected", "error": "bad take\n"},
        ]
        metas = {r["trial"]: trial_metadata(r["trial"], {}) for r in recs}
        peak, summary, rejected = build_tables(recs, metas)
        assert [r["trial"] for r in peak] == [
            "back_before_1",
            "forward_before_1",
            "forward_before_2",
            "forward_after_1",
            "forward_after_2",
        ]
        assert peak[3]["iteration"] == 1 and peak[1]["iteration"] == 0
        assert rejected == [{"trial": "forward_before_3", "error": "bad take"}]
        rows = {(r["cast"], r["condition"]): r for r in summary}
        fb, fa = rows[("forward", "before")], rows[("forward", "after")]
        assert fb["n"] == 2 and fb["mean_m"] == pytest.approx(0.032)
        assert fb["sd_m"] == pytest.approx(math.sqrt(2 * 0.002**2))
        assert fa["mean_m"] == pytest.approx(0.01125)
        assert fa["reduction_pct"] == pytest.approx(100 * (1 - 0.01125 / 0.032))
        assert math.isnan(fb["reduction_pct"])
        assert math.isnan(rows[("back", "before")]["sd_m"])  # n = 1

    def test_unknown_metadata_falls_back_to_name(self):
        peak, _, _ = build_tables([_ok("back_after_9", 0.01)], {})
        assert (peak[0]["cast"], peak[0]["condition"]) == ("back", "after")


class TestFormatValue:
    @pytest.mark.parametrize(
        ("value", "text"),
        [
            (None, ""),
            (math.nan, ""),
            (0.1, "0.1"),
            (1 / 3, "0.333333333"),
            (3, "3"),
            (math.inf, "inf"),
            ("a", "a"),
        ],
        ids=["none", "nan", "short", "long", "int", "inf", "str"],
    )
    def test_cases(self, value, text):
        assert format_value(value) == text


class TestWriteTables:
    def test_files_and_determinism(self, tmp_path):
        recs = [
            _ok("forward_before_1", 0.03),
            _ok("forward_after_1", 0.01),
            {"trial": "junk", "status": "rejected", "error": "flycast analyze: error: x"},
        ]
        paths = _write_jsons(tmp_path, recs)
        outs = [tmp_path / n for n in ("p.csv", "s.csv", "r.csv")]
        counts = write_tables(
            paths[::-1], sheet=None, peak_to_peak=outs[0], summary=outs[1], rejected=outs[2]
        )
        assert counts == (2, 1)
        first = [p.read_bytes() for p in outs]
        write_tables(paths, sheet=None, peak_to_peak=outs[0], summary=outs[1], rejected=outs[2])
        assert [p.read_bytes() for p in outs] == first
        assert first[0].decode().splitlines()[0] == (
            "trial,cast,condition,iteration,peak_to_peak_m,f_d_hz,zeta,rsp_time_s,tip_marker,warnings"
        )
        summ = _read(outs[1])
        assert summ[1]["condition"] == "after"
        assert float(summ[1]["reduction_pct"]) == pytest.approx(100 * (1 - 0.01 / 0.03))
        assert summ[0]["reduction_pct"] == ""
        assert _read(outs[2]) == [{"trial": "junk", "error": "flycast analyze: error: x"}]

    def test_cli(self, tmp_path, capsys):
        paths = _write_jsons(tmp_path, [_ok("forward_before_1", 0.03)])
        sheet = tmp_path / "t.tsv"
        sheet.write_text(HEADER + "forward_before_1\tback\n")
        rc = main(
            [
                "tables",
                "--analyses",
                *map(str, paths),
                "--sheet",
                str(sheet),
                "--peak-to-peak",
                str(tmp_path / "p.csv"),
                "--summary",
                str(tmp_path / "s.csv"),
                "--rejected",
                str(tmp_path / "r.csv"),
            ]
        )
        assert rc == 0
        assert _read(tmp_path / "p.csv")[0]["cast"] == "back"
        assert "1 accepted, 0 rejected" in capsys.readouterr().out

    def test_cli_bad_json(self, tmp_path, capsys):
        bad = tmp_path / "x.json"
        bad.write_text("{")
        rc = main(
            [
                "tables",
                "--analyses",
                str(bad),
                "--peak-to-peak",
                str(tmp_path / "p.csv"),
                "--summary",
                str(tmp_path / "s.csv"),
                "--rejected",
                str(tmp_path / "r.csv"),
            ]
        )
        assert rc == 1
        assert "x.json: line 1: not valid JSON" in capsys.readouterr().err
