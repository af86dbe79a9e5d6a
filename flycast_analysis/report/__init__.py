"""The summary report: one content model rendered as a self-contained HTML file and a PDF.

:func:`build_content` gathers the content once (:mod:`.content`; its blocks
are plain data, figures already rendered to PNG, :mod:`.model`), and
:func:`write_report` renders it as HTML (:mod:`.html`) and PDF (:mod:`.pdf`)
in the same order, whichever is written first. Each simulation study is
shown through its own summary view (:mod:`.study_views`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .content import ReportContent, build_content
from .html import render_html, write_html
from .pdf import layout_pages, write_pdf
from .study_views import STUDY_VIEWS, StudyView, register_study_view

__all__ = [
    "STUDY_VIEWS",
    "ReportContent",
    "StudyView",
    "build_content",
    "layout_pages",
    "register_study_view",
    "render_html",
    "write_html",
    "write_pdf",
    "write_report",
]


def write_report(*, html: str | Path, pdf: str | Path, **kwargs: Any) -> ReportContent:
    """Build the content (keyword arguments of :func:`build_content`); write HTML and PDF."""
    content = build_content(**kwargs)
    write_html(content, html)
    write_pdf(content, pdf)
    return content
