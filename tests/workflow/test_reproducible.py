"""Trustworthy runs of the workflow: reproducible and interruptible.

* Reproducible: two runs from two clean copies (at different paths) give
  byte-identical ``results/`` files: the tables, the per-trial analysis JSON,
  and also the synthetic takes, tracks and trajectories. The only provenance
  timestamp is the report's "generated (UTC)" row (flycast_analysis.report);
  the HTML reports are compared with it masked.
* Interruptible: a run killed with SIGKILL (the whole process group) while
  one job has finished and another is running leaves no partial file in
  ``results/`` (every file parses); a plain ``snakemake --cores 2`` (the
  profile sets rerun-incomplete and nolock) completes it, with results
  byte-identical to the uninterrupted run and no ``.NAME.*.tmp`` file left
  (the workflow's onstart handler removes those a killed step left).

CI runs the small ``.test/config/config.yaml``; the ``slow`` variants use the
default config (studies included; ~2-3 min per run on 2 cores).
"""

from __future__ import annotations

import base64
import json
import os
import re
import signal
import subprocess
import time
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest
import yaml
from workflow_helpers import ENV, REPO, SNAKEMAKE, snakemake
from workflow_helpers import copy_repo as _copy_repo

from flycast_analysis.io import read_motive_csv, read_trajectory_csv

pytestmark = [
    pytest.mark.workflow,
    pytest.mark.skipif(SNAKEMAKE is None, reason="snakemake not installed"),
]

TEST_CONFIG = REPO / ".test" / "config" / "config.yaml"
DEFAULT_CONFIG = REPO / "config" / "config.yaml"
#: The report's provenance timestamp (the only one in any output).
_STAMP = re.compile(r"\d{4}-\d\d-\d\d \d\d:\d\d:\d\d")


#: Under results/ but not compared byte for byte: the report as built (compared, its one
#: timestamp masked, as published in reports/) and the takes' manifests (their stat keys
#: are this copy's inodes and dates: a cache, not a result).
_NOT_COMPARED = ("results/report/", "results/checksums/")


def _files(ws: Path, top: str = "results") -> dict[str, bytes]:
    """{relative path: bytes} of every file under ws/top, temporaries and _NOT_COMPARED excluded."""
    root = ws / top
    return {
        rel: p.read_bytes()
        for p in sorted(root.rglob("*"))
        if p.is_file()
        and not p.name.endswith(".tmp")
        and not (rel := p.relative_to(ws).as_posix()).startswith(_NOT_COMPARED)
    }


def _paths(ws: Path) -> list[str]:
    """Relative paths of the files under ws/results, temporaries excluded (cheap: no reads)."""
    root = ws / "results"
    if not root.is_dir():
        return []
    return [
        p.relative_to(ws).as_posix()
        for p in root.rglob("*")
        if p.is_file() and not p.name.endswith(".tmp")
    ]


def _temporaries(ws: Path) -> list[str]:
    return sorted(
        p.relative_to(ws).as_posix()
        for top in ("results", "reports")
        if (ws / top).is_dir()
        for p in (ws / top).rglob(".*.tmp")
    )


def _assert_same_results(a: Path, b: Path) -> bool:
    """Every results/ file byte-identical, except (known) a few diverged sweep cells.

    Returns True if the sweep study (if any) is byte-identical too.

    Known exception: the Fig. 8 sweep (results/studies/sweep*) can differ in a
    cell where the shaping diverges (peak-to-peak far above the nominal's):
    the same case run in two processes gives e.g. 4.505 m or 4.490 m depending
    only on the memory layout of the process (alignment-dependent rounding of
    numpy/OpenBLAS SIMD kernels, amplified by the diverging iteration and its
    refits). Those cells are compared loosely here; everything else exactly.
    """
    fa, fb = _files(a), _files(b)
    assert sorted(fa) == sorted(fb)
    assert any(k.startswith("results/tables/") and k.endswith(".csv") for k in fa)
    assert any(k.startswith("results/analysis/") and k.endswith(".json") for k in fa)
    differ = [k for k in fa if fa[k] != fb[k]]
    sweep = [k for k in differ if k.startswith("results/studies/sweep")]
    assert [k for k in differ if k not in sweep] == [], f"not byte-identical: {differ}"
    if sweep:
        _assert_sweep_close(
            a / "results/studies/sweep/sweep.csv", b / "results/studies/sweep/sweep.csv"
        )
    return not sweep


def _assert_sweep_close(pa: Path, pb: Path) -> None:
    """Same grid; cells differ only where the iteration diverged, and only a few."""
    da, db = pd.read_csv(pa), pd.read_csv(pb)
    assert da[["gamma_in", "beta"]].equals(db[["gamma_in", "beta"]])
    col = "peak_to_peak_m"
    same = (da[col] == db[col]) | (da[col].isna() & db[col].isna())
    bad = da[~same]
    print(f"sweep cells that differ between runs: {bad[['gamma_in', 'beta']].values.tolist()}")
    assert len(bad) <= max(2, len(da) // 50)
    # Diverged: more than twice the best of the map.
    assert (bad[col] > 2 * da[col].min()).all() and (db[~same][col] > 2 * da[col].min()).all()


def _assert_same_report(a: Path, b: Path) -> None:
    ha = (a / "reports" / "summary.html").read_text(encoding="utf-8")
    hb = (b / "reports" / "summary.html").read_text(encoding="utf-8")
    assert len(_STAMP.findall(ha)) == 1  # the one provenance timestamp
    assert _STAMP.sub("<stamp>", ha) == _STAMP.sub("<stamp>", hb)


def _parse(path: Path) -> None:
    """Read ``path`` with the reader its kind needs (raises if it is partial)."""
    rel = path.as_posix()
    if path.suffix == ".json":
        json.loads(path.read_text(encoding="utf-8"))
    elif path.suffix == ".parquet":
        pq.read_table(path)
    elif path.suffix == ".csv" and "/synthetic/" in rel:
        read_motive_csv(path)
    elif path.suffix == ".csv" and "/trajectories/" in rel:
        read_trajectory_csv(path)
    elif path.suffix == ".csv":
        pd.read_csv(path)
    elif path.suffix in (".png", ".pdf", ".svg", ".html"):
        assert path.stat().st_size > 0
    elif path.suffix == ".yaml":  # results/config/resolved.yaml
        assert isinstance(yaml.safe_load(path.read_text(encoding="utf-8")), dict)
    else:
        raise AssertionError(f"unexpected output {path}")


def _incomplete(ws: Path) -> set[str]:
    """Outputs Snakemake has marked as being written (.snakemake/incomplete/<base64 path>)."""
    d = ws / ".snakemake" / "incomplete"
    if not d.is_dir():
        return set()
    out = set()
    for p in d.iterdir():
        try:
            out.add(base64.b64decode(p.name).decode())
        except (ValueError, UnicodeDecodeError):
            continue
    return out


def _kill_midway(ws: Path, timeout_s: float = 600.0) -> tuple[list[str], list[str]]:
    """Start ``snakemake --cores 2``; SIGKILL its process group once one job has
    finished and another is running. Returns (finished outputs, running outputs)."""
    proc = subprocess.Popen(
        [SNAKEMAKE, "--cores", "2"],
        cwd=ws,
        env=ENV,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        t0 = time.monotonic()
        while True:
            if proc.poll() is not None:
                pytest.fail("the run ended before it could be interrupted")
            if time.monotonic() - t0 > timeout_s:
                pytest.fail("no job finished while another ran")
            running = _incomplete(ws)
            done = [k for k in _paths(ws) if k not in running]
            busy = [k for k in running if not (ws / k).exists()]
            if done and busy:
                break
            time.sleep(0.02)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    return done, busy


def _interrupt_and_resume(ws: Path) -> None:
    done, busy = _kill_midway(ws)
    assert not (ws / "results" / "tables" / "peak_to_peak_summary.csv").exists()
    # No partial file: everything a later step could take as an input parses.
    for rel in _paths(ws):
        _parse(ws / rel)
    # A step killed while writing leaves its temporary file: plant one where
    # the rerun must write, as SIGKILL at that instant would.
    stale = ws / "results" / "tables" / ".peak_to_peak.csv.k1ll3d.tmp"
    stale.parent.mkdir(parents=True, exist_ok=True)
    stale.write_text("trial,peak_to_peak_m\nforward_before_1,0.1")  # cut mid-row
    snakemake(ws)  # plain rerun: the profile gives rerun-incomplete, nolock
    assert _temporaries(ws) == []
    print(f"killed after {done[:3]} with {busy[:3]} running")


@pytest.fixture(scope="module")
def test_runs(tmp_path_factory):
    """Two uninterrupted runs of the .test config in two clean copies."""
    base = tmp_path_factory.mktemp("repro")
    out = []
    for name in ("clone_a", "second/clone_b"):
        ws = _copy_repo(base / name, TEST_CONFIG)
        t0 = time.perf_counter()
        snakemake(ws)
        print(f"{name}: {time.perf_counter() - t0:.1f} s")
        out.append(ws)
    return out


class TestReproducible:
    def test_results_byte_identical(self, test_runs):
        a, b = test_runs
        _assert_same_results(a, b)

    def test_report_identical_but_timestamp(self, test_runs):
        a, b = test_runs
        _assert_same_report(a, b)

    def test_no_timestamps_in_tables_or_analysis(self, test_runs):
        a, _ = test_runs
        for rel, data in _files(a).items():
            if rel.startswith(("results/tables/", "results/analysis/")):
                assert not _STAMP.search(data.decode()), rel
                assert not re.search(rb"\d{4}-\d\d-\d\dT\d\d:\d\d", data), rel


class TestInterruptible:
    def test_kill_and_rerun(self, test_runs, tmp_path):
        ws = _copy_repo(tmp_path / "killed", TEST_CONFIG)
        _interrupt_and_resume(ws)
        _assert_same_results(test_runs[0], ws)
        _assert_same_report(test_runs[0], ws)


@pytest.mark.slow
class TestDefaultConfig:
    def test_reproducible_and_interruptible(self, tmp_path):
        a = _copy_repo(tmp_path / "a", DEFAULT_CONFIG)
        b = _copy_repo(tmp_path / "elsewhere" / "b", DEFAULT_CONFIG)
        for ws in (a, b):
            snakemake(ws)
        if _assert_same_results(a, b):
            _assert_same_report(a, b)  # the report shows the sweep map
        killed = _copy_repo(tmp_path / "killed", DEFAULT_CONFIG)
        _interrupt_and_resume(killed)
        _assert_same_results(a, killed)
