"""The report as a reader sees it: headless Chromium at desktop and phone width, PDF pages.

* HTML (playwright driving the system Chromium, no browser download): at
  1280 px and at 390 px (a phone) the page has no horizontal overflow (no
  element reaches past the viewport, no table needs a scroll bar), every
  image is loaded from its data URI, nothing is requested from the network,
  no console error; full-page screenshots are written (and must not be blank).
* the HTML copied alone to an empty folder: every link is an anchor of the
  page or a ``data:`` URI the browser opens (the result tables and sidecars
  are carried in the file), nothing else is requested;
* the figures as drawn: the first page's loop figure, and the tip plots with
  the measurement windows shaded (pixels of the shading's colour in both
  tip panels);
* PDF: pages rendered by pdftoppm, at most MAX_PAGES, none blank, and page 1
  holds the loop figure (pdfimages).

The fabricated results of tests/report_fixtures.py run in seconds; the
``slow`` test does the same on the default workflow run (``snakemake --cores 2``
in a copy of the repo, studies included) and checks that every number of
the first-page table equals the one in ``results/tables/``, and that
``snakemake --report`` shows the same figures, each with its caption.
"""

from __future__ import annotations

import base64
import csv
import html as html_lib
import io
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread
from report_fixtures import ARM_STOP_S, assert_rows_equal_summary, fake_track, make_results

from flycast_analysis.report import track_view, write_report
from flycast_analysis.report._figures import COLOURS, cast_figure

WIDTHS = {"desktop": 1280, "phone": 390}
#: Pages of the PDF at most: the first page (two pages with the takes to record), the
#: takes (a row each: 32 on the default run), each cast's loop files, the studies and the
#: appendix (17 on the default run of 2 casts x 4 iterations x 4 takes).
MAX_PAGES = 20

_LINKS_JS = """async () => {
  const out = [];
  for (const a of document.querySelectorAll('a[href]')) {
    const href = a.getAttribute('href');
    let ok = false, size = -1;
    if (href.startsWith('#')) {
      ok = document.getElementById(href.slice(1)) !== null;
    } else if (href.startsWith('data:')) {
      const r = await fetch(href);
      const b = await r.arrayBuffer();
      ok = r.ok; size = b.byteLength;
    }
    out.push([href.slice(0, 40), a.getAttribute('download'), ok, size]);
  }
  return out;
}"""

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


class TestHtmlAlone:
    def test_no_broken_link_when_copied_alone(self, written, tmp_path):
        """The HTML alone in an empty folder: every link opens, nothing else is fetched."""
        from playwright.sync_api import sync_playwright

        _, html, _, _ = written
        alone = tmp_path / "alone"
        alone.mkdir()
        shutil.copy(html, alone / "summary.html")
        with sync_playwright() as pw:
            browser = pw.chromium.launch(
                executable_path=_chromium(), args=["--no-sandbox", "--disable-gpu"]
            )
            page = browser.new_page()
            requests: list[str] = []
            page.on("request", lambda r: requests.append(r.url))
            page.goto((alone / "summary.html").as_uri(), wait_until="load")
            links = page.evaluate(_LINKS_JS)
            browser.close()
        assert [u for u in requests if not u.startswith("data:")] == [
            (alone / "summary.html").as_uri()
        ]
        broken = [link for link in links if not link[2]]
        assert broken == [], broken
        files = {name: size for href, name, ok, size in links if href.startswith("data:")}
        for name in (
            "peak_to_peak.csv",
            "peak_to_peak_summary.csv",
            "rejected.csv",
            "next_trials.csv",
            "forward_iter0.json",
        ):
            assert files.get(name, 0) > 0, (name, sorted(files))


def _figure_pngs(page: str) -> dict[str, np.ndarray]:
    """The HTML's figures by their title, as RGB arrays."""
    out = {}
    for src, cap in re.findall(
        r'<img src="data:image/png;base64,([^"]+)"[^>]*>\s*<figcaption><strong>(.*?)\.</strong>',
        page,
    ):
        out[html_lib.unescape(cap)] = imread(io.BytesIO(base64.b64decode(src)))[..., :3]
    return out


def _near(img: np.ndarray, rgb: tuple[float, float, float], tol: float = 0.025) -> np.ndarray:
    return np.all(np.abs(img - np.asarray(rgb)) < tol, axis=-1)


class TestFiguresAsDrawn:
    def test_windows_shaded(self, written):
        """Both tip panels of each cast figure carry each take's window, shaded in its colour."""
        _, html, _, _ = written
        figs = _figure_pngs(html.read_text())
        casts = [t for t in figs if t.startswith("Cast '") and "Figs. 12-13" in t]
        assert len(casts) == 2, list(figs)
        for title in casts:
            img = figs[title]
            h, w = img.shape[:2]
            bottom = img[h // 2 :]  # the tip x(t) and y(t) panels
            for colour in (COLOURS["before"], COLOURS["after"]):
                rgb = np.array([int(colour[i : i + 2], 16) / 255 for i in (1, 3, 5)])
                shade = 1 - 0.13 * (1 - rgb)  # alpha 0.13 over white
                for half in (bottom[:, : w // 2], bottom[:, w // 2 :]):
                    frac = float(_near(half, tuple(shade)).mean())
                    assert frac > 0.02, (title, colour, frac)

    def test_window_spans(self, written):
        """The shaded spans run from each take's arm stop for W (known answer of the fixture)."""
        views = [
            ("iteration 0", "a", track_view(fake_track(0.2, ARM_STOP_S[0])), ARM_STOP_S[0]),
            ("iteration 2", "b", track_view(fake_track(0.02, ARM_STOP_S[1])), ARM_STOP_S[1]),
        ]
        fig = cast_figure("forward", views, 1.2)
        ax_x = fig.axes[2]
        spans = sorted((p.get_x(), p.get_x() + p.get_width()) for p in ax_x.patches)
        np.testing.assert_allclose(spans, [(0.8, 2.0), (1.72, 2.92)], atol=1e-9)

    def test_first_page_figure(self, written):
        _, html, _, _ = written
        page = html.read_text()
        first = page.index('<section id="at-a-glance"')
        end = page.index("</section>", first)
        assert page.count("<img ", first, end) == 1
        figs = _figure_pngs(page)
        loop = figs["The loop: peak-to-peak against iteration"]
        star = _near(loop, (0xE6 / 255, 0x9F / 255, 0x00 / 255), 0.05)
        assert star.sum() > 50  # the best iteration's star is drawn


class TestPdfPages:
    def test_pages(self, written, tmp_path):
        _, _, pdf, _ = written
        assert_pages(render_pdf_pages(pdf, tmp_path))

    def test_page_one_holds_the_loop_figure(self, written):
        _, _, pdf, _ = written
        if shutil.which("pdfimages") is None:
            pytest.fail("pdfimages is required: run .ci/install-system-deps")
        listing = subprocess.run(
            ["pdfimages", "-list", str(pdf)], capture_output=True, text=True, check=True
        ).stdout.splitlines()[2:]
        pages = [int(line.split()[0]) for line in listing if line.strip()]
        assert pages.count(1) == 1, listing[:3]


def _first_page_cells(page: str) -> list[list[str]]:
    """The rows of the HTML first-page table (data-key iterations), cells unescaped."""
    m = re.search(r'<table[^>]*data-key="iterations"[^>]*>(.*?)</table>', page, re.S)
    assert m is not None, "no first-page table"
    rows = re.findall(r"<tr>(.*?)</tr>", m.group(1), re.S)
    return [
        [html_lib.unescape(c) for c in re.findall(r"<td[^>]*>(.*?)</td>", r, re.S)]
        for r in rows[1:]
    ]


@pytest.mark.slow
@pytest.mark.workflow
class TestDefaultRun:
    def test_default_workflow_report(self, tmp_path):
        from workflow_helpers import REPO, snakemake
        from workflow_helpers import copy_repo as _copy_repo

        ws = _copy_repo(tmp_path / "ws", REPO / "config" / "config.yaml")
        snakemake(ws)
        pages = render_pdf_pages(ws / "reports" / "summary.pdf", tmp_path)
        assert_pages(pages)
        page = (ws / "reports" / "summary.html").read_text()
        with open(ws / "results/tables/peak_to_peak_summary.csv", newline="") as fh:
            summ = {(r["cast"], r["iteration"]): r for r in csv.DictReader(fh)}
        ours = [r for r in _first_page_cells(page) if r[3] != "no take yet"]
        assert {(r[0], r[1]) for r in ours} == set(summ)
        assert_rows_equal_summary(ours, summ)
        n_img = page.count('<img src="data:image/png;base64,')
        assert n_img >= 10  # the loop, two casts, ω_n/ζ, two casts' wrists, the studies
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
