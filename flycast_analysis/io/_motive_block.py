"""The data block of a Motive CSV export: one row per frame, parsed to float64.

Private helper of :mod:`flycast_analysis.io`. The parsers give the same
result:

* a numpy fast path for the common case (a block of at most
  :data:`NUMPY_PATH_MAX_BYTES` holding nothing but decimal numbers, commas,
  blanks and line ends, every line exactly the header's width): empty cells
  become ``nan`` text, then numpy's C text reader (``numpy.loadtxt``) reads
  it. It imports no pandas, which costs more than the whole analysis of a
  short take.
* a pandas fast path: ``pandas.read_csv`` (C engine, no quoting) on the raw
  bytes with an explicit column count and numeric columns required, then cheap
  checks (row count, comma count) that prove every row has the header's width; if
  rows are padded or blank lines occur, a numpy scan of the line widths.
* a careful path: the csv module row by row, each cell matched against a
  strict number syntax. It runs when the fast path is not applicable or
  finds anything wrong, and it raises the error for the *first* bad line in
  the file, naming line, column and text.

Rules shared by both (``docs/formats/motive.md`` sections 1, 4 and 8):
empty cell -> NaN; only plain decimal numbers, optionally padded with
spaces or tabs, are accepted (no ``nan``,
``inf``, hex, thousands separators); a value that overflows float64 is an
error; a row with fewer cells than the header is a truncated export (error);
extra cells are allowed only if empty (spreadsheet padding); an empty line
or a row whose used cells are all empty is skipped.
"""

from __future__ import annotations

import csv
import io
import re
import warnings
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from ._motive_header import format_error, shorten

#: Strict decimal number syntax: what pandas' C parser accepts as a finite float64
#: (after stripping _SPACES), so both paths agree (the fuzz tests check it). Written
#: without overlapping quantifiers (``\d+(\.\d*)?``, not ``\d+\.?\d*``) so that a
#: failing match is linear in the cell length, never quadratic.
NUMBER_RE = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")
_SPACES = " \t\v\f"
_NUM = r"[ \t\v\f]*[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?[ \t\v\f]*"
#: A line of numbers and empty cells only (the common case of the careful path).
_LINE_RE = re.compile(rf"(?:{_NUM})?(?:,(?:{_NUM})?)*")
_INF = float("inf")
#: The bytes of a block the numpy fast path reads (any other byte: the other paths).
_NUMERIC_BYTES = b"0123456789+-.eE, \t\r\n"
#: Largest block read by the numpy fast path [bytes]. Measured (a 20-marker take
#: at 120 Hz, CRLF, 2 % empty cells): numpy 4.8 ms against pandas 2.7 ms (once
#: imported) at 0.25 MB, 92 against 23 ms at 5 MB (the "nan" substitution costs
#: as much as numpy's reading); importing pandas costs about 0.5 s. So the numpy
#: path reads the takes of up to a few minutes, and the longer ones, where
#: pandas' speed pays its import, go to pandas (which reads the bytes in place).
NUMPY_PATH_MAX_BYTES = 4 << 20


def parse_block(
    buf: bytes,
    offset: int,
    first_line: int,
    n_cols: int,
    used: list[int],
    encoding: str,
    path: str,
    describe: Callable[[int], str],
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Parse the data lines into an (N, len(used)) float64 array.

    Parameters
    ----------
    buf : bytes
        The whole file (LF or CRLF line ends).
    offset : int
        Byte offset of the data block (the line after the Frame row).
    first_line : int
        1-based file line number of the first data line; ``first_line - 1``
        lines precede ``offset``.
    n_cols : int
        Number of columns the header describes (every row must have at least these).
    used : list of int
        0-based column indices to parse (Frame, Time and the data columns), increasing.
    encoding : str
        Text encoding chosen for the header (for the careful path).
    path : str
        File name for messages.
    describe : callable
        Column index -> human description for messages.

    Returns
    -------
    values : ndarray of float64, shape (N, len(used))
    lines : ndarray of int64, shape (N,)
        1-based file line number of each returned row.

    Raises
    ------
    MotiveFormatError
        Truncated row, non-empty cell beyond the header, non-numeric or
        non-finite cell, empty Frame cell; the message names line and column.
    """
    result = _parse_exact(buf, offset, first_line, n_cols, used)
    if result is None:
        result = _parse_padded(buf[offset:], first_line, n_cols, used)
    if result is not None:
        return result
    return _parse_careful(buf[offset:], first_line, n_cols, used, encoding, path, describe)


def _read_floats(
    buf: bytes, skip: int, names: int, used: list[int], *, exact: bool
) -> NDArray[np.float64] | None:
    """pandas C parser; ``None`` on any tokenizing or conversion failure.

    Types are inferred (about twice as fast as ``dtype=float64`` in pandas 3)
    and then checked: a used column that is not numeric holds text, and the
    careful path will name the cell.
    """
    import pandas as pd  # here: a plain Motive take is read by _numpy_floats

    try:
        with warnings.catch_warnings():
            # Mixed chunk types (DtypeWarning) end in an object column, refused below.
            warnings.simplefilter("ignore", pd.errors.DtypeWarning)
            warnings.simplefilter("ignore", pd.errors.ParserWarning)
            frame = pd.read_csv(
                io.BytesIO(buf),  # shares the bytes, no copy
                skiprows=skip,  # physical lines, as counted by parse_header
                header=None,
                names=list(range(names)),
                usecols=None if exact else used,
                index_col=False,
                engine="c",
                keep_default_na=False,
                na_values=[""],
                skip_blank_lines=True,
                quoting=csv.QUOTE_NONE,
            )
    except (ValueError, OverflowError):
        return None
    if exact and len(used) != names:
        frame = frame.iloc[:, used]
    if any(dt.kind not in "fiu" for dt in frame.dtypes):
        return None
    values = frame.to_numpy(dtype=np.float64)
    # The caller scales and blanks in place; a copy-on-write view may be read-only.
    return values if values.flags.writeable else values.copy()


def _numpy_floats(block: bytes, n_cols: int) -> NDArray[np.float64] | None:
    """numpy's C reader on a block of plain numbers, ``n_cols`` per line; ``None`` if not that.

    Only digits, signs, points, exponent letters, commas, blanks and line ends
    may occur, so no text that is not a number (``nan``, ``inf``, hex) can be
    read as one; a cell that is still no number (``1e``, ``1.2.3``, blanks
    only), a line of another width or a blank line gives ``None`` (the other
    paths decide). numpy rounds every number correctly, as Python's ``float``
    (the careful path) does; pandas' parser gives the same bits for the short
    decimals Motive writes (checked on every test fixture, CRLF and empty
    cells included), and may differ in the last bit beyond about 15 digits.
    """
    if len(block) > NUMPY_PATH_MAX_BYTES or block.translate(None, _NUMERIC_BYTES):
        return None
    if b"\r" in block:
        block = block.replace(b"\r\n", b"\n")
    text = block.decode("ascii")
    if ",," in text or ",\n" in text or "\n," in text or text.startswith(",") or text.endswith(","):
        # empty cells -> "nan" (two passes: a run of k commas needs both)
        text = text.replace(",,", ",nan,").replace(",,", ",nan,")
        text = text.replace("\n,", "\nnan,").replace(",\n", ",nan\n")
        head = "nan" if text.startswith(",") else ""
        text = head + text + ("nan" if text.endswith(",") else "")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # "input contained no data"
            values = np.loadtxt(
                io.StringIO(text), delimiter=",", dtype=np.float64, comments=None, ndmin=2
            )
    except ValueError:
        return None
    return values if values.shape[1] == n_cols else None


def _finish(
    values: NDArray[np.float64], line_nos: NDArray[np.int64]
) -> tuple[NDArray[np.float64], NDArray[np.int64]] | None:
    """Drop rows of empty cells; ``None`` if a value is infinite or a Frame cell empty."""
    if values.shape[0] != line_nos.size:
        return None
    if values.size:
        # fmax/fmin ignore NaN: one pass each, no temporary arrays.
        if (
            np.fmax.reduce(values, axis=None) == np.inf
            or np.fmin.reduce(values, axis=None) == -np.inf
        ):
            return None
    no_frame = np.flatnonzero(np.isnan(values[:, 0]))
    if no_frame.size == 0:
        return values, line_nos
    if not np.isnan(values[no_frame]).all():
        return None  # an empty Frame cell in a row with data
    keep = np.ones(values.shape[0], dtype=bool)
    keep[no_frame] = False
    return values[keep], line_nos[keep]


def _parse_exact(
    buf: bytes, offset: int, first_line: int, n_cols: int, used: list[int]
) -> tuple[NDArray[np.float64], NDArray[np.int64]] | None:
    """The common case: every line exactly ``n_cols`` cells, no blank lines (Motive output).

    pandas refuses rows wider than ``names`` (except the first, checked here),
    so "no row wider" plus "total commas = rows * (n_cols - 1)" proves every
    row has exactly ``n_cols`` cells without a per-line scan.
    """
    size = len(buf) - offset
    n_lines = buf.count(b"\n", offset) + (0 if size == 0 or buf.endswith(b"\n") else 1)
    first_end = buf.find(b"\n", offset)
    if n_lines == 0 or buf.count(b",", offset, first_end if first_end >= 0 else len(buf)) != (
        n_cols - 1
    ):
        return None
    values = _numpy_floats(buf[offset:], n_cols)
    if values is not None:
        # column-major, as pandas gives it: the same layout, the same sums to the bit
        values = np.asfortranarray(values[:, used] if len(used) != n_cols else values)
    else:
        values = _read_floats(buf, first_line - 1, n_cols, used, exact=True)
    if values is None or values.shape[0] != n_lines:
        return None  # blank lines, or a failure the other parsers will locate
    if buf.count(b",", offset) != n_lines * (n_cols - 1):
        return None
    return _finish(values, first_line + np.arange(n_lines, dtype=np.int64))


def _parse_padded(
    block: bytes, first_line: int, n_cols: int, used: list[int]
) -> tuple[NDArray[np.float64], NDArray[np.int64]] | None:
    """Per-line widths with numpy (padding, blank lines); ``None`` when anything looks wrong."""
    arr = np.frombuffer(block, dtype=np.uint8)
    newlines = np.flatnonzero(arr == 10)
    starts = np.concatenate(([0], newlines + 1))
    ends = np.concatenate((newlines, [arr.size]))
    if starts[-1] == arr.size:  # the block ends with a newline
        starts, ends = starts[:-1], ends[:-1]
    ends = ends - (arr[np.maximum(ends - 1, 0)] == 13) * (ends > starts)  # CRLF
    line_nos = first_line + np.arange(starts.size, dtype=np.int64)
    nonblank = ends > starts
    starts, ends, line_nos = starts[nonblank], ends[nonblank], line_nos[nonblank]
    if starts.size == 0:
        return np.empty((0, len(used))), np.empty(0, dtype=np.int64)
    commas = np.flatnonzero(arr == 44)
    first_comma = np.searchsorted(commas, starts)
    counts = np.searchsorted(commas, ends) - first_comma + 1
    if counts.min() < n_cols:
        return None  # truncated row: the careful path names it
    wide = np.flatnonzero(counts > n_cols)
    if wide.size:
        # Extra cells must all be empty: after the n_cols-th field only commas remain.
        last = commas[first_comma[wide] + n_cols - 1]
        if np.any(ends[wide] - last != counts[wide] - n_cols):
            return None
    values = _read_floats(block, 0, int(counts.max()), used, exact=False)
    if values is None:
        return None
    return _finish(values, line_nos)


def _parse_careful(
    block: bytes,
    first_line: int,
    n_cols: int,
    used: list[int],
    encoding: str,
    path: str,
    describe: Callable[[int], str],
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Row-by-row parse; raises at the first bad line.

    A line that is entirely numbers and commas (one regex match) is split on
    commas; any other line goes through the csv module and a per-cell check,
    which names the bad cell.
    """
    rows: list[list[float]] = []
    lines: list[int] = []
    nan = float("nan")
    for k, raw in enumerate(block.split(b"\n")):
        line = first_line + k
        if raw.endswith(b"\r"):
            raw = raw[:-1]
        if not raw:
            continue
        try:
            text = raw.decode(encoding)
        except UnicodeDecodeError:
            try:
                text = raw.decode("cp1252")
            except UnicodeDecodeError:
                raise format_error(path, line, "not text (neither UTF-8 nor cp1252)") from None
        plain = _LINE_RE.fullmatch(text) is not None
        if plain:
            cells = text.split(",")
        else:
            try:
                parsed = list(csv.reader([text], strict=False))
            except csv.Error as exc:
                raise format_error(path, line, f"unreadable CSV row ({exc})") from None
            cells = parsed[0] if parsed else []
        if len(cells) < n_cols:
            raise format_error(
                path,
                line,
                f"truncated row: {len(cells)} cells, the header has {n_cols} "
                "(an interrupted or cut export?)",
            )
        for j in range(n_cols, len(cells)):
            if cells[j].strip():
                raise format_error(
                    path,
                    line,
                    f"{describe(j)}: cell {shorten(cells[j])} beyond the last header column",
                )
        if plain:
            row = [float(cells[j]) if cells[j] else nan for j in used]
        else:
            row = [_cell_value(cells[j], j, path, line, describe) for j in used]
        if _INF in row or -_INF in row:
            j = used[row.index(_INF) if _INF in row else row.index(-_INF)]
            raise format_error(
                path, line, f"{describe(j)}: value {shorten(cells[j])} overflows float64"
            )
        if all(v != v for v in row):
            continue  # a row of empty cells
        if row[0] != row[0]:
            raise format_error(path, line, f"{describe(used[0])}: empty Frame cell")
        rows.append(row)
        lines.append(line)
    values = np.array(rows, dtype=np.float64).reshape(len(rows), len(used))
    return values, np.array(lines, dtype=np.int64)


def _cell_value(cell: str, j: int, path: str, line: int, describe: Callable[[int], str]) -> float:
    if cell == "":
        return float("nan")
    if NUMBER_RE.fullmatch(cell.strip(_SPACES)) is None:
        raise format_error(path, line, f"{describe(j)}: non-numeric cell {shorten(cell)}")
    return float(cell)
