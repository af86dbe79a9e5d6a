"""``flycast pipeline analyze-batch`` and workflow.analyze_batch: the results of single analyses."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
import yaml
from workflow_helpers import REPO, job_counts, snakemake
from workflow_helpers import copy_repo as _copy_repo

from flycast_analysis.cli import main
from flycast_analysis.config import load_config
from flycast_analysis.iteration import make_trial


@pytest.fixture(scope="module")
def takes(tmp_path_factory):
    """Two good synthetic takes, a truncated one and a missing one."""
    d = tmp_path_factory.mktemp("takes")
    cfg = load_config()
    for k in (1, 2):
        make_trial(cfg, take="forward_iter0_1", seed=k, out_path=d / f"fb_{k}.csv")
    lines = (d / "fb_1.csv").read_text().splitlines()
    (d / "fb_bad.csv").write_text("\n".join(lines[:12]) + "\n1,2,3\n")
    return d, [d / "fb_1.csv", d / "fb_bad.csv", d / "fb_2.csv", d / "fb_missing.csv"]


def test_batch_results_equal_single_runs(takes, tmp_path, capsys):
    _, files = takes
    assert (
        main(
            [
                "pipeline",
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
        code = main(["analyze", str(take), "-o", str(single_json),
                     "--track-out", str(single_track)])  # fmt: skip
        err = capsys.readouterr().err
        got = json.loads((tmp_path / "a" / f"{trial}.json").read_text())
        if code == 0:  # the same bytes as flycast analyze writes
            assert (tmp_path / "a" / f"{trial}.json").read_bytes() == single_json.read_bytes()
            assert (tmp_path / "t" / f"{trial}.parquet").read_bytes() == single_track.read_bytes()
        else:  # the rejected record: the error line flycast analyze prints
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
    main(["pipeline", "analyze-batch", str(files[0]), str(files[2]), "--sheet", str(sheet),
          "--out-dir", str(tmp_path / "a"), "--track-dir", str(tmp_path / "t")])  # fmt: skip
    capsys.readouterr()
    assert "status" not in json.loads((tmp_path / "a" / "fb_1.json").read_text())
    rec = json.loads((tmp_path / "a" / "fb_2.json").read_text())
    assert rec["status"] == "rejected" and "Rod:NoSuchTip" in rec["error"]


@pytest.mark.workflow
def test_workflow_batches_by_iteration(tmp_path):
    """Default config with analyze_batch 3: the 32 synthetic takes (2 casts x 4 iterations x
    4 takes) in batches of at most 3 that never mix a cast's iterations: 8 x 2 = 16 jobs."""
    ws = _copy_repo(tmp_path / "ws", REPO / "config" / "config.yaml")
    cfg = ws / "config" / "config.yaml"
    doc = yaml.safe_load(cfg.read_text())
    doc["workflow"]["analyze_batch"] = 3
    cfg.write_text(yaml.safe_dump(doc, sort_keys=False))
    jobs = job_counts(_text(snakemake(ws, "-n")))
    assert {k: v for k, v in jobs.items() if k.startswith("analyze_")} == {
        f"analyze_{b}": 1 for b in range(16)
    }
    shutil.rmtree(ws)


@pytest.mark.workflow
def test_auto_batches(tmp_path):
    """analyze_batch: auto (the default): a whole iteration's takes per job (8 jobs for the 32
    synthetic takes); 40 dropped takes of one iteration in batches of 16: 3 jobs."""
    ws = _copy_repo(tmp_path / "ws", REPO / "config" / "config.yaml")
    jobs = job_counts(_text(snakemake(ws, "-n")))
    assert sum(v for k, v in jobs.items() if k.startswith("analyze_")) == 8
    take = ws / "data" / "raw" / "forward_iter0_1.csv"
    make_trial(load_config(), take="forward_iter0_1", seed=1, out_path=take)
    take.with_suffix(".json").unlink()
    for k in range(2, 41):
        # 40 takes, not one under 40 names (those would count once): each its own content
        take.with_name(f"forward_iter0_{k}.csv").write_bytes(take.read_bytes() + b"\n" * k)
    jobs = job_counts(_text(snakemake(ws, "-n")))
    assert {k: v for k, v in jobs.items() if k.startswith("analyze_")} == {
        f"analyze_{b}": 1 for b in range(3)
    }
    shutil.rmtree(ws)


def _text(proc) -> str:
    return proc.stdout + proc.stderr


@pytest.mark.workflow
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
            make_trial(pkg, take="forward_iter0_1", seed=k,
                       out_path=raw / f"forward_before_{k}.csv")  # fmt: skip
        (raw / "forward_before_9.csv").write_text("not a take\n")
        for p in raw.glob("*.json"):
            p.unlink()  # the sidecars are not takes
        snakemake(ws)
        tables[batch] = {
            p.name: p.read_bytes() for p in sorted(Path(ws / "results" / "tables").glob("*.csv"))
        }
    assert tables[1] == tables[2] and len(tables[1]) == 4
    assert b"forward_before_9" in tables[2]["rejected.csv"]
