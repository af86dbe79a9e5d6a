"""The self-contained HTML report: one file, inline CSS, figures as base64 PNG data URIs.

No script, no external URL: the file opens offline in any browser.
"""

from __future__ import annotations

import base64
import io
from pathlib import Path
from typing import Any

import jinja2

from ..io import write_text_atomic
from ._content import FigureItem, ReportContent, Table, Text

#: PNG resolution of the report's own figures [dots per inch].
PNG_DPI = 90


def figure_png(item: FigureItem, dpi: int = PNG_DPI) -> bytes:
    """The PNG bytes of a figure block (rendered, or as the study wrote it)."""
    if item.png is not None:
        return item.png
    if item.figure is None:
        raise ValueError(f"figure {item.title!r} has neither a figure nor a PNG")
    buf = io.BytesIO()
    # No Software/date metadata: the same figure gives the same bytes.
    item.figure.savefig(buf, format="png", dpi=dpi, metadata={"Software": None})
    return buf.getvalue()


def _block(block: Text | Table | FigureItem) -> dict[str, Any]:
    if isinstance(block, Text):
        return {"kind": "text", "text": block.text}
    if isinstance(block, Table):
        return {
            "kind": "table",
            "title": block.title,
            "columns": block.columns,
            "rows": block.rows,
            "note": block.note,
        }
    png = base64.b64encode(figure_png(block)).decode("ascii")
    return {"kind": "figure", "title": block.title, "caption": block.caption, "png_b64": png}


def render_html(content: ReportContent) -> str:
    """The report as one HTML document (autoescaped)."""
    env = jinja2.Environment(
        loader=jinja2.PackageLoader("flycast_analysis.report", "templates"),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
    )
    sections = [
        {"title": s.title, "blocks": [_block(b) for b in s.blocks]} for s in content.sections
    ]
    ctx = {"title": content.title, "sections": sections}
    return env.get_template("summary.html.j2").render(content=ctx)


def write_html(content: ReportContent, path: str | Path) -> None:
    """Write :func:`render_html` to ``path`` atomically."""
    write_text_atomic(path, render_html(content))
