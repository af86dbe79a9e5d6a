"""Bounded, strict reading of the CSV tables of numbers the robot trajectory files are.

Every trajectory file the package reads (the canonical trajectory CSV of
``_trajectory``, the controller CSV of ``_robot_formats``) goes through here:

* :func:`read_capped` refuses a file that is not a regular file or is larger
  than the caller's byte bound *before* reading it (a FIFO or ``/dev/zero``
  never blocks or fills memory), and :func:`count_rows` counts its lines
  before anything is parsed, so a file with too many rows is refused in
  milliseconds, naming the file and the bound.
* :func:`split_header` splits off the header line (a UTF-8 BOM is dropped);
  every line, the header's too, is at most :data:`MAX_LINE_BYTES` long.
* :func:`parse_rows` parses the data rows into float64: a fast path
  (numpy's C ``loadtxt``) for a clean table, and, when it refuses anything,
  a careful path (the ``csv`` module, one field at a time) that gives the
  one-line message naming the row, line, column and value. The careful path
  decides what is accepted; the fast one is only trusted when it gives the
  same table shape (it skips blank lines, which the careful path refuses).

Quirks: a quoted number (``"1.5"``) is accepted (the careful path), a blank
line inside the table is not, trailing blank lines are dropped; ``nan`` and
``inf`` parse but are refused as not finite.
"""

from __future__ import annotations

import csv
import io
import math
import os
import stat
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import TrajectoryError, is_machine_error

_F64 = NDArray[np.float64]
_BOM = b"\xef\xbb\xbf"
#: Longest line [bytes]: a trajectory row is ~160 bytes (10 fields of up to 24 characters
#: and extra columns fit hundreds of times); a longer line is refused before it is parsed
#: (a 20 MB cell made Python's float() take 0.3 GB).
MAX_LINE_BYTES = 65_536


def read_capped(path: str | Path, what: str, max_bytes: int, bound_name: str) -> bytes:
    """The bytes of ``path``, refusing a non-regular file or one above ``max_bytes`` unread.

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        What the file is, for messages (``trajectory``, ``sidecar``).
    max_bytes : int
        Largest size accepted [bytes].
    bound_name : str
        The constant holding the bound, named in the message.

    Raises
    ------
    TrajectoryError
        Unreadable, not a regular file, or too large; the message names the file.
    OSError
        A failure of the machine (disk, memory), re-raised for the CLI's exit code 74.
    """
    p = Path(path)
    try:
        st = os.stat(p)
        if not stat.S_ISREG(st.st_mode):
            raise TrajectoryError(f"{p}: cannot read {what}: not a regular file")
        if st.st_size > max_bytes:
            raise TrajectoryError(
                f"{p}: {what} file of {st.st_size} bytes, above the bound of {max_bytes} bytes "
                f"({bound_name})"
            )
        with open(p, "rb") as fh:
            # read(n) allocates n bytes first: ask for the size stat gave, then (if the
            # file grew since) for the rest up to the bound
            want = min(st.st_size, max_bytes) + 1
            data = fh.read(want)
            if len(data) == want:
                data += fh.read(max_bytes + 1 - len(data))
    except OSError as exc:
        if is_machine_error(exc):
            raise
        raise TrajectoryError(f"{p}: cannot read {what}: {exc.strerror or exc}") from None
    if len(data) > max_bytes:  # grew while we read it
        raise TrajectoryError(
            f"{p}: {what} file above the bound of {max_bytes} bytes ({bound_name})"
        )
    return data


def count_rows(data: bytes) -> int:
    """Number of lines of ``data`` after trailing blank lines are dropped (the header counts)."""
    body = data.rstrip(b"\r\n")
    return body.count(b"\n") + 1 if body else 0


def split_header(data: bytes, where: str) -> tuple[list[str], bytes]:
    """The header fields (stripped) and the bytes after the header line.

    Raises TrajectoryError for an empty file or a header the ``csv`` module cannot read.
    """
    if data.startswith(_BOM):
        data = data[len(_BOM) :]
    end = data.find(b"\n")
    line, body = (data, b"") if end < 0 else (data[:end], data[end + 1 :])
    if len(line) > MAX_LINE_BYTES:
        raise TrajectoryError(
            f"{where}: line 1: {len(line)} bytes, above the bound of {MAX_LINE_BYTES} bytes "
            "(MAX_LINE_BYTES)"
        )
    text = line.decode("utf-8", errors="replace").rstrip("\r")
    if not text.strip() and not body.strip():
        raise TrajectoryError(f"{where}: empty file")
    try:
        fields = next(csv.reader([text]), [])
    except csv.Error as exc:
        raise TrajectoryError(f"{where}: line 1: unreadable header ({exc})") from None
    return [f.strip() for f in fields], body


def parse_rows(
    body: bytes, n_fields: int, usecols: Sequence[int], names: Sequence[str], where: str
) -> _F64:
    """Parse the data rows after the header into an array of the ``usecols`` columns.

    Parameters
    ----------
    body : bytes
        The file after its header line.
    n_fields : int
        Fields every row must have (the header's).
    usecols : sequence of int
        Field indices to return, in order.
    names : sequence of str
        The column name of each of ``usecols``, for messages.
    where : str
        The file, put in front of every message.

    Returns
    -------
    ndarray, shape (rows, len(usecols))
        Finite float64 values.

    Raises
    ------
    TrajectoryError
        No data rows, a row with another number of fields, a field that is
        not a number or not finite; the message names the row (1 for the
        first data row), its file line and the column.
    """
    body = body.rstrip(b"\r\n")
    if not body.strip():
        raise TrajectoryError(f"{where}: no data rows after the header")
    n_rows = body.count(b"\n") + 1
    _check_line_lengths(body, where)
    table = _parse_fast(body, n_fields, n_rows)
    if table is None:
        return _parse_careful(body, n_fields, n_rows, usecols, names, where)
    out = np.ascontiguousarray(table[:, list(usecols)])
    bad = np.argwhere(~np.isfinite(out))
    if bad.size:  # the first in row order, as the careful path would find it
        r, c = (int(x) for x in bad[0])
        raise TrajectoryError(
            f"{where}: row {r + 1} (line {r + 2}), column {names[c]}: not finite: "
            f"{float(out[r, c])!r}"
        )
    return out


def _check_line_lengths(body: bytes, where: str) -> None:
    """Refuse a data line above MAX_LINE_BYTES (one vectorised scan for the newlines)."""
    nl = np.flatnonzero(np.frombuffer(body, dtype=np.uint8) == 10)
    lengths = np.diff(nl, prepend=-1, append=len(body)) - 1
    k = int(np.argmax(lengths))
    if lengths[k] > MAX_LINE_BYTES:
        raise TrajectoryError(
            f"{where}: row {k + 1} (line {k + 2}): {int(lengths[k])} bytes, above the bound of "
            f"{MAX_LINE_BYTES} bytes (MAX_LINE_BYTES)"
        )


def _parse_fast(body: bytes, n_fields: int, n_rows: int) -> _F64 | None:
    """numpy's C parser on a clean table; None when it refuses or skipped a line."""
    if b'"' in body:  # quoting: the csv module's business
        return None
    end = body.find(b"\n")
    if body[: end if end >= 0 else len(body)].count(b",") != n_fields - 1:
        return None  # a first row of another width: loadtxt would parse all of it first
    try:
        table = np.loadtxt(
            io.BytesIO(body), delimiter=",", comments=None, dtype=np.float64, ndmin=2,
            encoding="utf-8",
        )  # fmt: skip
    except (ValueError, UnicodeDecodeError):
        return None
    # loadtxt skips blank lines; a table of another shape goes the careful way
    return table if table.shape == (n_rows, n_fields) else None


def _parse_careful(
    body: bytes,
    n_fields: int,
    n_rows: int,
    usecols: Sequence[int],
    names: Sequence[str],
    where: str,
) -> _F64:
    """One field at a time, for the message naming the first bad row, line and column.

    Lines end in LF or CRLF; a bare CR inside a line is refused (the csv
    module's "new-line character seen in unquoted field"), so that a file
    cannot pass the row bound (:func:`count_rows` counts LF) with CR-separated rows.
    """
    # one line at a time (decoding the whole text into a StringIO costs 4 bytes a character)
    reader = csv.reader(ln.decode("utf-8", errors="replace") + "\n" for ln in body.split(b"\n"))
    out = np.empty((n_rows, len(usecols)), dtype=np.float64)
    r = 0
    try:
        for r, fields in enumerate(reader, start=1):
            if len(fields) != n_fields:
                raise TrajectoryError(
                    f"{where}: row {r} (line {r + 1}): {len(fields)} fields, the header has "
                    f"{n_fields}"
                )
            for c, i in enumerate(usecols):
                try:
                    v = float(fields[i])
                except ValueError:
                    raise TrajectoryError(
                        f"{where}: row {r} (line {r + 1}), column {names[c]}: "
                        f"not a number: {fields[i]!r:.40}"
                    ) from None
                if not math.isfinite(v):
                    raise TrajectoryError(
                        f"{where}: row {r} (line {r + 1}), column {names[c]}: not finite: {v!r}"
                    )
                out[r - 1, c] = v
    except csv.Error as exc:
        raise TrajectoryError(f"{where}: row {r + 1} (line {r + 2}): unreadable ({exc})") from None
    return out[:r]
