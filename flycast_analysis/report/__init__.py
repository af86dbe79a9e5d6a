"""The summary report: tables, figures (matplotlib), a self-contained HTML file and a PDF.

:func:`write_tables` (``_tables``) gathers the analysis JSONs into the CSV
tables. :func:`write_report` gathers the content once (``_content``, figures in
``_figures``) and renders it twice, as HTML (``_html``) and as PDF (``_pdf``),
so both say the same. ``_study_figures`` draws the simulation studies' figures.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from .._lazy import attach

if TYPE_CHECKING:
    from ._content import FigureItem, ReportContent, Table, Text, build_content, table3
    from ._figures import modal_values, track_view
    from ._html import render_html
    from ._study_figures import (
        fig6_model_comparison,
        fig7_tip_paths,
        fig8_sweep,
        fig9_terminal_angle,
        fig10_rebound,
        robustness_sensitivity,
        save_figure,
    )
    from ._tables import (
        build_tables,
        format_value,
        parse_trial_name,
        read_trials_sheet,
        trial_metadata,
        write_tables,
    )


__all__ = [
    "FigureItem",
    "ReportContent",
    "Table",
    "Text",
    "build_content",
    "build_tables",
    "fig6_model_comparison",
    "fig7_tip_paths",
    "fig8_sweep",
    "fig9_terminal_angle",
    "fig10_rebound",
    "format_value",
    "modal_values",
    "parse_trial_name",
    "read_trials_sheet",
    "render_html",
    "robustness_sensitivity",
    "save_figure",
    "table3",
    "track_view",
    "trial_metadata",
    "write_report",
    "write_tables",
]

__getattr__, __dir__ = attach(__name__, __file__)


def write_report(*, html: str | Path, pdf: str | Path, **kwargs: Any) -> ReportContent:
    """Build the content (keyword arguments of :func:`build_content`); write HTML and PDF."""
    from ._content import build_content
    from ._html import write_html
    from ._pdf import write_pdf

    content = build_content(**kwargs)
    # The HTML first: writing the PDF pages adds captions to the figures.
    write_html(content, html)
    write_pdf(content, pdf)
    return content
