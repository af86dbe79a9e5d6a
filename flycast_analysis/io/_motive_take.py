"""A Motive take as plain arrays, and the column look-ups every take reader shares.

:class:`MotiveTake` holds what the DataFrame of
:func:`flycast_analysis.io.read_motive_csv` holds (times, the value table,
the ``(type, name, field, axis)`` column keys) without pandas: the analysis of
one take reads a few dozen columns by key, and importing pandas (about 0.5 s
of CPU time) and building its MultiIndex cost more than that whole analysis.
:meth:`MotiveTake.to_frame` gives the DataFrame.

:func:`column_keys` and :func:`column_values` read either form, so the track
code works on both.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    import pandas as pd

#: Names of the four column levels (the DataFrame's MultiIndex names).
COLUMN_NAMES = ("type", "name", "field", "axis")

ColumnKey = tuple[str, str, str, str]


@dataclass(frozen=True, eq=False)
class MotiveTake:
    """One take: rows at times ``t``, columns keyed ``(type, name, field, axis)``.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Frame / Export Frame Rate [s].
    values : ndarray, shape (N, C)
        float64, SI units (as :func:`flycast_analysis.io.read_motive_csv`), NaN = no data.
    keys : tuple of (str, str, str, str)
        The C column keys in file order, unique.
    """

    t: NDArray[np.float64]
    values: NDArray[np.float64]
    keys: tuple[ColumnKey, ...]
    _where: dict[ColumnKey, int] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_where", {k: i for i, k in enumerate(self.keys)})

    @property
    def index(self) -> NDArray[np.float64]:
        """The times [s] (as the DataFrame's index)."""
        return self.t

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, columns)."""
        return (int(self.values.shape[0]), int(self.values.shape[1]))

    @property
    def columns(self) -> tuple[ColumnKey, ...]:
        """The column keys (iterates like the DataFrame's MultiIndex)."""
        return self.keys

    def positions(self, keys: Sequence[ColumnKey]) -> list[int] | None:
        """Positions of the columns ``keys``, or None if one is absent."""
        try:
            return [self._where[k] for k in keys]
        except KeyError:
            return None

    def to_frame(self) -> pd.DataFrame:
        """The take as :func:`flycast_analysis.io.read_motive_csv` returns it (shares values)."""
        import pandas as pd

        if self.keys:
            columns = _column_index(list(self.keys))
        else:
            columns = pd.MultiIndex(levels=[[]] * 4, codes=[[]] * 4, names=list(COLUMN_NAMES))
        index = pd.Index(self.t, name="t", dtype=np.float64)
        return pd.DataFrame(self.values, index=index, columns=columns, copy=False)


def _column_index(keys: list[ColumnKey]) -> pd.MultiIndex:
    """The columns' MultiIndex, equal to ``MultiIndex.from_tuples(keys)`` (sorted levels).

    Speed: ``from_tuples`` factorises each level through a Categorical (about
    3 ms for a few dozen columns); sorted levels and integer codes built here
    give the same index in 0.3 ms.
    """
    import pandas as pd

    levels: list[list[str]] = []
    codes: list[list[int]] = []
    for values in zip(*keys, strict=True):
        uniq = sorted(set(values))
        where = {v: i for i, v in enumerate(uniq)}
        levels.append(uniq)
        codes.append([where[v] for v in values])
    return pd.MultiIndex(
        levels=levels, codes=codes, names=list(COLUMN_NAMES), verify_integrity=False
    )


def column_keys(data: Any) -> list[ColumnKey]:
    """The ``(type, name, field, axis)`` keys of a take's columns, in order ([] if not 4-level).

    Parameters
    ----------
    data : MotiveTake or pandas.DataFrame
        As returned by :func:`flycast_analysis.io.read_motive_take` or
        :func:`flycast_analysis.io.read_motive_csv`.
    """
    if isinstance(data, MotiveTake):
        return list(data.keys)
    columns = data.columns
    if getattr(columns, "nlevels", 0) != 4 or data.shape[1] == 0:
        return []
    return [tuple(k) for k in columns]  # type: ignore[misc]


def column_values(data: Any, keys: Sequence[ColumnKey]) -> NDArray[np.float64] | None:
    """A new float64 array of the columns ``keys`` of a take, shape (N, len(keys)); None if absent.

    Speed: on a DataFrame, ``data.loc[:, keys]`` with a MultiIndex costs about
    5 ms per call (it rebuilds a MultiIndex from the keys), a dict of the
    column tuples a few microseconds.
    """
    if isinstance(data, MotiveTake):
        pos = data.positions(keys)
        if pos is None:
            return None
        values = data.values
    else:
        pos = _frame_positions(data, keys)
        if pos is None:
            return None
        values = data.to_numpy(dtype=np.float64, copy=False)
    return np.array(values[:, pos], dtype=np.float64)


def _frame_positions(data: Any, keys: Sequence[ColumnKey]) -> list[int] | None:
    """Positions of ``keys`` in a DataFrame's 4-level columns, or None if one is absent."""
    columns = data.columns
    if getattr(columns, "nlevels", 0) != 4:
        return None
    if not columns.is_unique:  # never from read_motive_csv; the general (slow) lookup
        import pandas as pd

        if any(k not in columns for k in keys):
            return None
        return [int(i) for i in columns.get_indexer(pd.MultiIndex.from_tuples(keys))]
    where: dict[Any, int] = {key: i for i, key in enumerate(columns)}
    try:
        return [where[k] for k in keys]
    except KeyError:
        return None


__all__ = ["COLUMN_NAMES", "MotiveTake", "column_keys", "column_values"]
