"""Header of an OptiTrack Motive CSV export: line 1 metadata and the descriptor rows.

Private helper of :mod:`flycast_analysis.io` (the public reader). It turns
the lines before the data block into plain Python values; it knows nothing of
pandas. The format and its quirks are described in ``docs/formats/motive.md``;
section numbers below refer to it.

Layout (section 1)::

    line 1     Format Version,1.25,Take Name,...       key/value pairs
    line 2     (empty, or only commas after a spreadsheet re-save)
    line 3..   ,Type,... ,Name,... ,ID,... ,Parent,... (1.25) ,,<component>...
    line k     Frame,Time (Seconds),<axis>...          the axis row
    line k+1.. one row per exported frame

Descriptor rows are found by their column-B label, never by position; format
1.21 has no labels and its four rows are taken in order (Type, Name, ID,
component).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field

from ..errors import MotiveFormatError

#: Descriptor-row labels (column B, compared case-insensitively) -> role.
DESCRIPTOR_LABELS = {"type": "type", "name": "name", "id": "id", "parent": "parent"}
#: Role order of the unlabelled descriptor rows of format 1.21.
UNLABELLED_ORDER = ("type", "name", "id", "component")
#: Safety bound on the number of header lines scanned for the axis row.
MAX_HEADER_LINES = 256


@dataclass(frozen=True)
class ColumnInfo:
    """What the descriptor rows say about one file column (0-based ``index``)."""

    index: int
    type: str
    name: str
    id: str
    parent: str
    component: str
    axis: str


@dataclass
class Header:
    """Everything above the data block."""

    metadata: dict[str, str]
    metadata_lines: int  # always 1
    columns: list[ColumnInfo]  # one per file column, index 0 (Frame) included
    n_cols: int  # width of the widest descriptor row (trailing empties stripped)
    axis_line: int  # 1-based line number of the Frame row
    encoding: str
    warnings: list[str] = field(default_factory=list)


def column_letter(index: int) -> str:
    """Spreadsheet letter of a 0-based column index (0 -> 'A', 26 -> 'AA')."""
    letters = ""
    n = index + 1
    while n > 0:
        n, rem = divmod(n - 1, 26)
        letters = chr(65 + rem) + letters
    return letters


def format_error(path: str, line: int | None, message: str) -> MotiveFormatError:
    """A :class:`MotiveFormatError` whose text starts with the file (and line)."""
    where = f"{path}: line {line}" if line is not None else path
    return MotiveFormatError(f"{where}: {message}")


def shorten(text: str, limit: int = 40) -> str:
    """``repr`` of ``text`` cut to ``limit`` characters, safe for one-line messages."""
    return repr(text if len(text) <= limit else text[:limit] + "...")


def decode_line(raw: bytes, encoding: str) -> tuple[str, str]:
    """Decode one line, falling back from UTF-8 to cp1252; return (text, encoding used).

    Raises ``UnicodeDecodeError`` if neither works.
    """
    if encoding == "utf-8":
        try:
            return raw.decode("utf-8"), "utf-8"
        except UnicodeDecodeError:
            pass
    return raw.decode("cp1252"), "cp1252"


def split_cells(text: str, path: str, line: int) -> list[str]:
    """Split one line with the csv module (quote-aware) and strip trailing empty cells."""
    try:
        rows = list(csv.reader([text], strict=False))
    except csv.Error as exc:
        raise format_error(path, line, f"unreadable CSV row ({exc})") from None
    cells = rows[0] if rows else []
    while cells and cells[-1] == "":
        cells.pop()
    return cells


def parse_header(buf: bytes, path: str) -> tuple[Header, int]:
    """Parse line 1 and the descriptor rows.

    Parameters
    ----------
    buf : bytes
        The whole file, BOM removed, lines ending in LF or CRLF (no lone CR).
    path : str
        File name used in messages.

    Returns
    -------
    header : Header
    data_offset : int
        Byte offset in ``buf`` of the first line after the Frame row.

    Raises
    ------
    MotiveFormatError
        Not a Motive export with header information, no Frame row, missing or
        duplicated descriptor rows, undecodable text.
    """
    encoding = "utf-8"
    pos = 0
    line_no = 0
    rows: list[tuple[int, list[str]]] = []
    axis: list[str] | None = None
    metadata_cells: list[str] = []
    while pos < len(buf) or line_no == 0:
        end = buf.find(b"\n", pos)
        if end < 0:
            end = len(buf)
        line_no += 1
        raw = buf[pos:end]
        if raw.endswith(b"\r"):
            raw = raw[:-1]
        pos = end + 1
        try:
            text, encoding = decode_line(raw, encoding)
        except UnicodeDecodeError:
            raise format_error(path, line_no, "not text (neither UTF-8 nor cp1252)") from None
        cells = split_cells(text, path, line_no)
        if line_no == 1:
            first = cells[0] if cells else ""
            if not raw:
                raise format_error(path, 1, "empty file (or empty first line): not a Motive CSV")
            if first.strip() != "Format Version":
                raise format_error(
                    path,
                    1,
                    # no content quoted: a file that is not a take may be anything
                    # (a link to a system file, a private document)
                    "not a Motive CSV export with header information (the first cell is "
                    "not 'Format Version'); export with 'Header information' on",
                )
            metadata_cells = cells
            continue
        if not any(cells):
            continue  # blank line, or a row of empty cells (spreadsheet padding)
        first = cells[0].strip()
        if first == "Frame":
            axis = cells
            break
        if first != "":
            raise format_error(
                path,
                line_no,
                f"expected a descriptor row (empty column A) or the 'Frame' row, "
                f"found first cell {shorten(cells[0])}",
            )
        rows.append((line_no, cells))
        if line_no > MAX_HEADER_LINES:
            break
    if axis is None:
        raise format_error(
            path, None, f"no 'Frame' row after the descriptor rows (read {line_no} lines)"
        )
    if len(axis) < 2 or not axis[1].strip().startswith("Time"):
        got = axis[1] if len(axis) > 1 else ""
        raise format_error(
            path, line_no, f"the Frame row must have 'Time' in column B, found {shorten(got)}"
        )
    metadata, warnings = _parse_metadata(metadata_cells)
    roles = _assign_roles(rows, path, warnings)
    n_cols = max([len(axis)] + [len(cells) for _, cells in rows])
    columns = _columns(roles, axis, n_cols)
    _check_roles(roles, columns, path, line_no, warnings)
    header = Header(
        metadata=metadata,
        metadata_lines=1,
        columns=columns,
        n_cols=n_cols,
        axis_line=line_no,
        encoding=encoding,
        warnings=warnings,
    )
    return header, min(pos, len(buf))


def _parse_metadata(cells: list[str]) -> tuple[dict[str, str], list[str]]:
    """Line 1 as key/value pairs (cells 0/1, 2/3, ...); empty trailing pairs ignored."""
    metadata: dict[str, str] = {}
    warnings: list[str] = []
    for i in range(0, len(cells), 2):
        key = cells[i].strip()
        value = cells[i + 1] if i + 1 < len(cells) else ""
        if not key:
            if value.strip():
                warnings.append(f"line 1: value {shorten(value)} without a key ignored")
            continue
        if key in metadata:
            warnings.append(f"line 1: duplicate key {key!r}; the first value is kept")
            continue
        metadata[key] = value
    return metadata, warnings


def _assign_roles(
    rows: list[tuple[int, list[str]]], path: str, warnings: list[str]
) -> dict[str, list[str]]:
    """Map each descriptor row to its role: by label (1.22+), else by order (1.21)."""
    labelled = any(
        len(cells) > 1 and cells[1].strip().lower() in DESCRIPTOR_LABELS for _, cells in rows
    )
    roles: dict[str, list[str]] = {}
    if not labelled:
        if not rows:
            return roles
        if len(rows) != len(UNLABELLED_ORDER):
            lines = ", ".join(str(n) for n, _ in rows)
            raise format_error(
                path,
                rows[0][0],
                f"found {len(rows)} descriptor rows without labels (lines {lines}); "
                "expected 4 (Type, Name, ID, component) as in format 1.21",
            )
        for role, (_, cells) in zip(UNLABELLED_ORDER, rows, strict=True):
            roles[role] = cells
        return roles
    seen: dict[str, int] = {}
    for line_no, cells in rows:
        label = cells[1].strip() if len(cells) > 1 else ""
        role = DESCRIPTOR_LABELS.get(label.lower(), "component" if label == "" else "")
        if not role:
            # A row a newer Motive may add: ignored, as the version check warns.
            warnings.append(f"line {line_no}: unknown descriptor row {shorten(label)} ignored")
            continue
        if role in seen:
            what = "component (unlabelled)" if role == "component" else repr(label)
            raise format_error(
                path, line_no, f"second {what} descriptor row (the first is line {seen[role]})"
            )
        seen[role] = line_no
        roles[role] = cells
    return roles


def _columns(roles: dict[str, list[str]], axis: list[str], n_cols: int) -> list[ColumnInfo]:
    def cell(role: str, j: int) -> str:
        cells = roles.get(role, [])
        return cells[j].strip() if j < len(cells) else ""

    cols = []
    for j in range(n_cols):
        cols.append(
            ColumnInfo(
                index=j,
                type=cell("type", j) if j >= 2 else "",
                name=cell("name", j) if j >= 2 else "",
                id=cell("id", j) if j >= 2 else "",
                parent=cell("parent", j) if j >= 2 else "",
                component=cell("component", j) if j >= 2 else "",
                axis=axis[j].strip() if j < len(axis) else "",
            )
        )
    return cols


def _check_roles(
    roles: dict[str, list[str]],
    columns: list[ColumnInfo],
    path: str,
    axis_line: int,
    warnings: list[str],
) -> None:
    """Refuse a header whose data columns lack a Type, Name or component row."""
    data = columns[2:]
    described = [c for c in data if c.name or c.component or c.id or c.parent]
    if "type" not in roles:
        if described:
            raise format_error(
                path, axis_line, "no 'Type' descriptor row, but columns carry names or components"
            )
        return
    if not any(c.type for c in data):
        return  # zero assets: nothing else is needed
    for role, label in (("name", "'Name'"), ("component", "component (unlabelled)")):
        if role not in roles:
            raise format_error(path, axis_line, f"no {label} descriptor row above the Frame row")
    if "id" not in roles:
        warnings.append("no 'ID' descriptor row; asset IDs are empty")
