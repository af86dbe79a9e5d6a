"""The report's content model: sections of blocks, plain data rendered by both writers.

A :class:`ReportContent` holds only strings, tuples and PNG bytes: every
matplotlib figure is rendered to PNG when its block is made
(:func:`figure_block`), so the HTML and the PDF writers read the same
immutable content and neither can change what the other draws, whichever
runs first.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass, field
from typing import Any, Literal

from matplotlib.figure import Figure

#: Resolution of the report's own figures [dots per inch] (HTML image and PDF page).
FIGURE_DPI = 150

#: Cell texts a reader would take for missing data; no table cell may be one of these.
PLACEHOLDERS: frozenset[str] = frozenset({"", "…", "...", "nan", "none", "null", "-", "—"})


@dataclass(frozen=True)
class Text:
    """A paragraph; ``style`` ``lead`` for the first page's answer, ``note`` for small print."""

    text: str
    style: Literal["body", "lead", "note"] = "body"


@dataclass(frozen=True)
class Heading:
    """A sub-heading inside a section (one study, one cast, one trajectory)."""

    text: str


@dataclass(frozen=True)
class Table:
    """A table of formatted cells.

    Attributes
    ----------
    title : str
        Shown above the table.
    columns : tuple of str
        Column headers (units in brackets).
    rows : tuple of tuple of str
        Cells, already formatted; none may be a placeholder (:data:`PLACEHOLDERS`).
    note : str
        One or two lines below the table (definitions, sources).
    key : str
        A stable identifier (tests and the HTML ``data-key``), e.g. ``at-a-glance``.
    """

    title: str
    columns: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    note: str = ""
    key: str = ""


@dataclass(frozen=True)
class FigureItem:
    """A figure as PNG bytes, with a caption and the alt text of the HTML image.

    ``width_frac`` is the fraction of the text width the PDF gives it; ``name``
    a stable file-name stem (``cast-forward``, ``study-sweep``) for the figure
    files of ``snakemake --report`` (captions in ``workflow/report/figure.rst``).
    """

    title: str
    png: bytes
    caption: str = ""
    alt: str = ""
    width_frac: float = 1.0
    name: str = ""


@dataclass(frozen=True)
class Links:
    """Files the reader may open (full sidecars, tables); paths relative to the run folder."""

    title: str
    items: tuple[tuple[str, str], ...]  # (label, path)


Block = Text | Heading | Table | FigureItem | Links


@dataclass
class Section:
    """A titled list of blocks; ``appendix`` sections come last in both files."""

    title: str
    blocks: list[Block] = field(default_factory=list)
    key: str = ""
    appendix: bool = False


@dataclass
class ReportContent:
    """Everything the report shows, in order (the first section is the first page)."""

    title: str
    subtitle: str
    sections: list[Section]


def render_png(fig: Figure, dpi: int = FIGURE_DPI) -> bytes:
    """PNG bytes of a matplotlib figure (no Software/date metadata: same figure, same bytes)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, metadata={"Software": None})
    return buf.getvalue()


def figure_block(
    title: str,
    fig: Figure,
    caption: str,
    alt: str = "",
    width_frac: float = 1.0,
    name: str = "",
) -> FigureItem:
    """Render ``fig`` once and wrap it as a block (the figure is not kept)."""
    return FigureItem(
        title, render_png(fig), caption, alt or f"{title}. {caption}", width_frac, name
    )


def fmt(v: Any, digits: int = 4) -> str:
    """A number with ``digits`` significant digits; text as is; ``"not available"`` for None/NaN."""
    if v is None:
        return "not available"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return f"{v:.{digits}g}" if math.isfinite(v) else "not available"
    return str(v)


def fixed(v: Any, decimals: int) -> str:
    """A number with a fixed number of decimals (``"not available"`` for None/NaN)."""
    if isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v):
        return f"{v:.{decimals}f}"
    return "not available"


def pct(fraction: Any, decimals: int = 1) -> str:
    """A fraction as a signed percent change: 0.87 -> ``−87.0 %`` (a reduction)."""
    if isinstance(fraction, int | float) and not isinstance(fraction, bool):
        if math.isfinite(fraction):
            return f"{-100.0 * fraction:+.{decimals}f} %".replace("-", "−")
    return "not available"


def is_placeholder(cell: str) -> bool:
    """True for a cell a reader would take for missing data (see :data:`PLACEHOLDERS`)."""
    return cell.strip().lower() in PLACEHOLDERS
