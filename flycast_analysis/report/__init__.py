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
    "write_figures",
    "write_html",
    "write_pdf",
    "write_report",
]


def write_report(
    *,
    html: str | Path,
    pdf: str | Path,
    figures_dir: str | Path | None = None,
    **kwargs: Any,
) -> ReportContent:
    """Build the content (keyword arguments of :func:`build_content`); write HTML and PDF.

    With ``figures_dir``, also every figure as ``NN-NAME.png`` (for ``snakemake --report``).
    """
    content = build_content(**kwargs)
    write_html(content, html)
    write_pdf(content, pdf)
    if figures_dir is not None:
        write_figures(content, figures_dir)
    return content


def write_figures(content: ReportContent, folder: str | Path) -> list[Path]:
    """Every figure of the content as ``folder/NN-NAME.png`` in report order, atomically."""
    from ..io.atomic import atomic_path
    from .model import FigureItem

    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    figs = [b for s in content.sections for b in s.blocks if isinstance(b, FigureItem)]
    for i, fig in enumerate(figs, start=1):
        path = out / f"{i:02d}-{fig.name or 'figure'}.png"
        with atomic_path(path) as tmp:
            tmp.write_bytes(fig.png)
        paths.append(path)
    return paths
