"""The Snakemake workflow, run as a user runs it: `snakemake --cores 2` in a copy of the repo.

(a) dry runs of the default config (job counts; bad config keys stop the run
before any job); (b) the small config `.test/config/config.yaml` end to end,
values in the tables, a second run does nothing; (c) a new raw trial reruns
only that trial and the summaries; (d) bad takes among good ones are
rejected, the run completes, raw files are unchanged; (e) the HTML report in
headless Chromium (no console errors, every figure loaded: through playwright
driving the system Chromium, else Chromium's --dump-dom and console log) and
the PDF pages rendered by pdftoppm (none blank).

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
    SNAKEMAKE,
    job_counts,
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
        jobs = job_counts(proc.stdout + proc.stderr)
        assert jobs == {
            "make_trial": 12,
            "analyze": 12,
            "shape": 2,
            "study": 5,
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
            ("workflow:\n  synthetic:\n    trials_per_condition: 0\n", r"trials_per_condition"),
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
        (ws / "config" / "trials.tsv").write_text("trial\tcondition\nt1\tduring\n")
        proc = snakemake(ws, "-n", check=False)
        assert proc.returncode != 0
        assert "column 'condition'" in proc.stdout + proc.stderr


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
        assert [(r["trial"], r["cast"], r["condition"], r["iteration"]) for r in peak] == [
            ("forward_before_1", "forward", "before", "0"),
            ("forward_after_1", "forward", "after", "1"),
        ]
        raw = {}
        for row in peak:
            rec = json.loads((ws / f"results/analysis/{row['trial']}.json").read_text())
            raw[row["trial"]] = rec["peak_to_peak_m"]
            for key in ("peak_to_peak_m", "f_d_hz", "zeta", "rsp_time_s"):
                assert float(row[key]) == pytest.approx(rec[key], rel=1e-8), key
            assert 0 < float(row["peak_to_peak_m"]) < 10  # a rod tip, in metres
            assert 0 < float(row["zeta"]) < 1 and 0.1 < float(row["f_d_hz"]) < 50
        summary = {
            r["condition"]: r for r in read_csv(ws / "results/tables/peak_to_peak_summary.csv")
        }
        assert summary["before"]["n"] == "1" and summary["after"]["n"] == "1"
        expected = 100 * (1 - raw["forward_after_1"] / raw["forward_before_1"])
        assert float(summary["after"]["reduction_pct"]) == pytest.approx(expected, rel=1e-7)
        assert summary["before"]["reduction_pct"] == ""
        assert read_csv(ws / "results/tables/rejected.csv") == []

    def test_outputs(self, workspace):
        ws, _ = workspace
        for path in (
            "results/tracks/forward_before_1.parquet",
            "results/trajectories/forward_iter1.csv",
            "results/trajectories/forward_iter1.json",
            "results/synthetic/forward_after_1.json",
            "reports/summary.html",
            "reports/summary.pdf",
        ):
            assert (ws / path).stat().st_size > 0, path
        side = json.loads((ws / "results/synthetic/forward_after_1.json").read_text())
        assert side["trajectory"] == "results/trajectories/forward_iter1.csv"
        header = (ws / "results/trajectories/forward_iter1.csv").read_text().splitlines()[0]
        assert header.startswith("t_s,theta_s_rad,theta_e_rad,theta_w_rad")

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

    def test_new_trial_reruns_only_it_and_summaries(self, workspace):
        ws, _ = workspace
        raw = ws / "data" / "raw"
        # The synthetic takes become "real" ones: raw mode.
        for t in ("forward_before_1", "forward_after_1"):
            shutil.copy2(ws / f"results/synthetic/{t}.csv", raw / f"{t}.csv")
        snakemake(ws)
        shutil.copy2(raw / "forward_after_1.csv", raw / "take07.csv")
        with open(ws / "config" / "trials.tsv", "a") as fh:
            fh.write("take07\tforward\tafter\t1\t\t\t\tsession 2\n")
        dry = snakemake(ws, "-n")
        text = dry.stdout + dry.stderr
        assert job_counts(text) == {"analyze": 1, "tables": 1, "report": 1, "all": 1}
        assert re.findall(r"wildcards: (\S+)", text) == ["trial=take07"]
        snakemake(ws)
        rows = {r["trial"]: r for r in read_csv(ws / "results/tables/peak_to_peak.csv")}
        assert set(rows) == {"forward_before_1", "forward_after_1", "take07"}
        assert (rows["take07"]["cast"], rows["take07"]["condition"]) == ("forward", "after")
        assert rows["take07"]["peak_to_peak_m"] == rows["forward_after_1"]["peak_to_peak_m"]
        summary = {
            r["condition"]: r for r in read_csv(ws / "results/tables/peak_to_peak_summary.csv")
        }
        assert summary["after"]["n"] == "2"

    def test_bad_takes_are_rejected(self, workspace):
        ws, _ = workspace
        raw = ws / "data" / "raw"
        (raw / "junk.csv").write_bytes(b"\x00\xff\xfe garbage\n" * 50)
        good = (raw / "forward_before_1.csv").read_text().splitlines()
        (raw / "forward_before_bad.csv").write_text("\n".join(good[:5]) + "\n")
        before = {p.name: sha256(p) for p in raw.iterdir()}
        snakemake(ws)
        assert {p.name: sha256(p) for p in raw.iterdir()} == before
        rejected = {r["trial"]: r["error"] for r in read_csv(ws / "results/tables/rejected.csv")}
        assert set(rejected) == {"junk", "forward_before_bad"}
        assert all(e.startswith("flycast analyze: error:") for e in rejected.values()), rejected
        peak = {r["trial"] for r in read_csv(ws / "results/tables/peak_to_peak.csv")}
        assert peak == {"forward_before_1", "forward_after_1", "take07"}
        page = html.unescape((ws / "reports/summary.html").read_text())
        for trial, error in rejected.items():
            assert trial in page and error in page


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
