"""The summary report: one content model rendered as a self-contained HTML file and a PDF.

:func:`write_tables` (``_tables``) gathers the analysis JSONs into the CSV
tables. :func:`build_content` gathers the report's content once (``_content``;
its blocks are plain data with figures already rendered to PNG, ``_model``;
where each cast's loop stands in ``_loop_state``, the first page in
``_first_page``, the appendix in ``_provenance``), and
:func:`write_report` renders it as HTML (``_html``) and PDF (``_pdf``) in the
same order, whichever is written first. Each simulation study is shown through
its own summary view (``_study_views``); ``_figures`` and ``_study_figures``
draw the figures.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from .._lazy import attach

if TYPE_CHECKING:
    from ._content import ReportContent, build_content
    from ._figures import loop_figure, modal_values, track_view
    from ._html import render_html, write_html
    from ._loop_state import CastState, IterationState, loop_states
    from ._model import FigureItem, FileLink, Table, Text, round_to_uncertainty, value_pm
    from ._pdf import layout_pages, write_pdf
    from ._study_figures import (
        budget_figure,
        fig6_model_comparison,
        fig7_tip_paths,
        fig8_sweep,
        fig9_terminal_angle,
        fig10_rebound,
        montecarlo_figure,
        robustness_label,
        robustness_sensitivity,
        save_figure,
    )
    from ._study_views import STUDY_VIEWS, StudyView, register_study_view
    from ._tables import (
        build_tables,
        excluded_takes,
        format_value,
        next_takes,
        write_tables,
    )


__all__ = [
    "STUDY_VIEWS",
    "CastState",
    "FigureItem",
    "FileLink",
    "IterationState",
    "ReportContent",
    "StudyView",
    "Table",
    "Text",
    "budget_figure",
    "build_content",
    "build_tables",
    "excluded_takes",
    "fig6_model_comparison",
    "fig7_tip_paths",
    "fig8_sweep",
    "fig9_terminal_angle",
    "fig10_rebound",
    "format_value",
    "layout_pages",
    "loop_figure",
    "loop_states",
    "modal_values",
    "montecarlo_figure",
    "next_takes",
    "register_study_view",
    "render_html",
    "robustness_label",
    "robustness_sensitivity",
    "round_to_uncertainty",
    "save_figure",
    "track_view",
    "value_pm",
    "write_figures",
    "write_html",
    "write_pdf",
    "write_report",
    "write_tables",
]

__getattr__, __dir__ = attach(__name__, __file__)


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
    from ._content import build_content
    from ._html import write_html
    from ._pdf import write_pdf

    content = build_content(**kwargs)
    write_html(content, html)
    write_pdf(content, pdf)
    if figures_dir is not None:
        write_figures(content, figures_dir)
    return content


def write_figures(content: ReportContent, folder: str | Path) -> list[Path]:
    """Every figure of the content as ``folder/NN-NAME.png`` in report order, atomically."""
    from ..io import atomic_path
    from ._model import FigureItem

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
