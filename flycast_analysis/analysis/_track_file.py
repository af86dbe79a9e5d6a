"""The track file: a track's columns and its :class:`TrackInfo` as one Parquet file.

:func:`write_track_parquet` stores a track (the columns of
:func:`flycast_analysis.analysis.extract_track`) with its :class:`TrackInfo` as
Parquet metadata (key ``flycast``); :func:`read_track_parquet` reads both back.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..io import atomic_path

if TYPE_CHECKING:
    import pandas as pd

    from ._tracks import TrackInfo


def write_track_parquet(
    track: pd.DataFrame | Mapping[str, NDArray], info: TrackInfo, path: str | Path
) -> None:
    """Write a track to Parquet atomically, ``info`` as JSON under the key ``flycast_track``.

    ``track`` is :func:`flycast_analysis.analysis.extract_track`'s DataFrame or
    its columns as arrays (``TrialAnalysis.track``: written without pandas,
    read back by :func:`read_track_parquet` as the same DataFrame).
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    if isinstance(track, Mapping):
        names = list(track)
        table = pa.Table.from_arrays([_arrow_column(track[k]) for k in names], names=names)
    else:
        table = pa.Table.from_pandas(track, preserve_index=False)
    md = dict(table.schema.metadata or {})
    md[b"flycast_track"] = json.dumps(info.to_dict(), sort_keys=True).encode("utf-8")
    table = table.replace_schema_metadata(md)
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)


def _arrow_column(values: NDArray[Any]) -> Any:
    """One track column as an Arrow array, as ``Table.from_pandas`` makes it (NaN -> null).

    Built from its buffers: ``pyarrow.array`` of a numpy array imports pandas
    (about 0.5 s of CPU time) to check for pandas types.
    """
    import pyarrow as pa

    v = np.ascontiguousarray(values)
    n = v.shape[0]
    if v.dtype == np.bool_:
        data = pa.py_buffer(np.packbits(v, bitorder="little"))
        return pa.Array.from_buffers(pa.bool_(), n, [None, data])
    validity = None
    if v.dtype.kind == "f":
        nan = np.isnan(v)
        if nan.any():
            validity = pa.py_buffer(np.packbits(~nan, bitorder="little"))
    typ = pa.from_numpy_dtype(v.dtype)
    return pa.Array.from_buffers(typ, n, [validity, pa.py_buffer(v)], null_count=-1)


def read_track_parquet(path: str | Path) -> tuple[pd.DataFrame, dict[str, Any]]:
    """Read a track written by :func:`write_track_parquet`: (track, info as a dict)."""
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    md = table.schema.metadata or {}
    info = json.loads(md.get(b"flycast_track", b"{}").decode("utf-8"))
    return table.to_pandas(), info
