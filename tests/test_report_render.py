"""The report as a reader sees it: headless Chromium at desktop and phone width, PDF pages.

* HTML (playwright driving the system Chromium, no browser download): at
  1280 px and at 390 px (a phone) the page has no horizontal overflow (no
  element reaches past the viewport, no table needs a scroll bar), every
  image is loaded from its data URI, nothing is requested from the network,
  no console error; full-page screenshots are written (and must not be blank).
* PDF: pages rendered by pdftoppm, at most 15, none blank.

The fabricated results of tests/report_fixtures.py run in seconds; the
``slow`` test does the same on the default workflow run (``snakemake --cores 2``
in a copy of the repo, studies included) and checks that every number of
the first-page table equals the one in ``results/tables/``, and that
``snakemake --report`` shows the same figures, each with its caption.
"""

from __future__ import annotations

import csv
import html as html_lib
import re
import shutil
import subprocess
from pathlib import Path

import pytest
from matplotlib.image import imread
from report_fixtures import assert_rows_equal_summary, make_results

from flycast_analysis.report import write_report

WIDTHS = {"desktop": 1280, "phone": 390}
MAX_PAGES = 15

_OVERFLOW_JS = """() => {
  const vw = document.documentElement.clientWidth;
  const over = [];
  for (const e of document.querySelectorAll('body *')) {
    const r = e.getBoundingClientRect();
    if (r.width > 0 && r.right > vw + 1 && r.left < vw) over.push(e.tagName + ' ' + r.right);
  }
  const scroll = [...document.querySelectorAll('.tbl')]
    .filter(e => e.scrollWidth > e.clientWidth + 1)
    .map(e => e.querySelector('table').dataset.key || e.querySelector('table').rows[0].innerText);
  return {doc: document.documentElement.scrollWidth, vw: vw, over: over, scroll: scroll};
}"""


def _chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        pytest.fail("chromium is required: run .ci/install-system-deps")
    return exe


def check_in_browser(page_path: Path, shots: Path) -> dict[str, dict]:
    """Open the page at each width; return {name: facts}, screenshots in ``shots``."""
    from playwright.sync_api import sync_playwright

    out: dict[str, dict] = {}
    with sync_playwright() as pw:
        browser = pw.chromium.launch(
            executable_path=_chromium(), args=["--no-sandbox", "--disable-gpu"]
        )
        for name, width in WIDTHS.items():
            page = browser.new_page(viewport={"width": width, "height": 900})
            errors: list[str] = []
            requests: list[str] = []
            page.on("console", lambda m, e=errors: e.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda exc, e=errors: e.append(str(exc)))
            page.on("request", lambda r, q=requests: q.append(r.url))
            page.goto(page_path.as_uri(), wait_until="load")
            facts = page.evaluate(_OVERFLOW_JS)
            facts["images"] = page.eval_on_selector_all(
                "img", "els => els.map(e => [e.complete, e.naturalWidth, e.alt.length])"
            )
            facts["errors"] = errors
            facts["external"] = [u for u in requests if not u.startswith(("file:", "data:"))]
            shot = shots / f"{name}.png"
            page.screenshot(path=str(shot), full_page=True)
            facts["shot"] = shot
            out[name] = facts
            page.close()
        browser.close()
    return out


def render_pdf_pages(pdf: Path, out: Path) -> list[Path]:
    """The PDF's pages as PNGs at 30 dpi (pdftoppm)."""
    if shutil.which("pdftoppm") is None:
        pytest.fail("pdftoppm is required: run .ci/install-system-deps")
    subprocess.run(["pdftoppm", "-r", "30", "-png", str(pdf), str(out / "p")], check=True)
    return sorted(out.glob("p-*.png"))


def assert_readable(facts: dict[str, dict], n_images: int) -> None:
    for name, f in facts.items():
        assert f["doc"] <= f["vw"], f"{name}: the page is {f['doc']} px wide in {f['vw']} px"
        assert f["over"] == [], f"{name}: elements past the right edge: {f['over'][:5]}"
        assert f["scroll"] == [], f"{name}: tables that need a scroll bar: {f['scroll']}"
        assert len(f["images"]) == n_images, name
        assert all(c and w > 0 and alt > 0 for c, w, alt in f["images"]), (name, f["images"])
        assert f["errors"] == [] and f["external"] == [], name
        shot = imread(f["shot"])
        assert float(shot[..., :3].std()) > 0.05, f"{name}: blank screenshot"


def assert_pages(pages: list[Path]) -> None:
    assert 1 <= len(pages) <= MAX_PAGES, f"{len(pages)} PDF pages (at most {MAX_PAGES})"
    for p in pages:
        img = imread(p)[..., :3]
        # A page with text or a figure: more than its header and page number in ink.
        ink = float((img.mean(axis=2) < 0.6).mean())
        assert ink > 0.004, f"{p.name} is (nearly) blank: {ink:.4f} of the page inked"


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """The report of the fabricated results, written HTML first then PDF."""
    tmp = tmp_path_factory.mktemp("render")
    kw = make_results(tmp)
    html, pdf = tmp / "reports" / "summary.html", tmp / "reports" / "summary.pdf"
    content = write_report(html=html, pdf=pdf, **kw)
    return tmp, html, pdf, content


class TestHtmlInChromium:
    def test_desktop_and_phone(self, written, tmp_path):
        _, html, _, content = written
        from flycast_analysis.report._model import FigureItem

        n_fig = sum(isinstance(b, FigureItem) for s in content.sections for b in s.blocks)
        facts = check_in_browser(html, tmp_path)
        assert_readable(facts, n_fig)
        # The phone layout is the narrow one: its page is much taller than the desktop's.
        h = {k: imread(f["shot"]).shape for k, f in facts.items()}
        assert h["phone"][1] < h["desktop"][1] and h["phone"][0] > h["desktop"][0]


class TestPdfPages:
    def test_pages(self, written, tmp_path):
        _, _, pdf, _ = written
        assert_pages(render_pdf_pages(pdf, tmp_path))


def _first_page_cells(page: str) -> list[list[str]]:
    """The rows of the HTML first-page table (data-key at-a-glance), cells unescaped."""
    m = re.search(r'<table[^>]*data-key="at-a-glance"[^>]*>(.*?)</table>', page, re.S)
    assert m is not None, "no first-page table"
    rows = re.findall(r"<tr>(.*?)</tr>", m.group(1), re.S)
    return [
        [html_lib.unescape(c) for c in re.findall(r"<td[^>]*>(.*?)</td>", r, re.S)]
        for r in rows[1:]
    ]


@pytest.mark.slow
class TestDefaultRun:
    def test_default_workflow_report(self, tmp_path):
        from workflow_helpers import REPO, copy_repo as _copy_repo, snakemake

        ws = _copy_repo(tmp_path / "ws", REPO / "config" / "config.yaml")
        snakemake(ws)
        pages = render_pdf_pages(ws / "reports" / "summary.pdf", tmp_path)
        assert_pages(pages)
        page = (ws / "reports" / "summary.html").read_text()
        with open(ws / "results/tables/peak_to_peak_summary.csv", newline="") as fh:
            summ = {(r["cast"], r["condition"]): r for r in csv.DictReader(fh)}
        ours = [r for r in _first_page_cells(page) if r[1].startswith("this run")]
        assert {r[0] for r in ours} == {c for c, _ in summ}
        assert_rows_equal_summary(ours, summ)
        n_img = page.count('<img src="data:image/png;base64,')
        assert n_img >= 9  # two casts, ω_n/ζ, two trajectories, five studies
        assert_readable(check_in_browser(ws / "reports" / "summary.html", tmp_path), n_img)
        # snakemake --report: the same figures, each with its caption from workflow/report/.
        figures = sorted(p.stem for p in (ws / "reports" / "figures").glob("*.png"))
        assert len(figures) == n_img
        out = tmp_path / "snakemake_report.html"
        snakemake(ws, "--report", str(out))
        text = html_lib.unescape(out.read_text())
        for name in figures:
            assert f"{name}.png" in text, name
        assert "Fig. 8: peak-to-peak after n_max shapings" in text
        assert "see summary.html for its caption" not in text  # none fell through
