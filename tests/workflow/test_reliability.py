"""The workflow on hostile inputs and runs, each on a temporary copy of the project.

* ``--config`` overrides and several ``--configfile``s reach every step through
  ``results/config/resolved.yaml``; a bad override stops the run before any
  job naming the dotted key; a valid one reruns the steps that read it, and
  only those.
* A second live run in the same folder is refused; a killed run does not
  block the next one.
* Odd entries of the raw folder (a dangling link, a directory named
  ``x.csv``, a link to a system file, a name with a space or non-ASCII
  letters, a take without rod markers) are listed in ``rejected.csv`` and the
  report with a reason; the run completes.
* The trials sheet: conflicting trajectories, bad encodings, odd iterations,
  paths outside the project.
* A study that fails on its own (exit 1) is recorded as failed and the run
  completes; a killed one (exit 137) fails its job and is recorded as nothing,
  so the next run computes it.

The tests of one class share a workspace and run in file order.
"""

from __future__ import annotations

import html
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from workflow_helpers import (
    ENV,
    FLYCAST,
    SMALL,
    SMALL_TAKES,
    SNAKEMAKE,
    copy_repo,
    grouped_job_counts,
    read_csv,
    sha256,
    snakemake,
)

pytestmark = pytest.mark.workflow


def _text(proc: subprocess.CompletedProcess) -> str:
    return proc.stdout + proc.stderr


class TestConfigOverrideDryRun:
    @pytest.mark.parametrize(
        ("override", "match"),
        [
            ('shaping={"beta": 5}', r"shaping\.beta"),
            ('simulation={"duration_s": -1}', r"simulation\.duration_s"),
            ('rod={"colour": "red"}', r"rod\.colour"),
            ('studies={"sweep_n_gamma": 100000}', r"studies\.sweep_n_gamma"),
        ],
        ids=["beta", "duration", "unknown-key", "sweep-size"],
    )
    def test_bad_override_stops_before_any_job(self, tmp_path, override, match):
        ws = copy_repo(tmp_path / "ws", SMALL)
        proc = snakemake(ws, "-n", "--config", override, check=False)
        assert proc.returncode != 0
        assert re.search(match, _text(proc)), _text(proc)[-2000:]
        assert "Job stats" not in _text(proc)

    def test_bad_value_in_a_second_configfile(self, tmp_path):
        ws = copy_repo(tmp_path / "ws", SMALL)
        (ws / "config" / "bad.yaml").write_text("shaping:\n  beta: 5\n")
        (ws / "config" / "good.yaml").write_text("tracks:\n  max_gap_s: 0.04\n")
        proc = snakemake(
            ws, "-n", "--configfile", "config/bad.yaml", "config/good.yaml", check=False
        )
        assert proc.returncode != 0 and re.search(r"shaping\.beta", _text(proc))

    def test_alias_bomb_in_the_config_is_refused(self, tmp_path):
        ws = copy_repo(tmp_path / "ws", SMALL)
        lol = ["a: &a [lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
        for x, y in zip("abcdefgh", "bcdefghi", strict=True):
            lol.append(f"{y}: &{y} [{', '.join([f'*{x}'] * 9)}]")
        text = (ws / "config" / "config.yaml").read_text()
        (ws / "config" / "config.yaml").write_text(
            text + "studies:\n  bomb:\n" + "".join(f"    {ln}\n" for ln in lol)
        )
        t0 = time.perf_counter()
        proc = snakemake(ws, "-n", check=False)
        assert proc.returncode != 0
        assert time.perf_counter() - t0 < 60
        assert re.search(r"more than \d+ values|bomb", _text(proc)), _text(proc)[-2000:]
        assert "Traceback" not in _text(proc) and "MemoryError" not in _text(proc)


@pytest.fixture(scope="module")
def run_ws(tmp_path_factory):
    """A copy of the project with the small config, run once end to end."""
    ws = copy_repo(tmp_path_factory.mktemp("wfrel") / "repo", SMALL)
    snakemake(ws)
    return ws


class TestConfigOverrideRun:
    def test_resolved_config_is_written_and_stable(self, run_ws):
        resolved = run_ws / "results" / "config" / "resolved.yaml"
        text, mtime = resolved.read_text(), resolved.stat().st_mtime_ns
        assert "beta: 0.486" in text and "seed: 7" in text
        proc = snakemake(run_ws)
        assert "Nothing to be done" in _text(proc)
        assert resolved.read_text() == text and resolved.stat().st_mtime_ns == mtime

    def test_two_configfiles_both_reach_the_steps(self, run_ws):
        (run_ws / "config" / "beta.yaml").write_text("shaping:\n  beta: 0.4\n")
        (run_ws / "config" / "gap.yaml").write_text("tracks:\n  max_gap_s: 0.04\n")
        files = ("config/config.yaml", "config/beta.yaml", "config/gap.yaml")
        proc = snakemake(run_ws, "-n", "--configfile", *files)
        # tracks.max_gap_s reruns the analyses of both iterations; both keys the designed
        # files (not the commanded cast's), and the takes of iteration 1's file
        assert grouped_job_counts(_text(proc)) == {
            "analyze": 2,
            "shape": 2,
            "make_takes": 1,
            "tables": 1,
            "report": 1,
            "all": 1,
        }

    def test_valid_override_reruns_only_what_reads_it(self, run_ws):
        before = {
            p: sha256(run_ws / p)
            for p in (
                "results/trajectories/forward_iter0.csv",
                "results/synthetic/forward_iter0_1.csv",
                "results/analysis/forward_iter0_1.json",
                "results/trajectories/forward_iter1.json",
            )
        }
        override = 'shaping={"beta": 0.4}'
        dry = snakemake(run_ws, "-n", "--config", override)
        text = _text(dry)
        # the designed files 1 and 2, the takes of file 1 and their analysis; not the
        # commanded cast, its takes or their analyses
        assert grouped_job_counts(text) == {
            "shape": 2,
            "make_takes": 1,
            "analyze": 1,
            "tables": 1,
            "report": 1,
            "all": 1,
        }
        assert sorted(set(re.findall(r"wildcards: (.+)", text))) == [
            "cast=forward, iteration=1",
            "cast=forward, iteration=2",
        ]
        snakemake(run_ws, "--config", override)
        resolved = (run_ws / "results/config/resolved.yaml").read_text()
        assert "beta: 0.4\n" in resolved
        after = {p: sha256(run_ws / p) for p in before}
        for p in list(before)[:3]:
            assert after[p] == before[p], p
        # the designed file records the config it was made with
        assert (
            after["results/trajectories/forward_iter1.json"]
            != before["results/trajectories/forward_iter1.json"]
        )
        # back to the file's config: the original outputs again
        snakemake(run_ws)
        assert (
            sha256(run_ws / "results/trajectories/forward_iter1.json")
            == before["results/trajectories/forward_iter1.json"]
        )


_FULL_DISK_SHIM = """#!/bin/sh
# flycast, except that every atomic write of the analysis step meets a full disk
if [ "$1" = pipeline ] && [ "$2" = analyze-batch ]; then
  exec {python} -c '
import contextlib, errno, os, sys
from flycast_analysis.io import _atomic as atomic
@contextlib.contextmanager
def full(target):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(target))
    yield
atomic.atomic_path = full
from flycast_analysis.cli import main
sys.exit(main(sys.argv[1:]))' "$@"
fi
exec {flycast} "$@"
"""


_NO_TIP_CONFIG = "export:\n  stations: [J0, J1, J2, J3, J4]\n"


class TestRawFolder:
    def test_odd_entries_are_listed_and_the_run_completes(self, run_ws, tmp_path):
        raw = run_ws / "data" / "raw"
        for t in SMALL_TAKES:
            shutil.copy2(run_ws / f"results/synthetic/{t}.csv", raw / f"{t}.csv")
        os.symlink(raw / "gone.csv", raw / "dangling.csv")
        (raw / "folder.csv").mkdir()
        os.symlink("/etc/passwd", raw / "passwd.csv")
        shutil.copy2(raw / "forward_iter0_1.csv", raw / "with space.csv")
        shutil.copy2(raw / "forward_iter0_1.csv", raw / "café.csv")
        # another repeat of the commanded cast, without its tip marker (J0 ... J4 only)
        cfg = tmp_path / "notip.yaml"
        cfg.write_text(_NO_TIP_CONFIG)
        subprocess.run(
            [FLYCAST, "pipeline", "make-takes", "--config", str(cfg), "--take",
             "forward_iter0_notip", "results/trajectories/forward_iter0.csv", "3",
             "--out-dir", str(tmp_path)],
            check=True, env=ENV, capture_output=True, cwd=run_ws,
        )  # fmt: skip
        shutil.copy2(tmp_path / "forward_iter0_notip.csv", raw / "forward_iter0_notip.csv")
        proc = snakemake(run_ws)
        assert "refused:" in _text(proc)
        rows = read_csv(run_ws / "results/tables/rejected.csv")
        rejected = {r["trial"]: r["error"] for r in rows}
        assert set(rejected) == {
            "dangling.csv",
            "folder.csv",
            "passwd.csv",
            "with space.csv",
            "café.csv",
            "forward_iter0_notip",
        }
        assert "data/raw/dangling.csv: a symbolic link to" in rejected["dangling.csv"]
        assert "data/raw/folder.csv: a directory" in rejected["folder.csv"]
        assert "/etc/passwd, which is not a take file" in rejected["passwd.csv"]
        assert "not a trial name" in rejected["with space.csv"]
        assert "not a trial name" in rejected["café.csv"]
        assert "no rod tip marker" in rejected["forward_iter0_notip"]
        assert "found: Rod:J0, Rod:J1, Rod:J2, Rod:J3, Rod:J4" in rejected["forward_iter0_notip"]
        peak = {r["trial"] for r in read_csv(run_ws / "results/tables/peak_to_peak.csv")}
        assert peak == set(SMALL_TAKES)
        page = html.unescape((run_ws / "reports/summary.html").read_text())
        for entry, error in rejected.items():
            assert entry in page and error in page
        # no content of the system file anywhere
        passwd_first = Path("/etc/passwd").read_text().splitlines()[0]
        for out in ("results/tables/rejected.csv", "reports/summary.html"):
            assert passwd_first not in (run_ws / out).read_text()

    def test_take_replaced_by_a_dangling_link_leaves_the_tables(self, run_ws):
        raw = run_ws / "data" / "raw"
        (raw / "forward_iter1_1.csv").unlink()
        os.symlink(raw / "moved_away.csv", raw / "forward_iter1_1.csv")
        proc = snakemake(run_ws)
        assert "Nothing to be done" not in _text(proc)
        peak = {r["trial"] for r in read_csv(run_ws / "results/tables/peak_to_peak.csv")}
        assert peak == set(SMALL_TAKES) - {"forward_iter1_1"}
        rejected = {r["trial"] for r in read_csv(run_ws / "results/tables/rejected.csv")}
        assert "forward_iter1_1.csv" in rejected
        # clean the folder for the next tests: the synthetic default again
        for p in raw.iterdir():
            if p.name != ".gitkeep":
                p.rmdir() if p.is_dir() and not p.is_symlink() else p.unlink()
        snakemake(run_ws)


class TestTrialsSheetDryRun:
    @pytest.mark.parametrize(
        ("sheet", "match"),
        [
            (
                "trial\ttrajectory\nforward_iter0_1\t/etc/passwd\n",
                r"column 'trajectory'.*'/etc/passwd'",
            ),
            ("trial\tnotes\nforward_iter0_1\tcaf\xe9\n", r"line 2, column \d+: not UTF-8"),
            ("trial\titeration\nforward_iter0_1\t" + "9" * 20 + "\n", r"0 to 1000"),
        ],
        ids=["passwd", "cp1252", "20-digits"],
    )
    def test_bad_sheet_stops_the_dry_run(self, tmp_path, sheet, match):
        ws = copy_repo(tmp_path / "ws", SMALL)
        (ws / "config" / "trials.tsv").write_bytes(sheet.encode("latin-1"))
        proc = snakemake(ws, "-n", check=False)
        assert proc.returncode != 0 and re.search(match, _text(proc)), _text(proc)[-2000:]
        assert "Traceback" not in _text(proc) and "Job stats" not in _text(proc)

    def test_conflicting_trajectories_stop_the_dry_run(self, tmp_path):
        ws = copy_repo(tmp_path / "ws", SMALL)
        raw = ws / "data" / "raw"
        for name in ("a", "b"):
            (raw / f"{name}.csv").write_text(f"x {name}\n")
        (ws / "config" / "trials.tsv").write_text(
            "trial\tcast\titeration\ttrajectory\n"
            "a\tforward\t0\ttraj/one.csv\nb\tforward\t0\ttraj/two.csv\n"
        )
        proc = snakemake(ws, "-n", check=False)
        assert proc.returncode != 0
        text = _text(proc)
        assert "name different commanded casts: traj/one.csv, traj/two.csv" in text, text


class TestMachineError:
    def test_full_disk_fails_the_job_and_a_rerun_recovers(self, run_ws, tmp_path):
        shim = tmp_path / "bin" / "flycast"
        shim.parent.mkdir()
        shim.write_text(_FULL_DISK_SHIM.format(python=sys.executable, flycast=FLYCAST))
        shim.chmod(0o755)
        env = {**ENV, "PATH": f"{shim.parent}{os.pathsep}{ENV['PATH']}"}
        proc = snakemake(run_ws, "--forcerun", "analyze_0", "analyze_1", check=False, env=env)
        assert proc.returncode != 0
        log = (run_ws / "logs/analyze/batch_0.log").read_text()
        assert "machine error (not a data problem)" in log and "No space left" in log
        assert not (run_ws / "results/analysis/forward_iter0_1.json").exists()
        rejected = (run_ws / "results/tables/rejected.csv").read_text()
        assert "forward_" not in rejected and "No space" not in rejected
        # space freed: a plain rerun analyses the trials, none is rejected
        snakemake(run_ws)
        assert (run_ws / "results/tables/rejected.csv").read_text() == "trial,error\n"
        peak = (run_ws / "results/tables/peak_to_peak.csv").read_text()
        assert all(t in peak for t in SMALL_TAKES)


_STUDY_SHIM = """#!/bin/sh
# flycast, except that `flycast study` dies the way $STUDY_FATE says: killed by a
# signal, or its study raising the package's own error (which --record-failure records)
if [ "$1" = study ]; then
  case "$STUDY_FATE" in
    killed) kill -9 $$ ;;
    error) exec {python} -c '
import sys
import flycast_analysis.studies as studies
from flycast_analysis.errors import FlycastError
def fail(*args, **kwargs):
    raise FlycastError("no such luck")
studies.rebound_study = fail
from flycast_analysis.cli import main
sys.exit(main(sys.argv[1:]))
' "$@" ;;
  esac
fi
exec {flycast} "$@"
"""


class TestStudyFailure:
    def test_killed_study_fails_the_job_an_error_is_recorded(self, tmp_path):
        config = tmp_path / "config.yaml"
        config.write_text(
            SMALL.read_text().replace(
                "  studies: false\n", "  studies: true\n  study_names: [rebound]\n"
            )
        )
        ws = copy_repo(tmp_path / "ws", config)
        shim = tmp_path / "bin" / "flycast"
        shim.parent.mkdir()
        shim.write_text(_STUDY_SHIM.format(flycast=FLYCAST, python=sys.executable))
        shim.chmod(0o755)
        path = f"{shim.parent}{os.pathsep}{ENV['PATH']}"
        study = ws / "results/studies/rebound.json"
        proc = snakemake(ws, check=False, env={**ENV, "PATH": path, "STUDY_FATE": "killed"})
        assert proc.returncode != 0
        assert not study.exists()  # nothing recorded: the rerun computes it
        assert "Error in rule study" in _text(proc)
        snakemake(ws, env={**ENV, "PATH": path, "STUDY_FATE": "error"})
        record = json.loads(study.read_text())
        assert record["status"] == "failed" and "no such luck" in record["error"]
        assert "no such luck" in (ws / "reports/summary.html").read_text()


class TestRunLock:
    def test_second_live_run_refused_killed_run_does_not_block(self, run_ws):
        lock = run_ws / ".snakemake" / "flycast-run.lock"
        first = subprocess.Popen(
            [SNAKEMAKE, "--cores", "2", "--forcerun", "make_takes_0"],
            cwd=run_ws,
            env=ENV,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        try:
            deadline = time.monotonic() + 120
            while f"pid {first.pid} " not in (lock.read_text() if lock.exists() else ""):
                assert first.poll() is None and time.monotonic() < deadline
                time.sleep(0.2)
            # a second run with work to do (one with nothing to do exits 0 untouched)
            second = snakemake(run_ws, "--forcerun", "tables", check=False)
            assert second.returncode != 0
            assert f"another workflow run is running in {run_ws}" in _text(second)
            assert f"pid {first.pid}" in _text(second)
            assert first.poll() is None  # the first run goes on
        finally:
            # a kill: the lock is not released by the run, only by its end
            os.killpg(first.pid, signal.SIGKILL)
            first.wait()
        assert lock.exists()
        third = snakemake(run_ws)
        assert "another workflow run" not in _text(third)
        assert (run_ws / "results/tables/peak_to_peak.csv").stat().st_size > 0
