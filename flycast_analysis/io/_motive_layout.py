"""Columns of a Motive take: assets keyed by (Type, Name), field checks, unit scales.

Private helper of :mod:`flycast_analysis.io`: turns the descriptor rows
(:mod:`._motive_header`) into assets and per-column scale factors to SI, and
applies the "all-zero pose = not tracked" rule (``docs/formats/motive.md`` section 4).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ._motive_header import ColumnInfo, Header, column_letter, format_error

#: Components whose values are lengths (converted to metres). "Mean Error" and
#: "Size" are the Motive 3.x "Misc. MoCap Data" columns [unverified header text].
LENGTH_FIELDS = frozenset(
    {"Position", "Mean Marker Error", "Error Per Marker", "Mean Error", "Marker Error", "Size"}
)
#: Euler orders Motive offers for ``Rotation Type`` (angles in degrees in the file).
EULER_ORDERS = frozenset({"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"})
#: Asset types whose columns are a measured or solved marker position (matched
#: case-insensitively; "Joint" names per the 3.1 changelog [unverified]).
MARKER_TYPES = ("Marker", "Rigid Body Marker", "Bone Marker", "Joint Marker")
MARKER_TYPES_LOWER = frozenset(t.lower() for t in MARKER_TYPES)


@dataclass(frozen=True)
class MotiveAsset:
    """One asset (rigid body, bone, marker, ...) as the descriptor rows name it."""

    type: str  #: "Rigid Body", "Rigid Body Marker", "Marker", "Bone", "Bone Marker", ...
    name: str  #: e.g. "Rod:Tip", "Unlabeled 1036"
    id: str  #: as in the file, quotes stripped ("" if absent)
    parent: str  #: the 1.25 Parent row, "" otherwise
    fields: tuple[str, ...]  #: components in file order, e.g. ("Rotation", "Position")


@dataclass(frozen=True)
class Layout:
    """Data columns of a take grouped into assets, with their unit scales."""

    columns: list[ColumnInfo]  # data columns in file order
    keys: list[tuple[str, str, str, str]]
    scales: NDArray[np.float64]  # per data column: file unit -> SI
    assets: tuple[MotiveAsset, ...]
    pose_groups: list[NDArray[np.intp]]  # per asset: positions in `columns` (all its columns)
    pose_value_cols: list[NDArray[np.intp]]  # per asset: rotation+position columns


def describe(header: Header, j: int) -> str:
    """'column F (6; Marker 'Rod:Tip' Position Y)' for messages."""
    where = f"column {column_letter(j)} ({j + 1}"
    if j >= header.n_cols:
        return where + "; beyond the header)"
    c = header.columns[j]
    if j < 2 or not c.type:
        return where + f"; {c.axis or 'no header'})"
    return where + f"; {c.type} {c.name!r} {c.component} {c.axis})".replace(" )", ")")


def build_layout(header: Header, rotation_type: str, scale: float, path: str) -> Layout:
    """Group the data columns into assets keyed by (Type, Name); validate their fields."""
    data_cols = [c for c in header.columns[2:] if c.type]
    groups: dict[tuple[str, str], list[int]] = {}
    for k, c in enumerate(data_cols):
        groups.setdefault((c.type, c.name), []).append(k)
    keys: list[tuple[str, str, str, str]] = []
    scales = np.ones(len(data_cols))
    assets = []
    pose_groups, pose_cols = [], []
    seen_keys: dict[tuple[str, str, str, str], int] = {}
    for (ty, name), members in groups.items():
        cols = [data_cols[k] for k in members]
        where = f"{ty} {name!r}"
        line = header.axis_line
        for c in cols:
            if c.id != cols[0].id or c.parent != cols[0].parent:
                raise format_error(
                    path, None, f"{describe(header, c.index)}: ID/Parent differ within {where}"
                )
            if not c.component:
                raise format_error(
                    path, line - 1, f"{describe(header, c.index)}: empty component cell"
                )
        fields = tuple(dict.fromkeys(c.component for c in cols))
        axes = {f: [c.axis for c in cols if c.component == f] for f in fields}
        if "Position" in axes and sorted(axes["Position"]) != ["X", "Y", "Z"]:
            raise format_error(
                path, line, f"{where}: Position axes {axes['Position']} (expected X, Y, Z)"
            )
        if ty.lower() in MARKER_TYPES_LOWER and "Position" not in axes:
            raise format_error(path, line, f"{where}: a {ty} without Position columns")
        euler = False
        if "Rotation" in axes:
            rot = sorted(axes["Rotation"])
            quat_file = rotation_type.lower() == "quaternion"
            if rot == ["W", "X", "Y", "Z"] and quat_file:
                pass
            elif rot == ["X", "Y", "Z"] and rotation_type.upper() in EULER_ORDERS:
                euler = True
            else:
                raise format_error(
                    path,
                    line,
                    f"{where}: Rotation axes {axes['Rotation']} do not fit Rotation Type "
                    f"{rotation_type!r}",
                )
        for k, c in zip(members, cols, strict=True):
            key = (ty, name, c.component, c.axis)
            if key in seen_keys:
                raise format_error(
                    path,
                    line,
                    f"{describe(header, c.index)} repeats {describe(header, seen_keys[key])}",
                )
            seen_keys[key] = c.index
            keys.append(key)
            if c.component in LENGTH_FIELDS:
                scales[k] = scale
            elif c.component == "Rotation" and euler:
                scales[k] = math.pi / 180.0
        assets.append(MotiveAsset(ty, name, cols[0].id, cols[0].parent, fields))
        pose_groups.append(np.array(members, dtype=np.intp))
        pose_cols.append(
            np.array(
                [
                    k
                    for k, c in zip(members, cols, strict=True)
                    if c.component in ("Rotation", "Position")
                ],
                dtype=np.intp,
            )
        )
    # Keys follow file order within each asset; reorder the groups to file order too.
    order = np.concatenate(pose_groups) if pose_groups else np.array([], dtype=np.intp)
    inverse = np.empty_like(order)
    inverse[order] = np.arange(order.size)
    file_keys = [keys[i] for i in inverse]
    return Layout(
        columns=data_cols,
        keys=file_keys,
        scales=scales,
        assets=tuple(assets),
        pose_groups=pose_groups,
        pose_value_cols=pose_cols,
    )


def blank_zero_poses(values: NDArray[np.float64], layout: Layout, warnings: list[str]) -> None:
    """Set an asset to NaN in frames where its rotation+position are all exactly 0 (in place)."""
    for asset, group, pose in zip(
        layout.assets, layout.pose_groups, layout.pose_value_cols, strict=True
    ):
        if pose.size == 0 or values.shape[0] == 0:
            continue
        if pose[-1] - pose[0] == pose.size - 1:  # contiguous (the usual layout): no copy
            zero = np.all(values[:, pose[0] : pose[-1] + 1] == 0.0, axis=1)
        else:
            zero = np.all(values[:, pose] == 0.0, axis=1)
        n = int(np.count_nonzero(zero))
        if n:
            values[np.ix_(zero, group)] = np.nan
            warnings.append(
                f"{asset.type} {asset.name!r}: {n} frame(s) with rotation and position all "
                "exactly 0 treated as not tracked (NaN)"
            )
