"""The PDF report: the content model set as flowing A4 pages with matplotlib alone.

Blocks are laid out top to bottom in the order of the content (the same as
the HTML): headings, wrapped paragraphs, tables (column widths measured with
the Agg renderer, long cells wrapped, long tables continued on the next page
with their header), figures (the block's PNG placed at the text width, with
the caption below). Each section starts a page. Every page is a new
:class:`~matplotlib.figure.Figure` made here, so nothing in the content is
changed by writing the PDF.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from functools import lru_cache
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import RendererAgg
from matplotlib.backends.backend_pdf import PdfPages
from matplotlib.figure import Figure
from matplotlib.font_manager import FontProperties
from matplotlib.image import imread
from matplotlib.patches import Rectangle

from ..io import atomic_path
from ._model import Block, FigureItem, Heading, Links, ReportContent, Table, Text

PAGE_W, PAGE_H = 8.27, 11.69  # A4 portrait [in]
MARGIN_X, MARGIN_TOP, MARGIN_BOTTOM = 0.6, 0.65, 0.6  # [in]
TEXT_W = PAGE_W - 2 * MARGIN_X  # [in]
BODY_PT, TABLE_PT, CAPTION_PT = 9.0, 7.5, 7.5  # font sizes [pt]
LINE = 1.3  # line height / font size
CELL_PAD = 0.05  # [in] each side of a cell
_ACCENT = "#0072b2"

_RENDERER = RendererAgg(100, 100, 72)  # 72 dpi: a measured width in pixels is in points


@lru_cache(maxsize=20000)
def _width_in(text: str, size: float, bold: bool = False) -> float:
    """Width of one line of text [in] (DejaVu Sans, measured with Agg)."""
    prop = FontProperties(size=size, weight="bold" if bold else "normal")
    w, _, _ = _RENDERER.get_text_width_height_descent(text, prop, ismath=False)
    return float(w) / 72.0


def _wrap(text: str, width_in: float, size: float, bold: bool = False) -> list[str]:
    """Greedy word wrap to ``width_in``; a word longer than a line is cut.

    Each line takes words while they fit. A line's width only grows as words
    are added (the glyphs before are not moved), so the break is found by
    testing near a guess from the characters' mean width instead of after
    every word: a measurement costs ~0.6 ms, and long reports measure
    thousands of lines. The lines are those of adding one word at a time.
    """

    def fits(line: str) -> bool:
        return _width_in(line, size, bold) <= width_in

    lines: list[str] = []
    per_char = _width_in("x" * 20, size, bold) / 20.0  # [in], then the last full line's
    for para in text.split("\n"):
        words = para.split(" ")
        line, i = "", 0
        while i < len(words):
            built = _joined(line, words, i)
            # the most words from i that fit after ``line``: a guess from the mean width
            # of a character, then one word at a time to the break
            room = max(0.0, width_in / per_char - len(line))
            j = i
            while j < len(words) and len(built[j + 1 - i]) - len(line) <= room:
                j += 1
            j = max(j, i + 1)
            while j > i and not fits(built[j - i]):
                j -= 1
            while j < len(words) and fits(built[j + 1 - i]):
                j += 1
            if j == len(words):
                line = built[j - i]
                break
            if built[j - i]:
                lines.append(built[j - i])
                per_char = _width_in(built[j - i], size, bold) / len(built[j - i])
            word = words[j]
            while not fits(word) and len(word) > 1:
                lo, hi = 1, len(word) - 1  # the longest head that fits, at least one character
                while lo < hi:
                    mid = (lo + hi + 1) // 2
                    if fits(word[:mid]):
                        lo = mid
                    else:
                        hi = mid - 1
                lines.append(word[:lo])
                word = word[lo:]
            line, i = word, j + 1
        lines.append(line)
    return lines


def _joined(line: str, words: list[str], i: int) -> list[str]:
    """The line after adding words[i:], one word at a time: element k has k words added.

    As typed: a word after an empty line starts it, else it follows a space.
    """
    out = [line]
    for word in words[i:]:
        line = f"{line} {word}" if line else word
        out.append(line)
    return out


def _line_h(size: float) -> float:
    return size * LINE / 72.0


class _Pages:
    """A cursor over pages: ``y`` is the distance from the page top [in]."""

    def __init__(self, title: str) -> None:
        self.title = title
        self.pages: list[Figure] = []
        self.fig: Figure | None = None
        self.y = MARGIN_TOP

    def new_page(self) -> Figure:
        fig = Figure(figsize=(PAGE_W, PAGE_H))
        n = len(self.pages) + 1
        if n > 1:
            fig.text(MARGIN_X / PAGE_W, 1 - 0.35 / PAGE_H, self.title, fontsize=7, color="0.5")
        fig.text(
            1 - MARGIN_X / PAGE_W, 0.3 / PAGE_H, f"page {n}", fontsize=7, color="0.5", ha="right"
        )
        self.pages.append(fig)
        self.fig = fig
        self.y = MARGIN_TOP
        return fig

    @property
    def room(self) -> float:
        return PAGE_H - MARGIN_BOTTOM - self.y

    def need(self, h: float) -> Figure:
        if self.fig is None or h > self.room:
            self.new_page()
        assert self.fig is not None
        return self.fig

    def text(
        self,
        text: str,
        size: float = BODY_PT,
        *,
        bold: bool = False,
        color: str = "0.1",
        x: float = MARGIN_X,
        width: float = TEXT_W,
        after: float = 0.08,
    ) -> None:
        """Wrapped text; a paragraph may continue on the next page."""
        lh = _line_h(size)
        for line in _wrap(text, width, size, bold):
            fig = self.need(lh)
            fig.text(
                x / PAGE_W,
                1 - self.y / PAGE_H,
                line,
                fontsize=size,
                va="top",
                weight="bold" if bold else "normal",
                color=color,
                parse_math=False,
            )
            self.y += lh
        self.y += after


def _col_widths(table: Table, width: float, size: float) -> list[float]:
    """Column widths [in]: natural widths, the widest capped (water-filling) to fit ``width``."""
    cols = len(table.columns)
    nat = []
    for j in range(cols):
        cells = [table.columns[j], *(r[j] for r in table.rows)]
        w = max(_width_in(c, size, bold=(i == 0)) for i, c in enumerate(cells))
        nat.append(w + 2 * CELL_PAD)
    if sum(nat) <= width:
        return nat
    lo, hi = 0.0, max(nat)
    for _ in range(40):  # the cap c with sum(min(nat, c)) = width
        c = 0.5 * (lo + hi)
        if sum(min(n, c) for n in nat) > width:
            hi = c
        else:
            lo = c
    return [min(n, lo) for n in nat]


def _draw_rows(
    pages: _Pages,
    table: Table,
    rows: Sequence[tuple[str, ...]],
    x0: float,
    width: float,
    size: float,
    *,
    repeat_title: str,
) -> None:
    widths = _col_widths(Table(table.title, table.columns, tuple(rows)), width, size)
    lh = _line_h(size)

    def cells_lines(cells: Sequence[str], bold: bool) -> list[list[str]]:
        return [_wrap(c, w - 2 * CELL_PAD, size, bold) for c, w in zip(cells, widths, strict=True)]

    head = cells_lines(table.columns, True)
    head_h = max(len(c) for c in head) * lh + 2 * CELL_PAD

    def draw(cells: list[list[str]], h: float, bold: bool) -> None:
        fig = pages.fig
        assert fig is not None
        top = pages.y
        if bold:
            fig.patches.append(
                Rectangle(
                    (x0 / PAGE_W, 1 - (top + h) / PAGE_H),
                    sum(widths) / PAGE_W,
                    h / PAGE_H,
                    transform=fig.transFigure,
                    facecolor="#e8eff6",
                    edgecolor="none",
                )
            )
        x = x0
        for lines, w in zip(cells, widths, strict=True):
            fig.text(
                (x + CELL_PAD) / PAGE_W,
                1 - (top + CELL_PAD) / PAGE_H,
                "\n".join(lines),
                fontsize=size,
                va="top",
                linespacing=LINE,
                parse_math=False,
                weight="bold" if bold else "normal",
            )
            x += w
        y_line = 1 - (top + h) / PAGE_H
        fig.lines.append(
            _hline(fig, x0 / PAGE_W, (x0 + sum(widths)) / PAGE_W, y_line, 0.8 if bold else 0.3)
        )
        pages.y += h

    first = True
    for row in rows:
        lines = cells_lines(row, False)
        h = max(len(c) for c in lines) * lh + 2 * CELL_PAD
        if first or h > pages.room:
            if not first or head_h + h > pages.room:
                pages.new_page()
                if not first:
                    pages.text(repeat_title, size, bold=True, color="0.35", x=x0, width=width)
            draw(head, head_h, True)
            first = False
        draw(lines, h, False)
    if first:  # a table with no row: its header only
        pages.need(head_h)
        draw(head, head_h, True)


def _hline(fig: Figure, x0: float, x1: float, y: float, lw: float):  # type: ignore[no-untyped-def]
    from matplotlib.lines import Line2D

    return Line2D([x0, x1], [y, y], transform=fig.transFigure, color="0.55", lw=lw)


def _table(pages: _Pages, table: Table) -> None:
    pages.need(_line_h(BODY_PT) + 4 * _line_h(TABLE_PT))
    pages.text(table.title, BODY_PT, bold=True, after=0.03)
    _draw_rows(
        pages,
        table,
        table.rows,
        MARGIN_X,
        TEXT_W,
        TABLE_PT,
        repeat_title=f"{table.title} (continued)",
    )
    pages.y += 0.05
    if table.note:
        pages.text(table.note, CAPTION_PT, color="0.35")
    pages.y += 0.1


def _figure_size(item: FigureItem) -> tuple[float, float, float]:
    """(width, height, height with the caption) of a figure on the page [in]."""
    img = imread(io.BytesIO(item.png), format="png")
    h_px, w_px = img.shape[:2]
    w = TEXT_W * item.width_frac
    h = w * h_px / w_px
    max_h = 0.52 * (PAGE_H - MARGIN_TOP - MARGIN_BOTTOM)
    if h > max_h:
        w, h = w * max_h / h, max_h
    cap_lines = len(_wrap(f"{item.title}. {item.caption}", TEXT_W, CAPTION_PT))
    return w, h, h + cap_lines * _line_h(CAPTION_PT) + 0.15


def _min_height(block: Block | None) -> float:
    """The least room a block needs to start on a page [in] (a heading is kept with it)."""
    if isinstance(block, FigureItem):
        return _figure_size(block)[2]
    if isinstance(block, Table):
        return _line_h(BODY_PT) + 4 * (_line_h(TABLE_PT) + 2 * CELL_PAD)
    return 3 * _line_h(BODY_PT)


def _figure(pages: _Pages, item: FigureItem) -> None:
    img = imread(io.BytesIO(item.png), format="png")
    w, h, total = _figure_size(item)
    fig = pages.need(total)
    x = MARGIN_X + (TEXT_W - w) / 2
    ax = fig.add_axes((x / PAGE_W, 1 - (pages.y + h) / PAGE_H, w / PAGE_W, h / PAGE_H))
    ax.imshow(np.asarray(img), interpolation="none", aspect="auto")
    ax.set_axis_off()
    pages.y += h + 0.06
    pages.text(f"{item.title}. {item.caption}", CAPTION_PT, color="0.25", after=0.2)


def _block(pages: _Pages, block: Block, following: Block | None = None) -> None:
    if isinstance(block, Heading):
        pages.need(_line_h(11) + 0.2 + _min_height(following))  # keep it with what follows
        pages.y += 0.08
        pages.text(block.text, 11, bold=True, color="#0b4f7c", after=0.06)
    elif isinstance(block, Text):
        if block.style == "lead":
            pages.text(block.text, 10, color="0.05", after=0.15)
        else:
            pages.text(
                block.text,
                CAPTION_PT if block.style == "note" else BODY_PT,
                color="0.35" if block.style == "note" else "0.1",
            )
    elif isinstance(block, Table):
        _table(pages, block)
    elif isinstance(block, Links):
        pages.text(f"{block.title}: {_links_text(block)}", CAPTION_PT, color="0.35", after=0.15)
    else:
        _figure(pages, block)


def _links_text(block: Links) -> str:
    """The files of a Links block as one line: ``folder/: a.json, b.json`` when they share it.

    The PDF cannot carry the files (the HTML does), so it names where they are.
    """
    items = block.items
    folders = {str(Path(i.path).parent) for i in items}
    if len(folders) == 1 and all(i.label == Path(i.path).name for i in items):
        return f"{folders.pop()}/: " + ", ".join(i.label for i in items)
    return "; ".join(
        i.path if i.label == Path(i.path).name else f"{i.label} ({i.path})" for i in items
    )


def layout_pages(content: ReportContent) -> list[Figure]:
    """The report as page figures, in the content's order (each section on a new page)."""
    pages = _Pages(content.title)
    for i, sec in enumerate(content.sections):
        pages.new_page()
        if i == 0:
            pages.text(content.title, 16, bold=True, after=0.02)
            pages.text(content.subtitle, BODY_PT, color="0.35", after=0.12)
        pages.text(sec.title, 13, bold=True, color=_ACCENT, after=0.1)
        for k, block in enumerate(sec.blocks):
            _block(pages, block, sec.blocks[k + 1] if k + 1 < len(sec.blocks) else None)
    return pages.pages


def write_pdf(content: ReportContent, path: str | Path) -> int:
    """Write the report PDF atomically; return the number of pages."""
    pages = layout_pages(content)
    with atomic_path(path) as tmp:
        # No creation date: the same content gives the same bytes.
        with PdfPages(tmp, metadata={"Title": content.title, "CreationDate": None}) as pdf:
            for fig in pages:
                pdf.savefig(fig)
    return len(pages)
