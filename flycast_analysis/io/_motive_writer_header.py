"""The header rows of a synthetic Motive CSV export (docs/formats/motive.md sections 2-3).

:func:`header_lines` writes line 1 (the take's metadata as key/value pairs)
to the ``Frame`` row: the Type, Name and ID rows (and, for format 1.25,
Parent), the value-kind row and the axis row, one column per exported value
of each :data:`Block`. IDs are deterministic hashes of the asset, so the same
export gives the same bytes.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ConfigError

#: One exported asset: (Type, Name, value kinds, axes, values (frames x columns)
#: in the file's length unit).
Block = tuple[str, str, list[str], list[str], NDArray[np.float64]]


def _motive_id(kind: str, name: str, version: str) -> str:
    """A deterministic, Motive-looking ID: 32 hex digits (1.25: two halves joined by ':')."""
    h = hashlib.sha256(f"{kind}/{name}".encode()).hexdigest().upper()[:32]
    return f'"{h[:16]}:{h[16:]}"' if version == "1.25" else f'"{h}"'


def _capture_time(t: _dt.datetime) -> str:
    # Motive: "2019-09-18 04.30.02.695 PM" (12-hour clock, ms, AM/PM).
    return t.strftime("%Y-%m-%d %I.%M.%S.") + f"{t.microsecond // 1000:03d} " + t.strftime("%p")


def header_lines(
    blocks: Sequence[Block],
    *,
    format_version: str,
    unit_name: str,
    rate_hz: float,
    n_frames: int,
    take_name: str | None,
    capture_start: _dt.datetime,
    capture_start_frame: int,
) -> list[str]:
    """Lines 1 to the ``Frame`` row (docs/formats/motive.md sections 2-3)."""
    name = take_name or capture_start.strftime("Take %Y-%m-%d %I.%M.%S %p")
    for text, what in ((name, "take name"), *((b[1], "asset name") for b in blocks)):
        if any(c in text for c in ',"\r\n'):
            raise ConfigError(f"{what} {text!r} may not contain commas, quotes or line breaks")
    meta = [
        ("Format Version", format_version),
        ("Take Name", name),
        ("Take Notes", ""),
        ("Capture Frame Rate", f"{rate_hz:.6f}"),
        ("Export Frame Rate", f"{rate_hz:.6f}"),
        ("Capture Start Time", _capture_time(capture_start)),
        ("Capture Start Frame", str(int(capture_start_frame))),
        ("Total Frames in Take", str(n_frames)),
        ("Total Exported Frames", str(n_frames)),
        ("Rotation Type", "Quaternion"),
        ("Length Units", unit_name),
        ("Coordinate Space", "Global"),
    ]

    def row(a: str, b: str, per_col: Iterable[str]) -> str:
        return ",".join([a, b, *per_col])

    def each(f: Any) -> list[str]:
        return [f(b) for b in blocks for _ in b[2]]

    lines = [
        ",".join(x for kv in meta for x in kv),
        "",
        row("", "Type", each(lambda b: b[0])),
        row("", "Name", each(lambda b: b[1])),
        row("", "ID", each(lambda b: _motive_id(b[0], b[1], format_version))),
    ]
    if format_version == "1.25":
        lines.append(row("", "Parent", each(lambda b: "")))
    lines.append(row("", "", [c for b in blocks for c in b[2]]))
    lines.append(row("Frame", "Time (Seconds)", [c for b in blocks for c in b[3]]))
    return lines
