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
from pathlib import Path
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
class FileLink:
    """One file the reader may open, with its bytes so the HTML can carry it.

    Attributes
    ----------
    label : str
        What the file is ("peak-to-peak per take").
    path : str
        The file, relative to the run folder (printed beside the link).
    data : bytes or None
        The file's bytes, embedded in the HTML as a ``data:`` link (so the HTML
        sent alone is whole); None if the file was absent when the report was
        built (then the path is printed, not linked).
    media_type : str
        The MIME type of ``data`` (``text/csv``, ``application/json``).
    """

    label: str
    path: str
    data: bytes | None = None
    media_type: str = "text/plain"


@dataclass(frozen=True)
class Links:
    """Files the reader may open (full sidecars, tables), embedded in the HTML."""

    title: str
    items: tuple[FileLink, ...]


def file_link(label: str, path: str | Path) -> FileLink:
    """A :class:`FileLink` to ``path`` with its bytes read now (None if it is absent)."""
    p = Path(path)
    media = {".csv": "text/csv", ".json": "application/json"}.get(p.suffix, "text/plain")
    data = p.read_bytes() if p.is_file() else None
    return FileLink(label, p.as_posix(), data, media)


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


def round_to_uncertainty(value: Any, uncertainty: Any) -> tuple[str, str]:
    """``value`` and ``uncertainty`` as texts with the digits the uncertainty supports.

    Parameters
    ----------
    value : float
        The value (a mean) [any unit].
    uncertainty : float
        Its uncertainty (a standard deviation or error) [same unit]; NaN, None
        or 0 when there is none.

    Returns
    -------
    value_text, uncertainty_text : str
        The uncertainty rounded to one or two significant digits and the value
        to the same decimal place: ``(0.0286, 0.00047)`` -> ``("0.0286",
        "0.0005")``. Without an uncertainty the value has 3 significant digits
        and the uncertainty text is ``""`` (``"0"`` for an uncertainty of 0).
        ``("not available", "")`` for a value that is not a finite number.

    Notes
    -----
    The Particle Data Group's rule (Review of Particle Physics, "Rounding"):
    the three leading digits of the uncertainty decide; 100-354: two
    significant digits, 355-949: one, 950-999: rounded up to 1000 with two
    (so 0.00097 is written 0.0010).
    """
    if not _finite(value):
        return "not available", ""
    v = float(value)
    if not _finite(uncertainty) or float(uncertainty) <= 0:
        zero = _finite(uncertainty) and float(uncertainty) == 0
        return f"{v:.3g}", ("0" if zero else "")
    u = abs(float(uncertainty))
    e = math.floor(math.log10(u))
    lead = round(u / 10.0 ** (e - 2))  # the three leading digits, 100 ... 1000
    if lead >= 1000:  # 999.6 rounds to 1000: one decade up
        e, lead = e + 1, 100
    if lead >= 950:
        u, e, digits = 10.0 ** (e + 1), e + 1, 2
    else:
        digits = 2 if lead < 355 else 1
    decimals = digits - 1 - e
    return _at_decimals(v, decimals), _at_decimals(u, decimals)


def _finite(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _at_decimals(v: float, decimals: int) -> str:
    """``v`` rounded to ``decimals`` places (negative: to tens, hundreds ...); no ``-0``."""
    if decimals > 0:
        text = f"{round(v, decimals):.{decimals}f}"
    else:
        text = f"{round(v, decimals):.0f}"
    return "0" + text[2:] if text.startswith("-0") and float(text) == 0 else text


def value_pm(value: Any, uncertainty: Any) -> str:
    """``"0.0286 ± 0.0005"`` (:func:`round_to_uncertainty`); the value alone without one."""
    v, u = round_to_uncertainty(value, uncertainty)
    return f"{v} ± {u}" if u else v


def is_placeholder(cell: str) -> bool:
    """True for a cell a reader would take for missing data (see :data:`PLACEHOLDERS`)."""
    return cell.strip().lower() in PLACEHOLDERS
