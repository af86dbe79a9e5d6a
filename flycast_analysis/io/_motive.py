"""Read OptiTrack Motive CSV exports (format versions 1.21 to 1.25).

:func:`read_motive_csv` returns the take as a DataFrame in SI units plus a
:class:`MotiveMeta`. The format, its versions and the quirks handled here are
documented in ``docs/formats/motive.md``. Private
helpers: :mod:`._motive_header` (line 1 and the descriptor rows),
:mod:`._motive_layout` (assets, field checks, unit scales) and
:mod:`._motive_block` (the data block: numpy and pandas fast paths and a
careful path that names the bad line and column); :mod:`._motive_take` (the
take as arrays, :func:`read_motive_take`, which imports no pandas).

Quirks handled (Notes of :func:`read_motive_csv` give the rules)
----------------------------------------------------------------
* UTF-8 BOM; cp1252 fallback for names; CRLF, LF or CR line ends.
* 1.21: unlabelled descriptor rows, ``Frame,Time``, ``Error Per Marker``.
* 1.24: a ``TimeCode`` (string) column before the data columns: ignored.
* 1.25: the ``Parent`` descriptor row.
* Spreadsheet re-saves: rows padded with empty cells, ``120`` for ``120.000000``,
  trimmed zeros, unquoted IDs.
* ``Time`` column rounded to milliseconds (late 1.23): time comes from Frame.
* Edited takes with jumps in the Frame column: reported as ``frame_gaps``.
* A rigid body reading exactly zero in every rotation and position value:
  not tracked (NaN).
* Zero-asset exports: an empty-column DataFrame with a valid time index.
"""

from __future__ import annotations

import math
import os
import re
import stat
from dataclasses import asdict, dataclass
from datetime import datetime
from decimal import Decimal, InvalidOperation
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..errors import TrackError
from ._motive_block import parse_block
from ._motive_header import format_error, parse_header, shorten
from ._motive_layout import (
    MARKER_TYPES_LOWER,
    MotiveAsset,
    blank_zero_poses,
    build_layout,
    describe,
)
from ._motive_take import MotiveTake, column_keys, column_values

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "MotiveMeta",
    "list_markers",
    "marker_positions",
    "read_motive_csv",
    "read_motive_take",
]

#: ``Length Units`` value (lower case) -> metres per unit.
LENGTH_SCALE_TO_M = {"meters": 1.0, "centimeters": 0.01, "millimeters": 0.001}
OLDEST_VERSION = Decimal("1.21")
NEWEST_VERSION = Decimal("1.25")
#: Default tolerance of the Time-column cross-check [s] (ms-rounded files are within 0.5 ms).
TIME_TOLERANCE_S = 1e-3

# Capture Start Time: "YYYY-MM-DD hh.mm.ss.mmm <designator>", 12-hour clock, locale designator.
_START_RE = re.compile(
    r"(\d{4})-(\d{1,2})-(\d{1,2})\s+(\d{1,2})\.(\d{1,2})\.(\d{1,2})(?:\.(\d{1,6}))?(.*)", re.DOTALL
)
_PM = frozenset({"pm", "p.m.", "p. m.", "下午", "午後", "오후", "du.", "du"})
_AM = frozenset({"am", "a.m.", "a. m.", "上午", "午前", "오전", "de.", "de"})


@dataclass(frozen=True)
class MotiveMeta:
    """Metadata of a Motive take (line 1 plus what the reader found)."""

    path: str
    format_version: str
    take_name: str
    capture_rate_hz: float  #: Capture Frame Rate [Hz] (NaN if absent)
    export_rate_hz: float  #: Export Frame Rate [Hz]; the data rows are at this rate
    capture_start_time: str  #: raw text, any locale
    capture_start: datetime | None  #: parsed when possible (naive local time)
    capture_start_frame: int | None
    total_frames_in_take: int | None
    total_exported_frames: int | None
    rotation_type: str  #: "Quaternion", "XYZ", ...
    length_units: str  #: as in the file; lengths in the data are converted to metres
    length_scale_to_m: float  #: metres per file length unit [m]
    coordinate_space: str
    n_frames: int  #: data rows read
    frames: NDArray[np.int64]  #: the Frame column
    frame_gaps: tuple[tuple[int, int], ...]  #: (last frame before, first frame after) jumps
    time_column_max_error_s: float  #: max |Time column - Frame / export rate| [s]
    assets: tuple[MotiveAsset, ...]
    extra: dict[str, str]  #: other line-1 keys
    warnings: tuple[str, ...]
    #: frames per second of the Time column: 1 / (least-squares slope of Time on
    #: Frame) [Hz]; NaN with fewer than two finite Time values (the analysis
    #: refuses a take whose Export Frame Rate disagrees with it)
    time_column_rate_hz: float = math.nan

    @property
    def duration_s(self) -> float:
        """Time from the first to the last row [s] (0 for fewer than two rows)."""
        if self.frames.size < 2:
            return 0.0
        return float(self.frames[-1] - self.frames[0]) / self.export_rate_hz

    def to_dict(self) -> dict[str, Any]:
        """JSON-able plain types; ``frames`` is summarised as first/last frame."""
        out = asdict(self)
        del out["frames"]
        out["first_frame"] = int(self.frames[0]) if self.frames.size else None
        out["last_frame"] = int(self.frames[-1]) if self.frames.size else None
        out["duration_s"] = self.duration_s
        out["capture_start"] = self.capture_start.isoformat() if self.capture_start else None
        out["frame_gaps"] = [list(g) for g in self.frame_gaps]
        out["warnings"] = list(self.warnings)
        out["assets"] = [dict(a, fields=list(a["fields"])) for a in out["assets"]]
        for key in ("capture_rate_hz", "time_column_max_error_s", "time_column_rate_hz"):
            if not math.isfinite(out[key]):
                out[key] = None
        return out


#: Largest take read [bytes] (1 GiB; a 10-min take at 360 Hz with 40 markers is ~0.5 GB).
MAX_TAKE_BYTES = 1 << 30


def _read_take_bytes(path: Path) -> bytes:
    """The bytes of a take: a regular file of at most :data:`MAX_TAKE_BYTES`, read with a bound.

    A device (``/dev/zero``), a FIFO or a directory is refused before any read,
    and a file that grows while it is read is cut at the bound and refused.
    """
    st = os.stat(path)  # before open(): opening a FIFO would block
    if not stat.S_ISREG(st.st_mode):
        kind = "a directory" if stat.S_ISDIR(st.st_mode) else "a device, FIFO or socket"
        raise format_error(str(path), None, f"not a regular file ({kind})")
    with open(path, "rb") as fh:
        st = os.fstat(fh.fileno())
        if st.st_size > MAX_TAKE_BYTES:
            raise format_error(
                str(path), None, f"{st.st_size} bytes: larger than {MAX_TAKE_BYTES} bytes"
            )
        buf = fh.read(MAX_TAKE_BYTES + 1)
    if len(buf) > MAX_TAKE_BYTES:
        raise format_error(str(path), None, f"larger than {MAX_TAKE_BYTES} bytes")
    return buf


def read_motive_csv(
    path: str | Path, *, time_tolerance_s: float = TIME_TOLERANCE_S
) -> tuple[pd.DataFrame, MotiveMeta]:
    """Read a Motive CSV export (format 1.21 to 1.25) into SI units.

    :func:`read_motive_take` and :meth:`MotiveTake.to_frame`: the same
    values, checks and messages.

    Parameters
    ----------
    path : str or Path
        The CSV file (opened read-only).
    time_tolerance_s : float, optional
        Largest accepted |Time column - Frame / Export Frame Rate| [s] before a
        warning is recorded (default 1 ms; late 1.23 files round Time to 1 ms).

    Returns
    -------
    data : pandas.DataFrame
        Index ``t`` [s] = Frame / Export Frame Rate (float64). Columns: a
        MultiIndex ``(type, name, field, axis)``, e.g. ``("Marker", "Rod:Tip",
        "Position", "X")``, ``("Rigid Body", "Handle", "Mean Marker Error", "")``.
        float64, NaN where the file has no data. Positions and marker errors in
        metres [m]; Euler rotations in radians [rad] (the file has degrees);
        quaternions as in the file (x, y, z, w; scalar last); Marker Quality 0..1.
    meta : MotiveMeta
        Header values, frames, gaps, assets and warnings (data-quality notes
        that did not stop the read: Frame jumps, Time column off, newer
        version, Total Exported Frames different from the rows read).

    Raises
    ------
    MotiveFormatError
        The file is not a Motive export with header information, is of an
        older version than 1.21, lacks a descriptor row, Export Frame Rate or
        Length Units, has a truncated, non-numeric or non-increasing row. The
        message names the file, line and column.
    OSError
        The file cannot be read.

    Notes
    -----
    * Descriptor rows are found by their column-B label (Type, Name, ID,
      Parent, empty = component) between line 1 and the ``Frame`` row; in
      format 1.21 they are unlabelled and taken in order.
    * Data columns are the columns with a non-empty Type; Frame, Time and any
      other column (TimeCode) are not data.
    * An asset whose rotation and position values are all exactly 0 in a
      frame is "not tracked" there (``docs/formats/motive.md`` section 4): all its
      columns are NaN in that frame, and a warning counts such frames.
    * A row shorter than the header is a truncated export and an error, even
      as the last line (safer than silently dropping data).
    * Only empty cells are missing; ``nan``/``inf`` text is an error.
    * No Python warning is issued; ``meta.warnings`` holds the notes, and
      callers decide (the analysis layer raises ``DataQualityWarning``).
    """
    take, meta = read_motive_take(path, time_tolerance_s=time_tolerance_s)
    return take.to_frame(), meta


def read_motive_take(
    path: str | Path, *, time_tolerance_s: float = TIME_TOLERANCE_S
) -> tuple[MotiveTake, MotiveMeta]:
    """Read a Motive CSV export as :func:`read_motive_csv` does, into arrays (no pandas).

    Returns
    -------
    take : MotiveTake
        Times [s], values and column keys of :func:`read_motive_csv`'s DataFrame.
    meta : MotiveMeta

    Raises
    ------
    MotiveFormatError, OSError
        As :func:`read_motive_csv`.
    """
    path_s = str(path)
    buf = _normalised_bytes(_read_take_bytes(Path(path)))
    header, offset = parse_header(buf, path_s)
    warnings = list(header.warnings)
    md = dict(header.metadata)
    version = _check_version(md.pop("Format Version", ""), path_s, warnings)
    rate = _positive_rate(md, path_s)
    units, scale = _length_units(md, path_s)
    rotation_type = md.pop("Rotation Type", "").strip()
    layout = build_layout(header, rotation_type, scale, path_s)
    used = [0, 1] + [c.index for c in layout.columns]
    values, lines = parse_block(
        buf,
        offset,
        header.axis_line + 1,
        header.n_cols,
        used,
        header.encoding,
        path_s,
        lambda j: describe(header, j),
    )
    frames = _check_frames(values[:, 0], lines, path_s)
    t = _frame_times(frames, rate, path_s)
    time_err = _time_error(values[:, 1], t)
    if time_err > time_tolerance_s:
        warnings.append(
            f"Time column differs from Frame / Export Frame Rate by up to {time_err:.6f} s "
            f"(> {time_tolerance_s} s); time is taken from Frame"
        )
    gaps = _frame_gaps(frames)
    if gaps:
        warnings.append(
            f"{len(gaps)} jump(s) in the Frame column (non-contiguous export), first "
            f"{gaps[0][0]} -> {gaps[0][1]}"
        )
    data_values = values[:, 2:]
    if np.any(layout.scales != 1.0):
        data_values *= layout.scales  # in place: `values` is ours
    blank_zero_poses(data_values, layout, warnings)
    meta = _build_meta(path_s, md, version, rate, units, scale, rotation_type, frames)
    meta_totals = meta["total_exported_frames"]
    if meta_totals is not None and meta_totals != frames.size:
        warnings.append(
            f"Total Exported Frames is {meta_totals} but the file has {frames.size} rows"
        )
    take = MotiveTake(t=t, values=data_values, keys=tuple(layout.keys))
    warnings.extend(meta.pop("_warnings"))
    return take, MotiveMeta(
        **meta,
        frames=frames,
        frame_gaps=gaps,
        time_column_max_error_s=time_err,
        assets=layout.assets,
        warnings=tuple(warnings),
        time_column_rate_hz=_time_column_rate(values[:, 1], frames),
    )


def _normalised_bytes(buf: bytes) -> bytes:
    """The file's bytes without a UTF-8 BOM, with lone CR line ends turned into LF."""
    if buf.startswith(b"\xef\xbb\xbf"):
        buf = buf[3:]
    head = buf[:65536]
    if head.count(b"\r") != head.count(b"\r\n"):  # lone CR line ends (old Mac style)
        buf = buf.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
    return buf


def _length_units(md: dict[str, str], path_s: str) -> tuple[str, float]:
    """Pop ``Length Units`` from the metadata: the file's text and its scale to metres [m/unit]."""
    units = md.pop("Length Units", None)
    if units is None:
        raise format_error(path_s, 1, "no 'Length Units' key in the metadata line")
    scale = LENGTH_SCALE_TO_M.get(units.strip().lower())
    if scale is None:
        raise format_error(
            path_s,
            1,
            f"Length Units {shorten(units)} not understood (expected Meters, Centimeters or "
            "Millimeters)",
        )
    return units, scale


def _frame_times(frames: NDArray[np.int64], rate: float, path_s: str) -> NDArray[np.float64]:
    """Sample times [s] = Frame / Export Frame Rate ``rate`` [Hz], checked finite and increasing."""
    with np.errstate(over="ignore", under="ignore"):
        t = frames / rate
    if not (np.isfinite(t).all() and np.all(np.diff(t) > 0)):
        raise format_error(
            path_s, 1, f"Export Frame Rate {rate!r} Hz gives non-finite or repeated times"
        )
    return t


def list_markers(data: MotiveTake | pd.DataFrame, type: str | None = None) -> list[str]:
    """Names of the assets of a marker type in ``data``, in column order, each once.

    Parameters
    ----------
    data : MotiveTake or pandas.DataFrame
        As returned by :func:`read_motive_take` or :func:`read_motive_csv`.
    type : str, optional
        One asset type (e.g. ``"Marker"``, compared case-insensitively); ``None``
        means every marker type (Marker, Rigid Body Marker, Bone Marker, Joint Marker).
    """
    wanted = MARKER_TYPES_LOWER if type is None else {type.lower()}
    return list(dict.fromkeys(k[1] for k in column_keys(data) if k[0].lower() in wanted))


def marker_positions(
    data: MotiveTake | pd.DataFrame, name: str, type: str = "Marker"
) -> NDArray[np.float64]:
    """Position of one marker, shape (N, 3), columns X, Y, Z [m]; NaN where occluded.

    ``data`` as in :func:`list_markers`.

    Raises
    ------
    TrackError
        No such marker (the message lists the available ones of that type).
    """
    pos = column_values(data, [(type, name, "Position", axis) for axis in ("X", "Y", "Z")])
    if pos is None:
        available = list_markers(data, type)
        listing = ", ".join(repr(n) for n in available[:30]) or "none"
        more = f" (and {len(available) - 30} more)" if len(available) > 30 else ""
        raise TrackError(f"no {type} named {name!r} in the take; available: {listing}{more}")
    return pos


# ----------------------------------------------------------------- helpers


def _check_version(text: str, path: str, warnings: list[str]) -> str:
    version = text.strip()
    try:
        number = Decimal(version)
    except InvalidOperation:
        raise format_error(path, 1, f"Format Version {shorten(version)} is not a number") from None
    if not number.is_finite() or number < OLDEST_VERSION:
        raise format_error(
            path, 1, f"Format Version {version} is older than 1.21 (not supported; re-export)"
        )
    if number > NEWEST_VERSION:
        warnings.append(f"Format Version {version} is newer than 1.25; read as 1.25")
    return version


def _positive_rate(md: dict[str, str], path: str) -> float:
    text = md.pop("Export Frame Rate", None)
    if text is None:
        raise format_error(path, 1, "no 'Export Frame Rate' key in the metadata line")
    try:
        rate = float(text)
    except ValueError:
        rate = math.nan
    if not (math.isfinite(rate) and rate > 0):
        raise format_error(path, 1, f"Export Frame Rate {shorten(text)} is not a positive number")
    return rate


def _check_frames(
    col: NDArray[np.float64], lines: NDArray[np.int64], path: str
) -> NDArray[np.int64]:
    """Frame column -> int64; must be integral and strictly increasing."""
    bad = np.flatnonzero((col != np.round(col)) | (np.abs(col) > 2.0**53))
    if bad.size:
        i = bad[0]
        raise format_error(
            path, int(lines[i]), f"column A (Frame): {col[i]!r} is not a frame number"
        )
    frames = col.astype(np.int64)
    step = np.diff(frames)
    bad = np.flatnonzero(step <= 0)
    if bad.size:
        i = bad[0]
        raise format_error(
            path,
            int(lines[i + 1]),
            f"column A (Frame): frame {frames[i + 1]} after {frames[i]} (frames must increase)",
        )
    return frames


def _frame_gaps(frames: NDArray[np.int64]) -> tuple[tuple[int, int], ...]:
    jumps = np.flatnonzero(np.diff(frames) > 1)
    return tuple((int(frames[i]), int(frames[i + 1])) for i in jumps)


def _time_error(time_col: NDArray[np.float64], t: NDArray[np.float64]) -> float:
    err = np.abs(time_col - t)
    err = err[np.isfinite(err)]
    return float(err.max()) if err.size else math.nan


def _time_column_rate(time_col: NDArray[np.float64], frames: NDArray[np.int64]) -> float:
    """Frames per second of the Time column [Hz]: 1 / the least-squares slope of Time on Frame.

    A fit, not the first and last rows, so that a Time column rounded to 1 ms
    (late 1.23 files) still gives the rate of a short take closely. NaN with
    fewer than two finite values or a Time column that does not increase.
    """
    ok = np.isfinite(time_col)
    if ok.sum() < 2:
        return math.nan
    f = frames[ok].astype(np.float64)
    f -= f.mean()
    with np.errstate(all="ignore"):  # absurd Time values (1e300) give NaN, not a warning
        den = float(f @ f)
        slope = float(f @ (time_col[ok] - time_col[ok].mean())) / den if den > 0 else math.nan
        rate = 1.0 / slope if slope > 0 else math.nan
    return rate if math.isfinite(rate) else math.nan


def _optional_int(md: dict[str, str], key: str, warnings: list[str]) -> int | None:
    text = md.pop(key, None)
    if text is None or not text.strip():
        return None
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or value != round(value) or abs(value) > 2.0**53:
        warnings.append(f"{key} {shorten(text)} is not an integer; ignored")
        return None
    return int(value)


def _build_meta(
    path: str,
    md: dict[str, str],
    version: str,
    rate: float,
    units: str,
    scale: float,
    rotation_type: str,
    frames: NDArray[np.int64],
) -> dict[str, Any]:
    warnings: list[str] = []
    capture_text = md.pop("Capture Frame Rate", "")
    try:
        capture_rate = float(capture_text)
    except ValueError:
        capture_rate = math.nan
    if not (math.isfinite(capture_rate) and capture_rate > 0):
        warnings.append(f"Capture Frame Rate {shorten(capture_text)} is not a positive number")
        capture_rate = math.nan
    start_text = md.pop("Capture Start Time", "")
    start, note = parse_capture_start(start_text)
    if note:
        warnings.append(note)
    out: dict[str, Any] = {
        "path": path,
        "format_version": version,
        "take_name": md.pop("Take Name", ""),
        "capture_rate_hz": capture_rate,
        "export_rate_hz": rate,
        "capture_start_time": start_text,
        "capture_start": start,
        "capture_start_frame": _optional_int(md, "Capture Start Frame", warnings),
        "total_frames_in_take": _optional_int(md, "Total Frames in Take", warnings),
        "total_exported_frames": _optional_int(md, "Total Exported Frames", warnings),
        "rotation_type": rotation_type,
        "length_units": units,
        "length_scale_to_m": scale,
        "coordinate_space": md.pop("Coordinate Space", ""),
        "n_frames": int(frames.size),
    }
    out["extra"] = dict(md)
    out["_warnings"] = warnings
    return out


def parse_capture_start(text: str) -> tuple[datetime | None, str]:
    """Parse ``Capture Start Time`` (12-hour clock, locale designator); return (value, note).

    Designators: PM/AM, P.M./A.M., 下午/上午, 午後/午前, 오후/오전, DU./DE.
    (Hungarian). Empty designator: the hour is taken as written (a 24-hour
    reading) with a note, since the AM/PM half is unknown for hours 1 to 12.
    An unknown designator or malformed text gives ``None`` and a note.
    """
    if not text.strip():
        return None, ""
    m = _START_RE.fullmatch(text.strip())  # no nested quantifiers: linear time
    if m is None:
        return None, f"Capture Start Time {shorten(text)} not understood; kept as text"
    year, month, day, hour, minute, second = (int(g) for g in m.groups()[:6])
    micro = int((m.group(7) or "0").ljust(6, "0"))
    designator = m.group(8).strip().lower()
    note = ""
    if designator in _PM or designator in _AM:
        if not 1 <= hour <= 12:
            return None, f"Capture Start Time {shorten(text)}: hour {hour} on a 12-hour clock"
        hour = hour % 12 + (12 if designator in _PM else 0)
    elif designator == "":
        if hour <= 12:
            note = (
                f"Capture Start Time {shorten(text)} has no AM/PM designator; hour taken as written"
            )
    else:
        return None, f"Capture Start Time {shorten(text)}: unknown AM/PM designator"
    try:
        return datetime(year, month, day, hour, minute, second, micro), note
    except ValueError:
        return None, f"Capture Start Time {shorten(text)} is not a valid date/time"
