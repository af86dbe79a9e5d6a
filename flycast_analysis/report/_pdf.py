"""The PDF report: the same content as the HTML, one matplotlib page per figure or table.

Text and tables are drawn with matplotlib (``Axes.table``), long tables over
several pages, so the PDF needs nothing but matplotlib.
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from pathlib import Path

from matplotlib.backends.backend_pdf import PdfPages
from matplotlib.figure import Figure

from ..io import atomic_path
from . import _figures as F
from ._content import FigureItem, ReportContent, Table, Text

#: Table rows per PDF page.
ROWS_PER_PAGE = 28
_PAGE = (11.0, 8.5)  # US letter, landscape [in]


def _wrap(cell: str, width: int) -> str:
    return "\n".join(textwrap.wrap(cell, width)) if len(cell) > width else cell


def _table_pages(table: Table, section: str) -> list[Figure]:
    pages = []
    rows = list(table.rows) or [tuple("" for _ in table.columns)]
    width = max(12, 160 // max(1, len(table.columns)))
    for start in range(0, len(rows), ROWS_PER_PAGE):
        chunk = rows[start : start + ROWS_PER_PAGE]
        fig = Figure(figsize=_PAGE)
        ax = fig.add_axes((0.04, 0.06, 0.92, 0.80))
        ax.set_axis_off()
        more = (
            f" (rows {start + 1}-{start + len(chunk)} of {len(rows)})"
            if len(rows) > ROWS_PER_PAGE
            else ""
        )
        fig.text(0.04, 0.95, section, fontsize=10, color="0.4")
        fig.text(0.04, 0.91, table.title + more, fontsize=13, weight="bold")
        tab = ax.table(
            cellText=[[_wrap(str(c), width) for c in r] for r in chunk],
            colLabels=list(table.columns),
            loc="upper left",
            cellLoc="left",
        )
        tab.auto_set_font_size(False)
        tab.set_fontsize(9 if len(table.columns) <= 6 else 7)
        tab.auto_set_column_width(list(range(len(table.columns))))
        tab.scale(1.0, 1.4)
        if table.note:
            fig.text(0.04, 0.02, table.note, fontsize=8, color="0.3")
        pages.append(fig)
    return pages


def _text_page(title: str, section: str, paragraphs: Sequence[str]) -> Figure:
    fig = Figure(figsize=_PAGE)
    fig.text(0.04, 0.95, section, fontsize=10, color="0.4")
    fig.text(0.04, 0.90, title, fontsize=16, weight="bold")
    body = "\n\n".join("\n".join(textwrap.wrap(p, 120)) for p in paragraphs)
    fig.text(0.04, 0.84, body, fontsize=10, va="top")
    return fig


def _pages(content: ReportContent) -> list[Figure]:
    pages = [_text_page(content.title, "", [s.title for s in content.sections])]
    for sec in content.sections:
        texts = [b.text for b in sec.blocks if isinstance(b, Text)]
        if texts:
            pages.append(_text_page(sec.title, "", texts))
        for block in sec.blocks:
            if isinstance(block, Table):
                pages.extend(_table_pages(block, sec.title))
            elif isinstance(block, FigureItem):
                if block.figure is not None:
                    fig = block.figure
                else:
                    assert block.png is not None
                    fig = F.image_figure(block.png, block.title)
                if block.caption:
                    fig.text(
                        0.01,
                        0.002,
                        "\n".join(textwrap.wrap(block.caption, 180)),
                        fontsize=7,
                        color="0.3",
                        va="bottom",
                    )
                pages.append(fig)
    return pages


def write_pdf(content: ReportContent, path: str | Path) -> int:
    """Write the report PDF atomically; return the number of pages."""
    pages = _pages(content)
    with atomic_path(path) as tmp:
        # No creation date: the same content gives the same bytes.
        with PdfPages(tmp, metadata={"Title": content.title, "CreationDate": None}) as pdf:
            for fig in pages:
                pdf.savefig(fig)
    return len(pages)
