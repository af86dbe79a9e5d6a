"""The Snakemake workflow, run as a user runs it: `snakemake --cores 2` in a copy of the repo.

(a) dry runs of the default config (job counts; bad config keys stop the run
before any job); (b) the small config `.test/config/config.yaml` end to end
(one cast, the simulator playing the lab for one iteration): the tables per
iteration, the plan of the next takes and its files, a second run does
nothing; (c) a new raw take reruns only that take and the tables; (d) bad
takes among good ones are rejected, the run completes, raw files are
unchanged; (e) the HTML report in headless Chromium (no console errors,
every figure loaded) and the PDF pages rendered by pdftoppm (none blank).

(b)-(e) share one workspace and run in file order.
"""

from __future__ import annotations

import html
import json
import math
import re
import shutil
import subprocess
import time
from pathlib import Path

import pytest
from workflow_helpers import (
    ENV,
    REPO,
    SMALL_TAKES,
    SNAKEMAKE,
    grouped_job_counts,
    read_csv,
    sha256,
    snakemake,
)
from workflow_helpers import copy_repo as _copy_repo

pytestmark = pytest.mark.workflow


class TestDryRun:
    def test_default_config_job_counts(self, tmp_path):
        ws = _copy_repo(tmp_path / "ws", REPO / "config" / "config.yaml")
        proc = snakemake(ws, "-n")
        jobs = grouped_job_counts(proc.stdout + proc.stderr)
        # 2 casts x iterations 0-3 played (one take group each); files 0-4 designed;
        # the studies of workflow.study_names, the sweep in its chunks
        assert jobs == {
            "make_takes": 8,
            "analyze": 8,
            "shape": 10,
            "study": 7,
            "study_sweep_chunk": 8,
            "study_sweep": 1,
            "tables": 1,
            "report": 1,
            "all": 1,
        }

    def test_profile_gives_cores(self, tmp_path):
        ws = _copy_repo(tmp_path / "ws", REPO / "config" / "config.yaml")
        proc = subprocess.run([SNAKEMAKE, "-n"], cwd=ws, capture_output=True, text=True, env=ENV)
        assert proc.returncode == 0, proc.stderr

    @pytest.mark.parametrize(
        ("text", "match"),
        [
            ("rod:\n  colour: red\n", r"rod\.colour"),
            ("rood: {}\n", r"rood"),
            ("workflow:\n  synthetic_iterations: -1\n", r"synthetic_iterations"),
            ("workflow:\n  shapping: true\n", r"shapping"),
        ],
        ids=["package-key", "package-section", "workflow-range", "workflow-key"],
    )
    def test_bad_config_stops_before_any_job(self, tmp_path, text, match):
        cfg = tmp_path / "c.yaml"
        cfg.write_text(text)
        ws = _copy_repo(tmp_path / "ws", cfg)
        proc = snakemake(ws, "-n", check=False)
        assert proc.returncode != 0
        assert re.search(match, proc.stdout + proc.stderr)
        assert "Job stats" not in proc.stdout + proc.stderr

    def test_bad_trials_sheet(self, tmp_path):
        ws = _copy_repo(tmp_path / "ws", REPO / ".test" / "config" / "config.yaml")
        (ws / "config" / "trials.tsv").write_text("trial\titeration\nt1\tfirst\n")
        proc = snakemake(ws, "-n", check=False)
        assert proc.returncode != 0
        assert "column 'iteration'" in proc.stdout + proc.stderr


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    """A copy of the repo with the small config, run once end to end."""
    ws = _copy_repo(
        tmp_path_factory.mktemp("wf") / "repo", REPO / ".test" / "config" / "config.yaml"
    )
    t0 = time.perf_counter()
    proc = snakemake(ws)
    print(f"end-to-end run: {time.perf_counter() - t0:.1f} s")
    return ws, proc


class TestEndToEnd:
    def test_tables_values(self, workspace):
        ws, _ = workspace
        peak = read_csv(ws / "results/tables/peak_to_peak.csv")
        assert [r["trial"] for r in peak] == sorted(SMALL_TAKES)
        raw = {}
        for row in peak:
            rec = json.loads((ws / f"results/analysis/{row['trial']}.json").read_text())
            raw[row["trial"]] = rec["peak_to_peak_m"]
            for key in ("peak_to_peak_m", "f_d_hz", "zeta", "rsp_time_s"):
                assert float(row[key]) == pytest.approx(rec[key], rel=1e-8), key
            assert 0 < float(row["peak_to_peak_m"]) < 10  # a rod tip, in metres
            assert row["iteration"] == row["trial"][len("forward_iter")]
        summary = {
            r["iteration"]: r for r in read_csv(ws / "results/tables/peak_to_peak_summary.csv")
        }
        # one row per iteration; each covers its repeats, the probes kept apart
        assert set(summary) == {"0", "1"} and summary["1"]["n"] == "1"
        expected = 100 * (1 - raw["forward_iter1_1"] / raw["forward_iter0_1"])
        assert float(summary["1"]["reduction_pct"]) == pytest.approx(expected, rel=1e-7)
        assert summary["0"]["reduction_pct"] == "" and summary["1"]["status"] == "accepted"
        # measured on the simulated rod's own tip, the first shaping removes most of it
        assert expected > 90
        assert read_csv(ws / "results/tables/rejected.csv") == []

    def test_the_plan_lists_the_next_takes_and_their_files_pass(self, workspace):
        ws, _ = workspace
        rows = read_csv(ws / "results/tables/next_trials.csv")
        assert [(r["take"], r["iteration"], r["purpose"]) for r in rows] == [
            ("forward_iter2_1", "2", "repeat"),
            ("forward_iter2_probe_slow", "2", "probe_slow"),
            ("forward_iter2_probe_fast", "2", "probe_fast"),
        ]
        for r in rows:
            proc = subprocess.run(
                ["flycast", "check-trajectory", r["trajectory"], "--config",
                 "results/config/resolved.yaml"],
                cwd=ws, capture_output=True, text=True, env=ENV,
            )  # fmt: skip
            assert proc.returncode == 0, proc.stderr

    def test_outputs(self, workspace):
        ws, _ = workspace
        for path in (
            "results/tracks/forward_iter0_1.parquet",
            "results/trajectories/forward_iter1.csv",
            "results/trajectories/forward_iter1.json",
            "results/trajectories/forward_iter2_probe_fast.csv",
            "results/synthetic/forward_iter1_1.json",
            "reports/summary.html",
            "reports/summary.pdf",
        ):
            assert (ws / path).stat().st_size > 0, path
        side = json.loads((ws / "results/synthetic/forward_iter1_1.json").read_text())
        assert side["trajectory"] == "results/trajectories/forward_iter1.csv"
        header = (ws / "results/trajectories/forward_iter1.csv").read_text().splitlines()[0]
        assert header.startswith("t_s,theta_s_rad,theta_e_rad,theta_w_rad")
        loop = json.loads((ws / "results/trajectories/forward_iter2.json").read_text())["loop"]
        assert loop["update"] == "twin" and loop["base_iteration"] == 1

    def test_snakemake_report(self, workspace, tmp_path):
        ws, _ = workspace
        out = tmp_path / "snakemake_report.html"
        snakemake(ws, "--report", str(out))
        assert "summary.html" in out.read_text()

    def test_second_run_does_nothing(self, workspace):
        ws, _ = workspace
        t0 = time.perf_counter()
        proc = snakemake(ws)
        print(f"no-op rerun: {time.perf_counter() - t0:.1f} s")
        assert "Nothing to be done" in proc.stdout + proc.stderr, proc.stderr[-3000:]

    def test_new_take_reruns_only_it_and_the_tables(self, workspace):
        ws, _ = workspace
        raw = ws / "data" / "raw"
        # The synthetic takes become "real" ones: raw mode, the same loop.
        for t in SMALL_TAKES:
            shutil.copy2(ws / f"results/synthetic/{t}.csv", raw / f"{t}.csv")
        snakemake(ws)
        # A take saved under a name of the lab's own, placed by a sheet row: another
        # repeat of iteration 1 (a new export of the same cast: its own take name)
        text = (
            (raw / "forward_iter1_1.csv")
            .read_text()
            .replace("Take Name,", "Take Name,session 2 ", 1)
        )
        (raw / "take07.csv").write_text(text)
        with open(ws / "config" / "trials.tsv", "a") as fh:
            fh.write("take07\tforward\t1\t\t\t\tsession 2\n")
        dry = snakemake(ws, "-n")
        text = dry.stdout + dry.stderr
        jobs = grouped_job_counts(text)
        # its analysis, the tables, and the file designed from iteration 1 (it has one
        # more repeat now), then the report
        assert jobs == {"analyze": 1, "shape": 1, "tables": 1, "report": 1, "all": 1}, text
        snakemake(ws)
        rows = {r["trial"]: r for r in read_csv(ws / "results/tables/peak_to_peak.csv")}
        assert set(rows) == {*SMALL_TAKES, "take07"}
        assert (rows["take07"]["cast"], rows["take07"]["iteration"]) == ("forward", "1")
        assert rows["take07"]["peak_to_peak_m"] == rows["forward_iter1_1"]["peak_to_peak_m"]
        summary = {
            r["iteration"]: r for r in read_csv(ws / "results/tables/peak_to_peak_summary.csv")
        }
        assert summary["1"]["n"] == "2"

    def test_bad_takes_are_rejected(self, workspace):
        ws, _ = workspace
        raw = ws / "data" / "raw"
        (raw / "junk.csv").write_bytes(b"\x00\xff\xfe garbage\n" * 50)
        good = (raw / "forward_iter0_1.csv").read_text().splitlines()
        (raw / "forward_iter1_bad.csv").write_text("\n".join(good[:5]) + "\n")
        before = {p.name: sha256(p) for p in raw.iterdir()}
        snakemake(ws)
        assert {p.name: sha256(p) for p in raw.iterdir()} == before
        rejected = {r["trial"]: r["error"] for r in read_csv(ws / "results/tables/rejected.csv")}
        assert set(rejected) == {"junk", "forward_iter1_bad"}, rejected
        peak = {r["trial"] for r in read_csv(ws / "results/tables/peak_to_peak.csv")}
        assert peak == {*SMALL_TAKES, "take07"}
        page = html.unescape((ws / "reports/summary.html").read_text())
        for trial in rejected:
            assert trial in page


def _chromium() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


def _html_with_playwright(exe: str, page_path: Path) -> tuple[list[str], list, list[str]]:
    """(console errors, [complete, naturalWidth, src prefix] per img, requested URLs)."""
    from playwright.sync_api import sync_playwright

    errors: list[str] = []
    requests: list[str] = []
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=exe, args=["--no-sandbox", "--disable-gpu"])
        page = browser.new_page()
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.on("request", lambda r: requests.append(r.url))
        page.goto(page_path.as_uri(), wait_until="load")
        images = page.eval_on_selector_all(
            "img", "els => els.map(e => [e.complete, e.naturalWidth, e.src.slice(0, 22)])"
        )
        browser.close()
    return errors, images, requests


class TestReportRendering:
    def test_html_in_headless_chromium(self, workspace, tmp_path):
        exe = _chromium()
        assert exe is not None, "chromium is required: run .ci/install-system-deps"
        ws, _ = workspace
        page_path = ws / "reports" / "summary.html"
        errors, images, requests = _html_with_playwright(exe, page_path)
        assert errors == []
        assert len(images) >= 3  # the cast figure, omega_n/zeta, the shaped trajectory
        assert all(c and w > 0 and s == "data:image/png;base64," for c, w, s in images), images
        external = [u for u in requests if not u.startswith(("file:", "data:"))]
        assert external == []

    def test_pdf_pages_render_and_are_not_blank(self, workspace, tmp_path):
        assert shutil.which("pdftoppm"), "pdftoppm is required: run .ci/install-system-deps"
        from matplotlib.image import imread

        ws, _ = workspace
        subprocess.run(
            ["pdftoppm", "-r", "30", "-png", str(ws / "reports/summary.pdf"), str(tmp_path / "p")],
            check=True,
            timeout=300,
        )
        pages = sorted(tmp_path.glob("p-*.png"))
        assert len(pages) >= 5
        for p in pages:
            img = imread(p)
            assert float(img[..., :3].std()) > 0.01, f"{p.name} is blank"
            assert not math.isnan(float(img.mean()))
