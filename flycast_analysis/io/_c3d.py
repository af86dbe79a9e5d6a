"""Read C3D takes: the take :func:`read_motive_take` returns, from a C3D file.

:func:`read_c3d_take` returns the same :class:`MotiveTake` as the Motive CSV
reader (columns ``("Marker", name, "Position", "X"|"Y"|"Z")`` in metres, NaN
for gaps), so the track and analysis code read a C3D take unchanged, plus a
:class:`C3DMeta`. The format notes the code relies on are in
``docs/formats/c3d.md``.

The header and the parameter section (three processor formats, DEC floats,
the frame count spread over the header, ``POINT:FRAMES``, ``POINT:LONG_FRAMES``
and ``TRIAL``) are parsed by the ``c3d`` package (pure Python, imported inside
:func:`read_c3d_take` only, so ``flycast --help`` and the CSV path never load
it); the point block is sliced here with numpy in one pass (the package's
frame-by-frame reader costs ~17 µs a frame: 1.3 s for a 10-minute 120 Hz take
of 20 markers, against 0.13 s for this whole read; ``benchmarks/bench_c3d.py``).

Quirks handled (Notes of :func:`read_c3d_take` give the rules)
---------------------------------------------------------------
* Intel, DEC and SGI/MIPS files; integer (``POINT:SCALE`` > 0) and float
  (``POINT:SCALE`` < 0) storage.
* ``POINT:DATA_START`` 0 or different from the header: the header's is used.
* A file shorter than the frames it announces: the whole frames read, warned.
* ``POINT:UNITS`` missing: inferred when the values leave no doubt, warned.
* Residual word < 0 (or a non-finite coordinate): a gap (NaN).
* Labels ``Rod:Tip``, ``Rod_Tip`` or ``Tip`` (Motive's "Marker Name Syntax"),
  unlabeled ``_0001`` / ``*12``, duplicate or empty labels, more than 255
  points (``POINT:LABELS2`` ...), model outputs (``POINT:ANGLES`` ...) skipped.
* ``POINT:Y_SCREEN`` gives the up axis when it is ``+Y`` or ``+Z``.
"""

from __future__ import annotations

import io
import math
import os
import re
import stat
import struct
import warnings
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import C3DFormatError, ConfigError
from ._motive import MAX_TAKE_BYTES
from ._motive_take import MotiveTake

__all__ = [
    "LABEL_SYNTAXES",
    "LENGTH_SCALE_TO_M",
    "C3DMeta",
    "read_c3d_take",
]

#: ``POINT:UNITS`` (lower case, stripped) -> metres per unit. The format's
#: default and Motive's, Vicon's and Qualisys' unit is mm; the others are
#: what a writer may set on purpose.
LENGTH_SCALE_TO_M = {
    "mm": 1e-3,
    "millimeter": 1e-3,
    "millimeters": 1e-3,
    "millimetre": 1e-3,
    "millimetres": 1e-3,
    "cm": 1e-2,
    "centimeter": 1e-2,
    "centimeters": 1e-2,
    "centimetre": 1e-2,
    "centimetres": 1e-2,
    "dm": 0.1,
    "m": 1.0,
    "meter": 1.0,
    "meters": 1.0,
    "metre": 1.0,
    "metres": 1.0,
}
#: Units a file without ``POINT:UNITS`` may be in: mm (the format's default)
#: or m (writers that store metres and leave the unit out, as the SIMI sample
#: does). Heuristic: cm is left out (non-standard in C3D, and no vendor we know
#: writes it without saying so); a cm file without units reads as ambiguous or mm.
MISSING_UNIT_CANDIDATES = ("mm", "m")
#: Extent of a capture [m] (largest max - min of one axis over every valid
#: sample) a missing unit is inferred from: exactly one candidate must put the
#: extent in this range (heuristic: a cast spans ~1-5 m, a lab volume < 50 m).
INFER_EXTENT_M = (0.1, 50.0)
#: Extent [m] beyond which a stated unit is refused as implausible (a capture
#: whose markers all stay within 1 cm, or spread over more than 1 km, is a
#: wrong unit or a corrupt file; heuristic bounds).
PLAUSIBLE_EXTENT_M = (0.01, 1000.0)

#: How a point label becomes the take's marker name, by the file's label
#: syntax (one per file; Motive's C3D export option "Marker Name Syntax"
#: writes an asset's marker as ``Asset:Marker`` or ``Asset_Marker``). The
#: names are those the Motive CSV gives the same markers, so the automatic
#: marker choice (``Rod:`` asset, ``*tip*``, ``*J0*``/``*J1*``) works alike.
LABEL_SYNTAXES = {
    ":": "some label has ':' (Rod:Tip): every label is kept as written",
    "_": "no ':' and every labeled marker is Asset_Marker (Rod_Tip): split at "
    "the first '_' (Rod:Tip); heuristic: an asset name with '_' is split there too",
    "": "otherwise (Tip): kept as written; with no asset, every labeled marker "
    "counts as a rod marker",
}
#: Labels of unlabeled markers: Motive's "Rename Unlabeled As _000X" (``_0001``)
#: and Vicon's ``*12``; named ``Unlabeled <label>`` (like the CSV's ``Unlabeled
#: 1000``), which the automatic marker choice skips.
UNLABELED_LABEL = re.compile(r"[_*]\d+")
#: ``POINT`` parameters listing points that are model outputs, not markers
#: (Vicon's angles, forces, moments, powers, scalars): skipped.
NON_MARKER_PARAMS = ("ANGLES", "FORCES", "MOMENTS", "POWERS", "SCALARS", "REACTIONS")
#: ``POINT:Y_SCREEN`` values that give the take's up axis.
SCREEN_UP = {"+Y": "Y", "+Z": "Z"}
_SCREEN_VALUES = frozenset(f"{s}{a}" for s in "+-" for a in "XYZ")
_UP_AXES = ("Y", "Z")
_PROCESSORS = {84: "Intel", 85: "DEC", 86: "MIPS"}
#: Notes of the c3d package about parts this reader does not use.
_IGNORED_NOTES = (
    "No analog data found",
    "missing parameter POINT:DESCRIPTIONS",
    "missing parameter ANALOG:",
    "inconsistent data block!",  # restated in our own words (_layout)
    "no pointer available in POINT:DATA_START",
    "missing parameter POINT:LABELS",  # restated (_names)
)
#: What a broken file makes the c3d package raise (it checks with ``assert``).
_LIBRARY_ERRORS: tuple[type[BaseException], ...] = (
    AssertionError,
    AttributeError,
    EOFError,
    IndexError,
    KeyError,
    OverflowError,
    TypeError,
    UnicodeError,
    ValueError,
    ZeroDivisionError,
    struct.error,
)


@dataclass(frozen=True)
class C3DMeta:
    """Metadata of a C3D take: what :class:`MotiveMeta` gives the analysis, and the C3D's own.

    Attributes
    ----------
    path : str
        The file.
    processor : str
        ``"Intel"``, ``"DEC"`` or ``"MIPS"`` (number format of the file).
    storage : str
        ``"integer"`` (``POINT:SCALE`` > 0) or ``"float"``.
    point_scale : float
        ``POINT:SCALE`` as in the file [file unit per integer step; its
        magnitude also scales the residual].
    export_rate_hz : float
        ``POINT:RATE`` [Hz]; sample k is at t = k / rate (k from 0).
    rotation_type : str
        ``""``: a C3D take holds points only (no rigid-body rotations).
    length_units : str
        ``POINT:UNITS`` as in the file (``""`` when missing).
    length_scale_to_m : float
        Metres per file unit [m].
    units_inferred : bool
        True when ``POINT:UNITS`` is missing and the unit was inferred from the values.
    first_frame : int
        Number of the first frame (C3D counts from 1; Motive's "zero based" option 0).
    n_frames : int
        Frames read.
    frames_announced : int
        Frames the header and parameters announce (more than read: a truncated file).
    frames : ndarray of int64
        Frame numbers of the rows.
    labels : tuple of str
        Point labels as in the file (stripped), one per marker column.
    names : tuple of str
        The take's marker names, in the same order.
    label_syntax : str
        Key of :data:`LABEL_SYNTAXES` the names were made by.
    screen_axes : tuple of str
        (``POINT:X_SCREEN``, ``POINT:Y_SCREEN``) as in the file, ``""`` if absent.
    up_axis : str or None
        The take's up axis, ``"Y"`` or ``"Z"``: the file's when ``POINT:Y_SCREEN``
        states one, else the caller's ``up_axis`` (None if neither).
    up_axis_source : str
        ``"file"``, ``"argument"`` or ``""`` (none).
    manufacturer : str
        ``MANUFACTURER:COMPANY`` and ``SOFTWARE`` (``""`` if absent).
    n_gaps : int
        Marker samples marked invalid (residual < 0), NaN in the take.
    skipped_points : tuple of str
        Labels of points that are not markers (model outputs), left out.
    warnings : tuple of str
        Data-quality notes that did not stop the read.
    """

    path: str
    processor: str
    storage: str
    point_scale: float
    export_rate_hz: float
    rotation_type: str
    length_units: str
    length_scale_to_m: float
    units_inferred: bool
    first_frame: int
    n_frames: int
    frames_announced: int
    frames: NDArray[np.int64]
    labels: tuple[str, ...]
    names: tuple[str, ...]
    label_syntax: str
    screen_axes: tuple[str, str]
    up_axis: str | None
    up_axis_source: str
    manufacturer: str
    n_gaps: int
    skipped_points: tuple[str, ...]
    warnings: tuple[str, ...]

    @property
    def duration_s(self) -> float:
        """Time from the first to the last row [s] (0 for fewer than two rows)."""
        return max(self.n_frames - 1, 0) / self.export_rate_hz

    def to_dict(self) -> dict[str, Any]:
        """JSON-able plain types; ``frames`` is summarised as first/last frame."""
        out = asdict(self)
        del out["frames"]
        out["last_frame"] = int(self.frames[-1]) if self.frames.size else None
        out["duration_s"] = self.duration_s
        for key in ("labels", "names", "screen_axes", "skipped_points", "warnings"):
            out[key] = list(out[key])
        return out


def read_c3d_take(path: str | Path, *, up_axis: str | None = None) -> tuple[MotiveTake, C3DMeta]:
    """Read a C3D file's 3-D points into the take of :func:`read_motive_take`, in metres.

    Parameters
    ----------
    path : str or Path
        The C3D file (opened read-only; a regular file of at most
        :data:`~flycast_analysis.io._motive.MAX_TAKE_BYTES`, the Motive reader's cap).
    up_axis : {"Y", "Z"}, optional
        The caller's up axis (the config's ``tracks.up_axis``): the take's when
        the file states none (``meta.up_axis``).

    Returns
    -------
    take : MotiveTake
        Times t = k / ``POINT:RATE`` [s] (k = 0, 1, ...); columns ``("Marker",
        name, "Position", "X"|"Y"|"Z")`` [m] in the file's axes, float64, NaN
        where the point is invalid.
    meta : C3DMeta

    Raises
    ------
    C3DFormatError
        Not a regular file or too large; not a C3D file or a broken one (the
        c3d package's reason is quoted); no 3-D points or no frames; a rate
        or ``POINT:SCALE`` that is not a positive finite number; every point
        invalid; a unit that is not a length, or implausible for the values,
        or missing and not inferable. The message starts with the file.
    ConfigError
        ``up_axis`` is not ``"Y"``, ``"Z"`` or None.
    OSError
        The file cannot be read.

    Notes
    -----
    * Coordinates: integer storage x = word * ``POINT:SCALE``; float storage
      x = the stored float (the scale's magnitude is then the residual's
      resolution only). Then x [m] = x * metres per ``POINT:UNITS``.
    * The fourth word of a point is the residual: < 0 marks the point invalid
      (a gap, NaN); 0 is a valid, modelled point; its low byte times
      |``POINT:SCALE``| is the residual, its high byte the camera mask (unused).
    * A missing ``POINT:UNITS`` is inferred (and warned) only when exactly one of
      :data:`MISSING_UNIT_CANDIDATES` puts the extent of the valid values in
      :data:`INFER_EXTENT_M`; a stated unit outside :data:`LENGTH_SCALE_TO_M`, or
      one that puts the extent outside :data:`PLAUSIBLE_EXTENT_M`, is refused.
    * Names: :data:`LABEL_SYNTAXES`; a label repeated is named ``label#2``,
      ``label#3``...; an empty or missing label ``Unlabeled <k>`` (k = point
      number from 1); :data:`UNLABELED_LABEL` labels ``Unlabeled <label>``.
    * Up axis: ``POINT:Y_SCREEN`` (the axis a viewer shows bottom to top) of
      ``+Y`` or ``+Z`` is the take's up axis, over the caller's (warned if they
      differ); another value (``-Z``, ``+X``) cannot be the analysis' up axis
      and is warned about and not used.
    * Frame numbers: the c3d package's first frame (``TRIAL:ACTUAL_START_FIELD``
      or the header) onwards; the count: the package's (header, ``POINT:FRAMES``,
      ``POINT:LONG_FRAMES``, ``TRIAL``), cut to the whole frames in the file.
    * No Python warning is issued; ``meta.warnings`` holds the notes (the
      analysis raises them as ``DataQualityWarning``).
    """
    path_s = str(path)
    if up_axis is not None and up_axis not in _UP_AXES:
        raise ConfigError(f"up_axis must be 'Y', 'Z' or None, got {up_axis!r}")
    buf = _read_c3d_bytes(Path(path), path_s)
    processor = _check_header(buf, path_s)
    lay, notes = _layout(buf, processor, path_s)
    warnings_: list[str] = list(notes)
    raw, n_frames = _point_block(buf, lay, path_s, warnings_)
    labels, names, syntax, keep, skipped = _names(lay, path_s, warnings_)
    points: slice | list[int] = slice(None) if len(keep) == lay.n_points else keep
    with np.errstate(invalid="ignore", over="ignore"):  # NaN payloads of broken float words
        xyz = raw[:, points, :3].astype(np.float64)
        if lay.scale > 0:
            xyz *= lay.scale
        invalid = ~(raw[:, points, 3].astype(np.float64) >= 0) | ~np.isfinite(xyz).all(axis=2)
    if invalid.all():
        raise _error(
            path_s,
            f"every point of every frame is marked invalid (residual < 0; {len(keep)} "
            f"points x {n_frames} frames): no marker data",
        )
    xyz[invalid] = np.nan
    flat = xyz.reshape(-1, 3)
    extent = float(np.max(np.nanmax(flat, axis=0) - np.nanmin(flat, axis=0)))
    units, unit_scale, inferred = _length_units(lay.units, extent, path_s, warnings_)
    xyz *= unit_scale
    file_up, screen = _screen_up_axis(lay.screen, warnings_)
    if file_up is not None and up_axis is not None and file_up != up_axis:
        warnings_.append(
            f"up axis {file_up} from the file's POINT:Y_SCREEN {screen[1]!r}, not the given "
            f"{up_axis}"
        )
    used_up = file_up or up_axis
    source = "file" if file_up else ("argument" if up_axis else "")
    keys = tuple(("Marker", n, "Position", a) for n in names for a in ("X", "Y", "Z"))
    take = MotiveTake(
        t=np.arange(n_frames, dtype=np.float64) / lay.rate_hz,
        values=np.ascontiguousarray(xyz.reshape(n_frames, 3 * len(names))),
        keys=keys,
    )
    meta = C3DMeta(
        path=path_s,
        processor=lay.processor,
        storage="integer" if lay.scale > 0 else "float",
        point_scale=lay.scale,
        export_rate_hz=lay.rate_hz,
        rotation_type="",
        length_units=units,
        length_scale_to_m=unit_scale,
        units_inferred=inferred,
        first_frame=lay.first_frame,
        n_frames=n_frames,
        frames_announced=lay.n_announced,
        frames=lay.first_frame + np.arange(n_frames, dtype=np.int64),
        labels=tuple(labels),
        names=tuple(names),
        label_syntax=syntax,
        screen_axes=screen,
        up_axis=used_up,
        up_axis_source=source,
        manufacturer=lay.manufacturer,
        n_gaps=int(invalid.sum()),
        skipped_points=tuple(skipped),
        warnings=tuple(warnings_),
    )
    return take, meta


# ----------------------------------------------------------------- helpers


def _error(path: str, message: str) -> C3DFormatError:
    return C3DFormatError(f"{path}: {message}")


def _read_c3d_bytes(path: Path, path_s: str) -> bytes:
    """The file's bytes: a regular file of at most ``MAX_TAKE_BYTES``, read with a bound.

    The same checks as the Motive reader: a device, FIFO or directory is
    refused before any read (opening a FIFO would block), and a file that
    grows while it is read is cut at the bound and refused.
    """
    st = os.stat(path)
    if not stat.S_ISREG(st.st_mode):
        kind = "a directory" if stat.S_ISDIR(st.st_mode) else "a device, FIFO or socket"
        raise _error(path_s, f"not a regular file ({kind})")
    with open(path, "rb") as fh:
        size = os.fstat(fh.fileno()).st_size
        if size > MAX_TAKE_BYTES:
            raise _error(path_s, f"{size} bytes: larger than {MAX_TAKE_BYTES} bytes")
        buf = fh.read(MAX_TAKE_BYTES + 1)
    if len(buf) > MAX_TAKE_BYTES:
        raise _error(path_s, f"larger than {MAX_TAKE_BYTES} bytes")
    return buf


def _check_header(buf: bytes, path_s: str) -> str:
    """The processor type ("Intel", "DEC", "MIPS"); refuse what is plainly not a C3D file.

    The package checks the key byte with ``assert`` (gone under ``python -O``)
    and would take an unknown processor byte for a format.
    """
    if len(buf) < 512:
        raise _error(path_s, f"{len(buf)} bytes: too short for a C3D file (512-byte header)")
    if buf[1] != 0x50:
        raise _error(path_s, f"not a C3D file (byte 2 is 0x{buf[1]:02X}, not 0x50)")
    block = buf[0]
    at = (block - 1) * 512
    if block < 2 or at + 4 > len(buf):
        raise _error(
            path_s, f"the header points the parameter section at block {block}, outside the file"
        )
    proc = buf[at + 3]
    if proc not in _PROCESSORS:
        raise _error(path_s, f"processor type {proc} is not 84 (Intel), 85 (DEC) or 86 (SGI/MIPS)")
    return _PROCESSORS[proc]


@dataclass(frozen=True)
class _Layout:
    """What the parameter section says about the point block."""

    processor: str
    n_points: int
    rate_hz: float
    scale: float
    analog_words: int
    data_block: int
    first_frame: int
    n_announced: int
    units: str | None
    labels: tuple[str, ...]
    screen: tuple[str, str]
    non_markers: frozenset[str]
    manufacturer: str


def _layout(buf: bytes, processor: str, path_s: str) -> tuple[_Layout, list[str]]:
    """Parse the header and parameters with the c3d package; its notes, in our words."""
    import c3d  # here: only a C3D read pays its import

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            reader = c3d.Reader(io.BytesIO(buf))
            lay = _read_layout(reader, processor, path_s)
        except C3DFormatError:
            raise
        except _LIBRARY_ERRORS as exc:
            text = " ".join(str(exc).split())[:160] or type(exc).__name__
            raise _error(
                path_s, f"not a readable C3D file: broken header or parameters ({text})"
            ) from None
    notes = []
    for w in caught:
        text = " ".join(str(w.message).split())
        if not text.startswith(_IGNORED_NOTES):
            notes.append(f"c3d package: {text}")
    data_start = _param_uint16(reader, "POINT:DATA_START", big_endian=processor == "MIPS")
    if data_start is not None and data_start != lay.data_block:
        notes.append(
            f"POINT:DATA_START is {data_start} but the header starts the data at block "
            f"{lay.data_block}; the header's is used"
        )
    return lay, notes


def _read_layout(reader: Any, processor: str, path_s: str) -> _Layout:
    """The :class:`_Layout` from a ``c3d.Reader`` (raises what the package raises)."""
    n_points = int(reader.point_used)
    if n_points <= 0:
        raise _error(path_s, "no 3-D points (POINT:USED is 0)")
    rate = float(reader.point_rate)
    if not (math.isfinite(rate) and rate > 0):
        raise _error(path_s, f"POINT:RATE {rate!r} Hz is not a positive number")
    scale = float(reader.point_scale)
    if not (math.isfinite(scale) and scale != 0):
        raise _error(path_s, f"POINT:SCALE {scale!r} is not a non-zero number")
    analog_words = int(reader.analog_used) * int(reader.analog_per_frame)
    if analog_words < 0:
        raise _error(path_s, f"ANALOG:USED and ANALOG:RATE give {analog_words} words a frame")
    units_param = reader.get("POINT:UNITS")
    units = None if units_param is None else _decode(units_param.bytes).strip()
    labels: list[str] = []
    for key in ("POINT:LABELS", *(f"POINT:LABELS{k}" for k in range(2, 256))):
        param = reader.get(key)
        if param is None:
            break
        labels += _strings(param)
    non_markers = frozenset(
        s for key in NON_MARKER_PARAMS if (p := reader.get(f"POINT:{key}")) for s in _strings(p)
    )
    screen = tuple(
        "" if (p := reader.get(f"POINT:{k}")) is None else _decode(p.bytes).strip().upper()
        for k in ("X_SCREEN", "Y_SCREEN")
    )
    maker = " ".join(
        s
        for k in ("COMPANY", "SOFTWARE", "VERSION_LABEL")
        if (p := reader.get(f"MANUFACTURER:{k}")) is not None and p.bytes_per_element == -1
        for s in [_decode(p.bytes).strip()]
        if s
    )
    return _Layout(
        processor=processor,
        n_points=n_points,
        rate_hz=rate,
        scale=scale,
        analog_words=analog_words,
        data_block=int(reader.header.data_block),
        first_frame=int(reader.first_frame),
        n_announced=int(reader.frame_count),
        units=units,
        labels=tuple(labels),
        screen=(screen[0], screen[1]),
        non_markers=non_markers,
        manufacturer=maker,
    )


def _decode(raw: bytes) -> str:
    """C3D text: ASCII by the format, UTF-8 or Latin-1 in the wild; NULs dropped."""
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")
    return text.replace("\x00", "")


def _strings(param: Any) -> list[str]:
    """A string-array parameter's strings, stripped, from its bytes (bounded by their length).

    ``Param.string_array`` builds an object array of the declared dimensions
    first; corrupt dimensions (up to 255**k) would make that loop run for ever.
    """
    dims = list(param.dimensions)
    raw = bytes(param.bytes)
    if not dims:
        return [_decode(raw).strip()] if raw else []
    width = dims[0]
    if len(dims) == 1 or width <= 0:
        return [_decode(raw[: width or None]).strip()]
    count = min(math.prod(dims[1:]), len(raw) // width)
    return [_decode(raw[i * width : (i + 1) * width]).strip() for i in range(count)]


def _param_uint16(reader: Any, key: str, *, big_endian: bool) -> int | None:
    param = reader.get(key)
    if param is None or len(param.bytes) < 2:
        return None
    return int.from_bytes(param.bytes[:2], "big" if big_endian else "little")


def _point_block(
    buf: bytes, lay: _Layout, path_s: str, warnings_: list[str]
) -> tuple[NDArray[Any], int]:
    """The point words of every whole frame, shape (frames, points, 4), in the file's number type.

    A frame is 4 words per point, then the analog words; integer files use
    int16 words, float files float32 (DEC floats converted by the c3d package).
    """
    is_float = lay.scale < 0
    word = 4 if is_float else 2
    per_frame = 4 * lay.n_points + lay.analog_words
    start = (lay.data_block - 1) * 512
    if lay.data_block < 2 or start >= len(buf):
        raise _error(
            path_s, f"the header starts the data at block {lay.data_block}, outside the file"
        )
    available = (len(buf) - start) // (word * per_frame)
    n_frames = min(lay.n_announced, available)
    if n_frames <= 0:
        raise _error(
            path_s,
            f"no frames (the file announces {lay.n_announced}, and has room for {available})",
        )
    if n_frames < lay.n_announced:
        warnings_.append(
            f"the file ends after {n_frames} of the {lay.n_announced} frames it announces "
            "(truncated); the whole frames are read"
        )
    block = buf[start : start + n_frames * per_frame * word]
    big = lay.processor == "MIPS"
    if is_float and lay.processor == "DEC":
        words = _dec_floats(block)
    else:
        dtype = np.dtype("f4" if is_float else "i2").newbyteorder(">" if big else "<")
        words = np.frombuffer(block, dtype=dtype)
    frames = words.reshape(n_frames, per_frame)[:, : 4 * lay.n_points]
    return frames.reshape(n_frames, lay.n_points, 4), n_frames


def _dec_floats(block: bytes) -> NDArray[np.float32]:
    """DEC (VAX F) floats as IEEE float32.

    A DEC float is two little-endian 16-bit words, sign, exponent and high
    fraction in the first: swapping the words gives the IEEE bit layout of
    4 x the value (DEC's exponent bias is 128, not 127, and its fraction is
    0.1f, not 1.f). A DEC exponent of 0 (zero) reads as an IEEE denormal
    (~0); one of 255 as inf or NaN, which marks the point invalid.
    """
    halves = np.frombuffer(block, dtype="<u2").reshape(-1, 2)[:, ::-1]
    ieee = np.ascontiguousarray(halves).view("<f4").ravel()
    with np.errstate(invalid="ignore"):  # signalling NaN payloads of broken words
        return np.asarray(ieee / np.float32(4.0), dtype=np.float32)


def _names(
    lay: _Layout, path_s: str, warnings_: list[str]
) -> tuple[list[str], list[str], str, list[int], list[str]]:
    """Labels, marker names, label syntax, the point indices kept, and the labels skipped."""
    labels = [lay.labels[k] if k < len(lay.labels) else "" for k in range(lay.n_points)]
    if len(lay.labels) < lay.n_points:
        warnings_.append(
            f"POINT:LABELS names {len(lay.labels)} of the {lay.n_points} points; the others are "
            f"named Unlabeled <point number>"
        )
    keep = [k for k, s in enumerate(labels) if not (s and s in lay.non_markers)]
    skipped = [labels[k] for k in range(lay.n_points) if k not in set(keep)]
    if skipped:
        warnings_.append(
            f"{len(skipped)} point(s) are model outputs (POINT:ANGLES, FORCES, ...), not "
            f"markers: left out ({', '.join(skipped[:5])}{', ...' if len(skipped) > 5 else ''})"
        )
    if not keep:
        raise _error(path_s, "no marker points (every point is a model output)")
    kept = [labels[k] for k in keep]
    syntax, names = _marker_names(kept, [k + 1 for k in keep])
    seen: dict[str, int] = {}
    unique = []
    for name in names:
        seen[name] = seen.get(name, 0) + 1
        unique.append(name if seen[name] == 1 else f"{name}#{seen[name]}")
    repeated = sorted(n for n, c in seen.items() if c > 1)
    if repeated:
        warnings_.append(
            f"point label(s) used more than once: {', '.join(repeated[:5])}"
            f"{', ...' if len(repeated) > 5 else ''}; the later ones are named <label>#2, #3, ..."
        )
    return kept, unique, syntax, keep, skipped


def _marker_names(labels: Sequence[str], numbers: Sequence[int]) -> tuple[str, list[str]]:
    """The label syntax (a key of :data:`LABEL_SYNTAXES`) and the marker name of each label.

    ``numbers`` are the points' numbers (from 1), for the names of empty labels.
    """
    unlabeled = [not s or UNLABELED_LABEL.fullmatch(s) is not None for s in labels]
    labeled = [s for s, u in zip(labels, unlabeled, strict=True) if not u]
    if any(":" in s for s in labels):
        syntax = ":"
    elif labeled and all(re.fullmatch(r"[^_]+_.+", s) for s in labeled):
        syntax = "_"
    else:
        syntax = ""
    names = []
    for s, u, k in zip(labels, unlabeled, numbers, strict=True):
        if u:
            names.append(f"Unlabeled {s or k}")
        elif syntax == "_":
            asset, marker = s.split("_", 1)
            names.append(f"{asset}:{marker}")
        else:
            names.append(s)
    return syntax, names


def _length_units(
    text: str | None, extent: float, path_s: str, warnings_: list[str]
) -> tuple[str, float, bool]:
    """(``POINT:UNITS`` as in the file, metres per unit, inferred?), checked against ``extent``.

    ``extent``: the largest (max - min) of one axis over the valid samples [file unit].
    """
    if text:
        scale = LENGTH_SCALE_TO_M.get(text.lower())
        if scale is None:
            raise _error(path_s, f"POINT:UNITS {text!r} is not a length unit (mm, cm, m)")
        lo, hi = PLAUSIBLE_EXTENT_M
        if not lo <= extent * scale <= hi:
            raise _error(
                path_s,
                f"POINT:UNITS {text!r} is implausible: the markers would span "
                f"{extent * scale:.4g} m (a capture spans {lo:g} to {hi:g} m)",
            )
        return text, scale, False
    lo, hi = INFER_EXTENT_M
    fits = [u for u in MISSING_UNIT_CANDIDATES if lo <= extent * LENGTH_SCALE_TO_M[u] <= hi]
    what = "missing" if text is None else "empty"
    if len(fits) != 1:
        readings = ", ".join(
            f"{extent * LENGTH_SCALE_TO_M[u]:.4g} m in {u}" for u in MISSING_UNIT_CANDIDATES
        )
        raise _error(
            path_s,
            f"POINT:UNITS is {what} and the values do not tell the unit (the markers span "
            f"{extent:.4g} file units: {readings}; a capture spans {lo:g} to {hi:g} m)",
        )
    unit = fits[0]
    warnings_.append(
        f"POINT:UNITS is {what}; the values are taken as {unit} (the markers span "
        f"{extent * LENGTH_SCALE_TO_M[unit]:.3g} m)"
    )
    return "", LENGTH_SCALE_TO_M[unit], True


def _screen_up_axis(
    screen: tuple[str, str], warnings_: list[str]
) -> tuple[str | None, tuple[str, str]]:
    """The up axis ``POINT:Y_SCREEN`` states ("Y", "Z" or None) and the screen values."""
    x_s, y_s = screen
    if not y_s:
        return None, screen
    if y_s not in _SCREEN_VALUES or (x_s and (x_s not in _SCREEN_VALUES or x_s[1] == y_s[1])):
        warnings_.append(
            f"POINT:X_SCREEN/Y_SCREEN {x_s!r}/{y_s!r} are not two different axes "
            "(+X ... -Z); ignored"
        )
        return None, screen
    up = SCREEN_UP.get(y_s)
    if up is None:
        warnings_.append(
            f"POINT:Y_SCREEN {y_s!r}: the analysis takes +Y or +Z as up only; the file's up "
            "axis is not used (give tracks.up_axis)"
        )
    return up, screen
