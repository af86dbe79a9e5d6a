"""Tests of flycast_analysis.report's tables: one row per take, per cast and iteration, the plan.

The plan of the next takes (:func:`next_takes`) is tested against a
:class:`~flycast_analysis.run.RunPlan` of a raw folder and trials sheet made
in a temp folder, with the loop's files (their sidecars) where the workflow
puts them (``results/trajectories``, project-relative: the tests run there).
"""

from __future__ import annotations

import csv
import json
import math

import pytest

from flycast_analysis.cli import main
from flycast_analysis.config import load_config
from flycast_analysis.iteration import PLAN_COLUMNS, trajectory_path
from flycast_analysis.report import (
    build_tables,
    excluded_takes,
    format_value,
    next_takes,
    write_tables,
)
from flycast_analysis.report._tables import PEAK_TO_PEAK_COLUMNS, SUMMARY_COLUMNS
from flycast_analysis.run import RunPlan, take_metadata

SHEET_HEADER = "trial\tcast\titeration\tpurpose\ttip_marker\n"
PROBES4 = ("1", "2", "probe_slow", "probe_fast")


def _ok(trial, p2p, f_d=3.0, zeta=0.05, rsp=0.6, **extra):
    return {
        "trial": trial,
        "peak_to_peak_m": p2p,
        "f_d_hz": f_d,
        "zeta": zeta,
        "rsp_time_s": rsp,
        "tip_marker": "Rod:Tip",
        "handle": "Rod:J0",
        **extra,
    }


def _metas(records, sheet=None):
    return {r["trial"]: take_metadata(r["trial"], sheet or {}) for r in records}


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


def _project(tmp_path, takes, sheet_rows=(), **workflow):
    """A project folder with raw takes (empty files) and a sheet; its config and plan."""
    raw = tmp_path / "data" / "raw"
    raw.mkdir(parents=True)
    for t in takes:
        # each its own content: two names of one content count as one take
        (raw / f"{t}.csv").write_text(f"Format Version,1.25,Take Name,{t}\n")
    sheet = tmp_path / "config" / "trials.tsv"
    sheet.parent.mkdir()
    sheet.write_text(SHEET_HEADER + "".join("\t".join(r) + "\n" for r in sheet_rows))
    cfg = load_config()
    # the casts the takes name (the sheet's takes are forward ones), as a lab's config would
    named = sorted({t.split("_")[0] for t in takes} & {"forward", "back"})
    workflow.setdefault("casts", named or ["forward"])
    cfg["workflow"] = {
        **cfg["workflow"],
        "raw_dir": str(raw),
        "trials_sheet": str(sheet),
        **workflow,
    }
    return cfg, RunPlan(cfg)


def _takes(cast, k):
    return [f"{cast}_iter{k}_{label}" for label in PROBES4]


def _sidecar(tmp_path, cast, k, side):
    p = tmp_path / trajectory_path(cast, k)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.with_suffix(".json").write_text(json.dumps(side))
    return p


class TestBuildTables:
    def test_empty(self):
        assert build_tables([], {}, worse_by_points=1.0) == ([], [], [])

    def test_values_reduction_and_verdicts(self):
        """Means over the repeats only; reduction from the unrounded values; verdicts."""
        recs = [
            _ok("forward_iter0_1", 0.030),
            _ok("forward_iter0_2", 0.034),
            _ok("forward_iter0_probe_slow", 0.5),  # a probe: a row, not in the means
            _ok("forward_iter1_1", 0.010),
            _ok("forward_iter1_2", 0.0125),
            _ok("forward_iter2_1", 0.02),  # 27 points of iteration 0 above the best: refused
            _ok("back_iter0_1", 0.02),
            {"trial": "forward_iter0_3", "status": "rejected", "error": "bad take\n"},
        ]
        peak, summary, rejected = build_tables(recs, _metas(recs), worse_by_points=1.0)
        assert [r["trial"] for r in peak] == [
            "back_iter0_1",
            "forward_iter0_1",
            "forward_iter0_2",
            "forward_iter0_probe_slow",
            "forward_iter1_1",
            "forward_iter1_2",
            "forward_iter2_1",
        ]
        assert peak[3]["purpose"] == "probe_slow" and peak[4]["condition"] == "after"
        assert rejected == [{"trial": "forward_iter0_3", "error": "bad take"}]
        rows = {(r["cast"], r["iteration"]): r for r in summary}
        f0, f1, f2 = rows[("forward", 0)], rows[("forward", 1)], rows[("forward", 2)]
        assert f0["n"] == 2 and f0["mean_m"] == pytest.approx(0.032)
        assert f0["sd_m"] == pytest.approx(math.sqrt(2 * 0.002**2))
        assert f1["mean_m"] == pytest.approx(0.01125)
        assert f1["reduction_pct"] == pytest.approx(100 * (1 - 0.01125 / 0.032))
        assert math.isnan(f0["reduction_pct"])
        assert math.isnan(rows[("back", 0)]["sd_m"])  # n = 1
        assert (f0["status"], f1["status"], f2["status"]) == ("nominal", "accepted", "refused")
        assert f2["trajectory"] == "results/trajectories/forward_iter2.csv"

    def test_excluded_by_the_loop(self):
        recs = [_ok("forward_iter0_1", 0.03), _ok("forward_iter0_2", 0.04)]
        why = "forward_iter0_2: its handle does not follow its file"
        peak, summary, rejected = build_tables(
            recs, _metas(recs), worse_by_points=1.0, excluded={"forward_iter0_2": why}
        )
        assert [r["trial"] for r in peak] == ["forward_iter0_1"]
        assert rejected == [{"trial": "forward_iter0_2", "error": why}]
        assert summary[0]["n"] == 1

    def test_takes_disagree_on_markers(self):
        recs = [_ok("forward_iter0_1", 0.03), _ok("forward_iter0_2", 0.04, tip_marker="Tip2")]
        _, summary, _ = build_tables(recs, _metas(recs), worse_by_points=1.0)
        assert summary[0]["warning"].startswith("takes disagree on the markers: ")

    def test_unplaced_take_is_left_out(self):
        """A take without metadata (the plan refused it) is in no table."""
        peak, summary, rejected = build_tables([_ok("x", 0.01)], {}, worse_by_points=1.0)
        assert (peak, summary, rejected) == ([], [], [])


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


class TestExcludedTakes:
    def test_empty(self, tmp_path):
        assert excluded_takes([]) == {}
        assert excluded_takes([tmp_path / "nothing_iter1.csv"]) == {}

    def test_from_sidecars(self, tmp_path):
        p = _sidecar(tmp_path, "c", 2, {"loop": {"takes_excluded": {"c_iter1_2": "why"}}})
        assert excluded_takes([p]) == {"c_iter1_2": "why"}


class TestNextTakes:
    def test_first_takes_of_a_cast(self, tmp_path, monkeypatch):
        """Iteration 0 recorded: the next rows are iteration 1's repeats and probes."""
        monkeypatch.chdir(tmp_path)
        _, plan = _project(tmp_path, _takes("forward", 0))
        assert plan.casts["forward"].next_iteration == 1
        rows = next_takes(plan, plan.trials)
        assert [r["take"] for r in rows] == _takes("forward", 1)
        assert rows[0] == {
            "take": "forward_iter1_1",
            "cast": "forward",
            "iteration": 1,
            "trajectory": "results/trajectories/forward_iter1.csv",
            "purpose": "repeat",
        }
        assert rows[3]["trajectory"] == "results/trajectories/forward_iter1_probe_fast.csv"

    def test_rejected_take_is_replaced_after_a_refused_step(self, tmp_path, monkeypatch):
        """Iteration 1's step was refused for want of iteration 0's fast probe: replace it."""
        monkeypatch.chdir(tmp_path)
        _, plan = _project(tmp_path, _takes("forward", 0))
        _sidecar(tmp_path, "forward", 0, {"status": "ok"})
        _sidecar(tmp_path, "forward", 1, {"status": "refused", "refused": "no fast probe"})
        accepted = [t for t in plan.trials if t != "forward_iter0_probe_fast"]
        rows = next_takes(plan, accepted)
        assert rows == [
            {
                "take": "forward_iter0_probe_fast_2",
                "cast": "forward",
                "iteration": 0,
                "trajectory": "results/trajectories/forward_iter0_probe_fast.csv",
                "purpose": "probe_fast",
            }
        ]

    def test_rejected_repeat_in_the_current_iteration(self, tmp_path, monkeypatch):
        """An iteration whose repeat was rejected still needs one: the next free name."""
        monkeypatch.chdir(tmp_path)
        takes = [*_takes("back", 0), "back_iter1_1", "back_iter1_2"]
        _, plan = _project(tmp_path, takes)
        assert plan.casts["back"].next_iteration == 1
        rows = next_takes(plan, [t for t in plan.trials if t != "back_iter1_2"])
        assert [r["take"] for r in rows] == [
            "back_iter1_3",
            "back_iter1_probe_slow",
            "back_iter1_probe_fast",
        ]

    def test_sheet_named_takes_count(self, tmp_path, monkeypatch):
        """Takes the sheet places (any name) count for their iteration like plan-named ones."""
        monkeypatch.chdir(tmp_path)
        sheet = [
            ("take07", "forward", "0", "repeat", "Rod:Tip"),
            ("take08", "forward", "0", "repeat", "Rod:Tip"),
            ("take09", "forward", "0", "probe_slow", "Rod:Tip"),
            ("take10", "forward", "0", "probe_fast", "Rod:Tip"),
        ]
        _, plan = _project(tmp_path, [r[0] for r in sheet], sheet)
        assert plan.meta["take07"].iteration == 0 and plan.meta["take07"].source == "sheet"
        # the sheet's names are not the plan's: iteration 0 is not complete by name
        assert plan.casts["forward"].next_iteration == 0
        rows = next_takes(plan, plan.trials)
        assert [r["take"] for r in rows] == _takes("forward", 0)

    def test_take_ahead_of_the_loop_is_refused(self, tmp_path, monkeypatch):
        monkeypatch.chdir(tmp_path)
        _, plan = _project(tmp_path, [*_takes("forward", 0), "forward_iter3_1"])
        assert "forward_iter3_1" not in plan.trials
        assert any(
            e == "forward_iter3_1" and "loop is at iteration 1" in r for e, r in plan.refused
        )
        assert [r["take"] for r in next_takes(plan, plan.trials)] == _takes("forward", 1)

    def test_no_shaping_no_rows(self, tmp_path, monkeypatch):
        monkeypatch.chdir(tmp_path)
        _, plan = _project(tmp_path, _takes("forward", 0), shaping=False)
        assert next_takes(plan, plan.trials) == []


class TestWriteTables:
    def test_files_and_determinism(self, tmp_path, monkeypatch):
        monkeypatch.chdir(tmp_path)
        cfg, _ = _project(tmp_path, [*_takes("forward", 0), "junk"])
        recs = [_ok(t, 0.03 + 0.001 * i) for i, t in enumerate(_takes("forward", 0))]
        recs.append({"trial": "forward_iter0_2", "status": "rejected", "error": "x"})
        recs = recs[:1] + recs[2:]  # forward_iter0_2 is rejected
        paths = _write_jsons(tmp_path, recs)
        outs = [tmp_path / n for n in ("p.csv", "s.csv", "r.csv", "n.csv")]
        kw = dict(
            cfg=cfg,
            loop_files=[],
            peak_to_peak=outs[0],
            summary=outs[1],
            rejected=outs[2],
            plan_out=outs[3],
            refused=[("junk", "junk: not named as the plan names takes")],
        )
        counts = write_tables(paths[::-1], **kw)
        assert counts == (3, 2, 4)
        first = [p.read_bytes() for p in outs]
        write_tables(paths, **kw)
        assert [p.read_bytes() for p in outs] == first
        assert first[0].decode().splitlines()[0] == ",".join(PEAK_TO_PEAK_COLUMNS)
        assert first[1].decode().splitlines()[0] == ",".join(SUMMARY_COLUMNS)
        assert first[3].decode().splitlines()[0] == ",".join(PLAN_COLUMNS)
        summ = _read(outs[1])
        assert [(r["cast"], r["iteration"], r["n"], r["status"]) for r in summ] == [
            ("forward", "0", "1", "nominal")
        ]
        assert summ[0]["reduction_pct"] == ""
        assert _read(outs[2]) == [
            {"trial": "forward_iter0_2", "error": "x"},
            {"trial": "junk", "error": "junk: not named as the plan names takes"},
        ]
        # iteration 0 is complete by name and its file's step was not refused (one repeat
        # is enough for the twin): the loop goes on to iteration 1
        assert [r["take"] for r in _read(outs[3])] == _takes("forward", 1)

    def test_cli(self, tmp_path, monkeypatch, capsys):
        monkeypatch.chdir(tmp_path)
        takes = ["take07", *_takes("forward", 0)[1:]]
        sheet = [("take07", "back", "0", "repeat", "Rod:Tip")]
        cfg, _ = _project(tmp_path, takes, sheet)
        config = tmp_path / "config.yaml"
        config.write_text(
            f"workflow:\n  raw_dir: {cfg['workflow']['raw_dir']}\n"
            f"  trials_sheet: {cfg['workflow']['trials_sheet']}\n"
        )
        paths = _write_jsons(tmp_path, [_ok(t, 0.03) for t in takes])
        rc = main(
            [
                "pipeline",
                "tables",
                "--config",
                str(config),
                "--analyses",
                *map(str, paths),
                "--peak-to-peak",
                str(tmp_path / "p.csv"),
                "--summary",
                str(tmp_path / "s.csv"),
                "--rejected",
                str(tmp_path / "r.csv"),
                "--plan",
                str(tmp_path / "n.csv"),
            ]
        )
        assert rc == 0
        peak = {r["trial"]: r for r in _read(tmp_path / "p.csv")}
        assert peak["take07"]["cast"] == "back" and peak["take07"]["iteration"] == "0"
        out = capsys.readouterr().out
        assert "4 accepted, 0 rejected" in out and "takes to record next" in out

    def test_cli_bad_json(self, tmp_path, monkeypatch, capsys):
        monkeypatch.chdir(tmp_path)
        _project(tmp_path, [])
        bad = tmp_path / "x.json"
        bad.write_text("{")
        rc = main(
            [
                "pipeline",
                "tables",
                "--analyses",
                str(bad),
                "--peak-to-peak",
                str(tmp_path / "p.csv"),
                "--summary",
                str(tmp_path / "s.csv"),
                "--rejected",
                str(tmp_path / "r.csv"),
                "--plan",
                str(tmp_path / "n.csv"),
            ]
        )
        assert rc == 1
        assert "x.json: line 1: not valid JSON" in capsys.readouterr().err
