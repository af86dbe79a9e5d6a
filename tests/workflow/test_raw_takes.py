"""The lab's takes as they really arrive: replaced, misdated, doubled, misnamed, in C3D.

Each test works on its own copy of one project whose raw folder holds the
takes the synthetic lab recorded for the small config (iterations 0 and 1:
one repeat and two probes each), run once to the tables:

* a take whose content is replaced by other content of the same size and
  date (``cp -p``, ``tar x``, a rename as ``rsync -a`` does) reruns its
  analysis, the loop's files designed from it, the tables (and the report,
  whose checksum appendix names the new content);
* a take dated in the future fails no job, deletes nothing, and leaves the
  next run with nothing to do;
* the same take under two names (a link, a copy) counts once;
* a file that is not a take, or a take of a cast that is not configured, is a
  row of ``rejected.csv`` saying why; a C3D take is a take.

Each run is the whole workflow, the report included: its checksum appendix and
its rejected takes are checked too.
"""

from __future__ import annotations

import html
import json
import os
import shutil
import subprocess
import tarfile
from pathlib import Path

import pytest
from workflow_helpers import (
    SMALL,
    TABLES_TARGET,
    clone,
    copy_repo,
    job_counts,
    read_csv,
    same_size_variant,
    sha256,
    snakemake,
)

pytestmark = pytest.mark.workflow

TAKES = (
    "forward_iter0_1",
    "forward_iter0_probe_fast",
    "forward_iter0_probe_slow",
    "forward_iter1_1",
    "forward_iter1_probe_fast",
    "forward_iter1_probe_slow",
)


def _text(proc: subprocess.CompletedProcess) -> str:
    return proc.stdout + proc.stderr


@pytest.fixture(scope="module")
def lab(tmp_path_factory) -> Path:
    """A project whose raw folder holds the takes of iterations 0 and 1, run once."""
    root = tmp_path_factory.mktemp("rawtakes")
    synthetic = copy_repo(root / "synthetic", SMALL)
    snakemake(synthetic, TABLES_TARGET)
    project = copy_repo(root / "project", SMALL)
    for t in TAKES:
        shutil.copy2(synthetic / "results" / "synthetic" / f"{t}.csv", project / "data" / "raw")
    snakemake(project)
    assert "Nothing to be done" in _text(snakemake(project, "-n"))
    return project


def _replace_keeping_date(how: str, take: Path, other: Path) -> None:
    """Put ``other``'s content at ``take`` the way a lab's tool does, ``take``'s date kept."""
    whole = take.stat().st_mtime_ns // 10**9 * 10**9  # what a tar archive keeps of a date
    os.utime(take, ns=(whole, whole))
    st = take.stat()
    os.utime(other, ns=(st.st_atime_ns, st.st_mtime_ns))
    if how == "cp -p":  # opens the take, truncates and writes it: same inode
        subprocess.run(["cp", "-p", str(other), str(take)], check=True)
    elif how == "tar x":  # unlinks the take and creates it anew, the archived date restored
        archive = other.with_suffix(".tar")
        with tarfile.open(archive, "w") as tf:
            tf.add(other, arcname=take.name)
        subprocess.run(["tar", "-xf", str(archive), "-C", str(take.parent)], check=True)
    else:  # rsync -a: a temporary file beside the take, its date set, renamed onto it
        tmp = take.with_name(f".{take.name}.partial")
        shutil.copy2(other, tmp)
        os.replace(tmp, take)
    assert take.stat().st_mtime_ns == st.st_mtime_ns and take.stat().st_size == st.st_size


class TestContentNotDate:
    @pytest.mark.parametrize("how", ["cp -p", "tar x", "rename"], ids=["cp-p", "tar-x", "rsync-a"])
    def test_other_content_under_the_same_date_reruns(self, lab, tmp_path, how):
        ws = clone(lab, tmp_path / "ws")
        take = ws / "data/raw/forward_iter0_1.csv"
        old_sha = sha256(take)
        before = {
            p: (ws / p).read_bytes()
            for p in ("results/analysis/forward_iter0_1.json", "results/tables/peak_to_peak.csv")
        }
        shaped = ws / "results/trajectories/forward_iter1.csv"
        shaped_mtime = shaped.stat().st_mtime_ns
        other = same_size_variant(take, tmp_path / "other.csv")
        _replace_keeping_date(how, take, other)
        new_sha = sha256(take)
        assert new_sha != old_sha
        dry = snakemake(ws, "-n")
        jobs = job_counts(_text(dry))
        # the take's iteration (0) is analysed again, and the files designed from it
        # (iterations 1 and 2) and the tables follow; iteration 1's takes do not
        assert jobs.get("analyze_0") == 1 and "analyze_1" not in jobs, jobs
        assert jobs.get("shape") == 2 and jobs.get("tables") == 1, jobs
        assert jobs.get("report") == 1, jobs
        manifest = ws / "results/checksums/takes/forward_iter0_1.json"
        assert json.loads(manifest.read_text())["sha256"] == new_sha  # the plan's, even dry
        if how != "cp -p":
            return  # the run itself is the same for every way the content came
        snakemake(ws)
        for p, old in before.items():
            assert (ws / p).read_bytes() != old, p
        assert shaped.stat().st_mtime_ns > shaped_mtime  # written again from the new analysis
        assert json.loads(manifest.read_text())["sha256"] == new_sha
        assert "Nothing to be done" in _text(snakemake(ws, "-n"))
        # the report's SHA-256 appendix names the take's new content
        page = (ws / "reports/summary.html").read_text()
        assert new_sha in page and old_sha not in page

    def test_a_new_date_alone_reruns_nothing(self, lab, tmp_path):
        ws = clone(lab, tmp_path / "ws")
        for t in TAKES[:2]:
            os.utime(ws / f"data/raw/{t}.csv")  # touch
        assert "Nothing to be done" in _text(snakemake(ws, "-n"))


class TestFutureDate:
    def test_a_take_dated_2030_fails_nothing_and_blocks_nothing(self, lab, tmp_path):
        ws = clone(lab, tmp_path / "ws")
        take = ws / "data/raw/forward_iter0_1.csv"
        subprocess.run(["touch", "-d", "2030-01-01", str(take)], check=True)
        outputs = sorted(p.relative_to(ws) for p in (ws / "results").rglob("*") if p.is_file())
        proc = snakemake(ws)
        assert "Nothing to be done" in _text(proc)
        # a run that does analyse the take (forced) passes Snakemake's date check
        proc = snakemake(ws, "--forcerun", "analyze_0")
        assert "clock skew" not in _text(proc) and "older modification time" not in _text(proc)
        after = sorted(p.relative_to(ws) for p in (ws / "results").rglob("*") if p.is_file())
        assert after == outputs  # nothing deleted
        assert "Nothing to be done" in _text(snakemake(ws, "-n"))

    def test_a_changed_take_dated_2030_reruns_once(self, lab, tmp_path):
        ws = clone(lab, tmp_path / "ws")
        take = ws / "data/raw/forward_iter1_1.csv"
        same_size_variant(take, tmp_path / "other.csv")
        shutil.copyfile(tmp_path / "other.csv", take)
        subprocess.run(["touch", "-d", "2030-01-01", str(take)], check=True)
        jobs = job_counts(_text(snakemake(ws, "-n")))
        assert jobs.get("analyze_1") == 1 and "analyze_0" not in jobs, jobs
        snakemake(ws)
        assert "Nothing to be done" in _text(snakemake(ws, "-n"))


class TestSameTakeTwice:
    def test_a_link_and_a_copy_count_once(self, lab, tmp_path):
        ws = clone(lab, tmp_path / "ws")
        raw = ws / "data/raw"
        os.symlink("forward_iter0_1.csv", raw / "forward_iter0_2.csv")
        shutil.copy2(raw / "forward_iter1_1.csv", raw / "forward_iter1_2.csv")
        snakemake(ws)
        rejected = {r["trial"]: r["error"] for r in read_csv(ws / "results/tables/rejected.csv")}
        assert set(rejected) == {"forward_iter0_2", "forward_iter1_2"}
        assert "the same content as take forward_iter0_1" in rejected["forward_iter0_2"]
        assert "a take counts once, as forward_iter1_1" in rejected["forward_iter1_2"]
        peak = {r["trial"] for r in read_csv(ws / "results/tables/peak_to_peak.csv")}
        assert peak == set(TAKES)
        assert not (ws / "results/analysis/forward_iter0_2.json").exists()
        page = html.unescape((ws / "reports/summary.html").read_text())
        assert rejected["forward_iter0_2"] in page


class TestSilentEmpties:
    def test_other_files_and_a_cast_typo_are_rejected_rows(self, lab, tmp_path):
        ws = clone(lab, tmp_path / "ws")
        raw = ws / "data/raw"
        (raw / "notes.tsv").write_text("trial\tnotes\n")
        (raw / "readme.txt").write_text("session 1\n")
        same_size_variant(raw / "forward_iter0_1.csv", raw / "foward_iter0_2.csv")
        proc = snakemake(ws)
        assert "refused: data/raw/notes.tsv: a file, not a take" in _text(proc)
        rejected = {r["trial"]: r["error"] for r in read_csv(ws / "results/tables/rejected.csv")}
        assert set(rejected) == {"notes.tsv", "readme.txt", "foward_iter0_2"}
        for name in ("notes.tsv", "readme.txt"):
            assert rejected[name] == (
                f"data/raw/{name}: a file, not a take: only .csv and .c3d are read"
            )
        assert (
            "cast 'foward' is not configured (casts: back, forward, table1)"
            in (rejected["foward_iter0_2"])
        )
        peak = {r["trial"] for r in read_csv(ws / "results/tables/peak_to_peak.csv")}
        assert peak == set(TAKES)

    def test_a_c3d_take_is_a_take(self, lab, tmp_path):
        from flycast_analysis.config import load_config
        from flycast_analysis.io import export_c3d
        from flycast_analysis.sim import ArmParams, RodParams, SampledTrajectory, simulate_cast

        ws = clone(lab, tmp_path / "ws")
        name = "forward_iter0_probe_slow"
        cfg = load_config(ws / "results/config/resolved.yaml")
        traj = SampledTrajectory.from_csv(ws / f"results/trajectories/{name}.csv")
        res = simulate_cast(
            RodParams.from_config(cfg["rod"]),
            ArmParams.from_config(cfg["arm"]),
            traj,
            cfg["simulation"]["dt_s"],
            cfg["simulation"]["duration_s"],
        )
        (ws / f"data/raw/{name}.csv").unlink()
        export_c3d(res.to_frame(), ws / f"data/raw/{name}.c3d", seed=5, meta=res.metadata)
        # the analysis reads the C3D file, and the report's checksums list it (a dry run
        # prints each job's command, the report's too while its package is rewritten)
        dry = _text(snakemake(ws, "-n", "-p", "results/report/summary.html"))
        commands = [ln for ln in dry.splitlines() if "flycast pipeline" in ln]
        (analyze,) = [c for c in commands if "analyze-batch" in c and name in c]
        (report,) = [c for c in commands if "pipeline report" in c]
        assert f"data/raw/{name}.c3d" in analyze
        inputs = report.split(" --inputs ", 1)[1].split(" --", 1)[0].split()
        assert inputs == [f"data/raw/{t}.c3d" if t == name else f"data/raw/{t}.csv" for t in TAKES]
        snakemake(ws)
        record = json.loads((ws / f"results/analysis/{name}.json").read_text())
        assert record.get("status") != "rejected", record
        assert 0 < record["peak_to_peak_m"] < 10
        manifest = json.loads((ws / f"results/checksums/takes/{name}.json").read_text())
        assert manifest["file"] == f"data/raw/{name}.c3d"
        assert manifest["sha256"] == sha256(ws / f"data/raw/{name}.c3d")
        peak = {r["trial"] for r in read_csv(ws / "results/tables/peak_to_peak.csv")}
        assert peak == set(TAKES)
        assert read_csv(ws / "results/tables/rejected.csv") == []
        page = (ws / "reports/summary.html").read_text()
        assert f"data/raw/{name}.c3d" in page and manifest["sha256"] in page

    def test_one_stray_file_is_no_synthetic_lab(self, tmp_path):
        ws = copy_repo(tmp_path / "ws", SMALL)
        (ws / "data/raw/notes.txt").write_text("to do\n")
        proc = snakemake(ws, "-n")
        jobs = job_counts(_text(proc))
        assert not any(j.startswith("make_takes") for j in jobs), jobs
        assert "data/raw/notes.txt: a file, not a take" in _text(proc)
