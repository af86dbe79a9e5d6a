"""``flycast analyze-batch`` and workflow.analyze_batch: the per-trial results of single jobs."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
import yaml
from test_workflow import REPO, _copy_repo, job_counts, snakemake

from flycast_analysis.cli import main
from flycast_analysis.config import load_config
from flycast_analysis.studies import make_trial


@pytest.fixture(scope="module")
def takes(tmp_path_factory):
    """Two good synthetic takes, a truncated one and a missing one."""
    d = tmp_path_factory.mktemp("takes")
    cfg = load_config()
    for k in (1, 2):
        make_trial(cfg, cast="forward", condition="before", seed=k, out_path=d / f"fb_{k}.csv")
    lines = (d / "fb_1.csv").read_text().splitlines()
    (d / "fb_bad.csv").write_text("\n".join(lines[:12]) + "\n1,2,3\n")
    return d, [d / "fb_1.csv", d / "fb_bad.csv", d / "fb_2.csv", d / "fb_missing.csv"]


def test_batch_results_equal_single_runs(takes, tmp_path, capsys):
    _, files = takes
    assert (
        main(
            [
                "analyze-batch",
                *map(str, files),
                "--out-dir",
                str(tmp_path / "a"),
                "--track-dir",
                str(tmp_path / "t"),
            ]
        )
        == 0
    )
    assert "2 analysed, 2 rejected" in capsys.readouterr().out
    for take in files:
        trial = take.stem
        single_json, single_track = tmp_path / f"{trial}.json", tmp_path / f"{trial}.parquet"
        code = main(["analyze", str(take), "--json", str(single_json),
                     "--track-out", str(single_track)])  # fmt: skip
        err = capsys.readouterr().err
        got = json.loads((tmp_path / "a" / f"{trial}.json").read_text())
        if code == 0:  # the same bytes as flycast analyze writes
            assert (tmp_path / "a" / f"{trial}.json").read_bytes() == single_json.read_bytes()
            assert (tmp_path / "t" / f"{trial}.parquet").read_bytes() == single_track.read_bytes()
        else:  # the record flycast reject writes: the error line flycast analyze prints
            assert trial in ("fb_bad", "fb_missing")
            line = err.strip().splitlines()[-1]
            assert got == {"trial": trial, "status": "rejected", "error": line}
            assert (tmp_path / "t" / f"{trial}.parquet").exists()
    bad = json.loads((tmp_path / "a" / "fb_bad.json").read_text())["error"]
    assert "fb_bad.csv: line 13" in bad


def test_sheet_marker_names_apply_per_trial(takes, tmp_path, capsys):
    _, files = takes
    sheet = tmp_path / "trials.tsv"
    sheet.write_text("trial\ttip_marker\nfb_2\tRod:NoSuchTip\n")
    main(["analyze-batch", str(files[0]), str(files[2]), "--sheet", str(sheet),
          "--out-dir", str(tmp_path / "a"), "--track-dir", str(tmp_path / "t")])  # fmt: skip
    capsys.readouterr()
    assert "status" not in json.loads((tmp_path / "a" / "fb_1.json").read_text())
    rec = json.loads((tmp_path / "a" / "fb_2.json").read_text())
    assert rec["status"] == "rejected" and "Rod:NoSuchTip" in rec["error"]


def test_workflow_batches_by_kind(tmp_path):
    """Default config with analyze_batch 4: 6 "before" and 6 "after" trials in 2 + 2 jobs."""
    ws = _copy_repo(tmp_path / "ws", REPO / "config" / "config.yaml")
    cfg = ws / "config" / "config.yaml"
    text = cfg.read_text()
    assert "  analyze_batch: auto " in text
    cfg.write_text(text.replace("  analyze_batch: auto ", "  analyze_batch: 4 "))
    proc = snakemake(ws, "-n")
    jobs = job_counts(proc.stdout + proc.stderr)
    assert "analyze" not in jobs
    assert {k: v for k, v in jobs.items() if k.startswith("analyze_batch_")} == {
        f"analyze_batch_{b}": 1 for b in range(4)
    }
    shutil.rmtree(ws)


def test_auto_batches_only_many_trials(tmp_path):
    """analyze_batch: auto (the project config): one job per trial for the 12 synthetic
    trials, 40 dropped takes in batches of ceil(40 / 16) = 3, i.e. 14 jobs."""
    ws = _copy_repo(tmp_path / "ws", REPO / "config" / "config.yaml")
    assert "  analyze_batch: auto " in (ws / "config" / "config.yaml").read_text()
    jobs = job_counts(_text(snakemake(ws, "-n")))
    assert jobs["analyze"] == 12 and not any(k.startswith("analyze_batch_") for k in jobs)
    take = ws / "data" / "raw" / "forward_before_1.csv"
    make_trial(load_config(), cast="forward", condition="before", seed=1, out_path=take)
    for k in range(2, 41):
        shutil.copy2(take, take.with_name(f"forward_before_{k}.csv"))
    jobs = job_counts(_text(snakemake(ws, "-n")))
    assert "analyze" not in jobs
    batches = {k: v for k, v in jobs.items() if k.startswith("analyze_batch_")}
    assert batches == {f"analyze_batch_{b}": 1 for b in range(14)}
    shutil.rmtree(ws)


def _text(proc) -> str:
    return proc.stdout + proc.stderr


def test_workflow_batch_run_matches_single_jobs(tmp_path):
    """Raw takes (one bad) analysed in batches of 2 give the tables of one job per trial."""
    tables = {}
    for batch in (1, 2):
        ws = _copy_repo(tmp_path / f"ws{batch}", REPO / ".test" / "config" / "config.yaml")
        cfg = ws / "config" / "config.yaml"
        doc = yaml.safe_load(cfg.read_text())
        doc["workflow"]["analyze_batch"] = batch
        cfg.write_text(yaml.safe_dump(doc, sort_keys=False))
        raw = ws / "data" / "raw"
        pkg = load_config()
        for k in (1, 2):
            make_trial(pkg, cast="forward", condition="before", seed=k,
                       out_path=raw / f"forward_before_{k}.csv")  # fmt: skip
        (raw / "forward_before_9.csv").write_text("not a take\n")
        for p in raw.glob("*.json"):
            p.unlink()  # the sidecars are not takes
        snakemake(ws)
        tables[batch] = {
            p.name: p.read_bytes() for p in sorted(Path(ws / "results" / "tables").glob("*.csv"))
        }
    assert tables[1] == tables[2] and len(tables[1]) == 3
    assert b"forward_before_9" in tables[2]["rejected.csv"]
