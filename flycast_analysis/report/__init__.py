"""The summary report: tables, figures (matplotlib), a self-contained HTML file and a PDF.

:func:`write_report` gathers the content once (:mod:`.content`) and renders it
twice, as HTML (:mod:`.html`) and as PDF (:mod:`.pdf`), so both say the same.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .content import ReportContent, build_content
from .html import write_html
from .pdf import write_pdf

__all__ = ["ReportContent", "build_content", "write_report"]


def write_report(*, html: str | Path, pdf: str | Path, **kwargs: Any) -> ReportContent:
    """Build the content (keyword arguments of :func:`build_content`); write HTML and PDF."""
    content = build_content(**kwargs)
    # The HTML first: writing the PDF pages adds captions to the figures.
    write_html(content, html)
    write_pdf(content, pdf)
    return content
