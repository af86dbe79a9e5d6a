"""One entry for a take file of any supported format, chosen by the file's suffix.

:func:`read_take` reads a Motive CSV export (:func:`read_motive_take`) or a
C3D file (:func:`read_c3d_take`) into the same :class:`MotiveTake`; each
reader is imported only when a file of its format is read.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import TakeFormatError

if TYPE_CHECKING:
    from ._c3d import C3DMeta
    from ._motive import MotiveMeta
    from ._motive_take import MotiveTake

__all__ = ["TAKE_SUFFIXES", "read_take"]

#: Suffixes of the take files read (compared case-insensitively).
TAKE_SUFFIXES = (".csv", ".c3d")


def read_take(
    path: str | Path, *, up_axis: str | None = None, **kw: Any
) -> tuple[MotiveTake, MotiveMeta | C3DMeta]:
    """Read a take with the reader of its suffix (:data:`TAKE_SUFFIXES`, any case).

    Parameters
    ----------
    path : str or Path
        A Motive CSV export (``.csv``) or a C3D file (``.c3d``).
    up_axis : {"Y", "Z"}, optional
        The caller's up axis, for formats that can state their own (C3D:
        ``meta.up_axis`` is the file's if it states one, else this); a Motive
        CSV states none and its meta has no up axis.
    **kw
        Passed to the reader (``time_tolerance_s`` of :func:`read_motive_take`).

    Returns
    -------
    take : MotiveTake
        The same columns from either format: ``("Marker", name, "Position",
        axis)`` [m], NaN for gaps (and rigid bodies from a Motive CSV).
    meta : MotiveMeta or C3DMeta
        Both carry ``path``, ``export_rate_hz``, ``rotation_type``, ``frames``,
        ``n_frames``, ``length_units`` and ``warnings``.

    Raises
    ------
    TakeFormatError
        The suffix is not one of :data:`TAKE_SUFFIXES` (the message names it);
        or the reader's own subclass (``MotiveFormatError``, ``C3DFormatError``).
    OSError
        The file cannot be read.
    """
    suffix = Path(path).suffix.lower()
    if suffix == ".csv":
        from ._motive import read_motive_take

        return read_motive_take(path, **kw)
    if suffix == ".c3d":
        from ._c3d import read_c3d_take

        return read_c3d_take(path, up_axis=up_axis, **kw)
    shown = repr(Path(path).suffix) if suffix else "no suffix"
    raise TakeFormatError(
        f"{path}: {shown} is not a take file suffix (a take is one of "
        f"{', '.join(TAKE_SUFFIXES)}: a Motive CSV export or a C3D file)"
    )
