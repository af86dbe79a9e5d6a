"""The self-contained HTML report: one file, inline CSS, figures as base64 PNG data URIs.

No script, no external URL and no link to another file: the file opens
offline in any browser, and sent alone (by mail, to a phone) it is whole, as
the result tables and sidecars it links are embedded as ``data:`` links
that download the file under its own name. Tables
are responsive: on a narrow screen (a phone, under 700 px) a narrow table
stays a grid in a smaller font and a wide one becomes one card of
``column: value`` lines per row (:func:`fits_phone`), so nothing overflows.
"""

from __future__ import annotations

import base64
from pathlib import Path
from typing import Any

import jinja2

from ..io import write_text_atomic
from ._model import Block, FigureItem, FileLink, Heading, Links, ReportContent, Table, Text


def _data_uri(item: FileLink) -> str | None:
    """The file as a ``data:`` URI (base64), or None if it was not embedded."""
    if item.data is None:
        return None
    return f"data:{item.media_type};base64,{base64.b64encode(item.data).decode('ascii')}"


#: Heuristic: the width a table may need at most to stay a table on a phone [characters]
#: (a 390 px screen at the phone font, 6.5 px a character, minus the cell padding).
PHONE_TABLE_CHARS = 44


def fits_phone(table: Table) -> bool:
    """True if the table is narrow enough to stay a grid on a phone; else it becomes cards.

    A heuristic: per column the longer of its header's longest word and its
    longest cell, plus 2 characters of padding, summed over the columns.
    """
    total = 0
    for j, head in enumerate(table.columns):
        word = max((len(w) for w in head.split()), default=0)
        cell = max((len(r[j]) for r in table.rows), default=0)
        total += max(word, cell) + 2
    return total <= PHONE_TABLE_CHARS


def _block(block: Block) -> dict[str, Any]:
    if isinstance(block, Text):
        return {"kind": "text", "text": block.text, "style": block.style}
    if isinstance(block, Heading):
        return {"kind": "heading", "text": block.text}
    if isinstance(block, Table):
        return {
            "kind": "table",
            "title": block.title,
            "columns": block.columns,
            "rows": block.rows,
            "note": block.note,
            "key": block.key,
            # On a phone: a grid if it fits, else cards (a key/value table without labels).
            "phone": "fits"
            if fits_phone(block)
            else ("cards pairs" if len(block.columns) == 2 else "cards"),
        }
    if isinstance(block, Links):
        return {
            "kind": "links",
            "title": block.title,
            # (label, data URI or None, download name, path shown)
            "links": [(i.label, _data_uri(i), Path(i.path).name, i.path) for i in block.items],
        }
    assert isinstance(block, FigureItem)
    return {
        "kind": "figure",
        "title": block.title,
        "caption": block.caption,
        "alt": block.alt or block.title,
        "png_b64": base64.b64encode(block.png).decode("ascii"),
        # The PDF's share of the text width, as the image's largest width on a wide screen.
        "max_width_pct": round(100 * min(1.0, max(0.3, block.width_frac))),
    }


def render_html(content: ReportContent) -> str:
    """The report as one HTML document (autoescaped), whole by itself (module docstring)."""
    env = jinja2.Environment(
        loader=jinja2.PackageLoader("flycast_analysis.report", "templates"),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
    )
    sections = [
        {
            "title": s.title,
            "key": s.key or f"s{i + 1}",
            "appendix": s.appendix,
            "blocks": [_block(b) for b in s.blocks],
        }
        for i, s in enumerate(content.sections)
    ]
    ctx = {"title": content.title, "subtitle": content.subtitle, "sections": sections}
    return env.get_template("summary.html.j2").render(content=ctx)


def write_html(content: ReportContent, path: str | Path) -> None:
    """Write :func:`render_html` to ``path`` atomically."""
    write_text_atomic(path, render_html(content))
