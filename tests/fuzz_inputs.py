"""Inputs of the ``flycast analyze`` fuzz tests (tests/test_fuzz_analyze.py).

Valid takes (:func:`base_takes`: one 2 s forward cast simulated once per
session with :func:`simulate_cast` and exported by :func:`export_motive_csv`
three ways, plus the reader fixtures in tests/data/motive/) and the
hypothesis strategies that break them: :func:`broken_takes` (crop, 0-3
semantic mutations of :func:`mutate`, then one byte-level mutation of
:func:`mutate_bytes`) and :func:`broken_frames` (values the reader would
refuse written straight into the take DataFrame). :func:`quiet` silences the
allowed warnings. Imported explicitly by the test module (not a conftest).
"""

from __future__ import annotations

import contextlib
import math
import tempfile
import warnings
from collections.abc import Iterator
from functools import lru_cache
from pathlib import Path

import numpy as np
import pandas as pd
from hypothesis import strategies as st

from flycast_analysis.analysis import analyze_file
from flycast_analysis.errors import DataQualityWarning

DATA = Path(__file__).resolve().parent / "data" / "motive"
#: Scratch directory of the fuzz session (removed by the test module's fixture).
_TMP = Path(tempfile.mkdtemp(prefix="analyze-fuzz-"))


@contextlib.contextmanager
def quiet() -> Iterator[None]:
    """Allowed warnings: data-quality notes and numpy's RuntimeWarning on junk values."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataQualityWarning)
        warnings.simplefilter("ignore", RuntimeWarning)
        yield


# ------------------------------------------------------------ valid takes
class Take:
    """A Motive CSV as header lines (up to the ``Frame,Time`` row) and a data grid of cells."""

    def __init__(self, text: str, events: tuple[float, float] | None = None) -> None:
        self.events = events  # (t of the loading maximum, t of the RSP) [s], if known
        rows = text.replace("\r\n", "\n").split("\n")
        k = next(i for i, r in enumerate(rows) if r.startswith("Frame"))
        self.head = [r.split(",") for r in rows[: k + 1]]
        self.data = [r.split(",") for r in rows[k + 1 :] if r]

    def copy(self) -> Take:
        t = Take.__new__(Take)
        t.events = self.events
        t.head = [list(r) for r in self.head]
        t.data = [list(r) for r in self.data]
        return t

    def row(self, label: str) -> list[str] | None:
        """The descriptor row whose column-B label is ``label`` (Type, Name, ID, Parent)."""
        for r in self.head[1:]:
            if len(r) > 1 and r[1] == label:
                return r
        return None

    def marker_cols(self) -> dict[str, list[int]]:
        """Marker name -> its data column indices (position columns only)."""
        names, types = self.row("Name"), self.row("Type")
        out: dict[str, list[int]] = {}
        if names is None or types is None:
            return out
        for j, (ty, n) in enumerate(zip(types, names, strict=False)):
            if j >= 2 and ty in ("Marker", "Rigid Body Marker") and n:
                out.setdefault(n, []).append(j)
        return out

    def to_bytes(self, crlf: bool = True) -> bytes:
        nl = "\r\n" if crlf else "\n"
        return (nl.join(",".join(r) for r in [*self.head, *self.data]) + nl).encode("utf-8")


@lru_cache(maxsize=1)
def base_takes() -> tuple[tuple[str, bytes, tuple[float, float] | None], ...]:
    """Valid takes: two simulated 2 s casts (cached per session) and the reader fixtures.

    Each with its name and, for the simulated ones, the times of the loading
    maximum and of the RSP [s] (from analysing the unmutated take).
    """
    from flycast_analysis.config import load_config
    from flycast_analysis.io import export_motive_csv
    from flycast_analysis.sim import ArmParams, RodParams, cast_from_config, simulate_cast

    cfg = load_config()
    rod, arm = RodParams.from_config(cfg["rod"]), ArmParams.from_config(cfg["arm"])
    sim = simulate_cast(rod, arm, cast_from_config(cfg, "forward"), dt_s=1e-3, duration_s=2.0)
    frame = sim.to_frame()
    out = []
    d = _TMP / "base"
    d.mkdir(exist_ok=True)
    for name, kw in (
        ("sim_125_mm", {"format_version": "1.25", "units": "mm"}),
        (
            "sim_123_m_rb",
            {"format_version": "1.23", "units": "m", "arm_markers": False,
             "rigid_body_handle": True, "yaw_deg": -70.0},
        ),
        (
            "sim_125_m_gaps",
            {"format_version": "1.25", "units": "m", "stations": ["J0", "J1", 0.5, "tip"],
             "gaps": [("Rod:Tip", 0.70, 0.72), ("Rod:J1", 1.0, 1.2)], "yaw_deg": 150.0},
        ),
    ):  # fmt: skip
        p = d / f"{name}.csv"
        export_motive_csv(frame, p, noise_mm=0.1, seed=1, **kw)
        with quiet():
            rsp = analyze_file(p, trial=name).rsp
        out.append((name, p.read_bytes(), (rsp.max_bend_t_s, rsp.t_s)))
    skip = ("header_off.csv", "truncated.csv")
    out += [
        (p.stem, p.read_bytes(), None) for p in sorted(DATA.glob("*.csv")) if p.name not in skip
    ]
    return tuple(out)


# ------------------------------------------------------------- mutations
JUNK = [
    "nan", "NaN", "inf", "-inf", "Infinity", "1e400", "-1e400", "1e308", "-1e308", "1e-320",
    "abc", "True", "0x1F", "1.2.3", '"', " ", "--1", "e5", "∞", "9" * 400, "",
]  # fmt: skip
#: Mutations the reader accepts (they reach the analysis); listed 3x to weight them.
ANALYSIS_OPS = [
    "nan_marker", "nan_range", "nan_sparse", "constant", "never_straight", "short",
    "duplicate_name", "huge_cells", "scale_huge", "scale_tiny", "tip_rename", "stuck_tip",
    "swap_markers", "freeze_handle", "noisy_tip", "flip_up", "zeros", "none",
]  # fmt: skip
#: Mutations that mostly break the file itself (the reader's errors).
READER_OPS = [
    "frame_swap", "frame_reverse", "junk_cells", "descriptors", "type_cell", "drop_column",
    "units", "rate",
]  # fmt: skip
SEMANTIC = ANALYSIS_OPS * 3 + READER_OPS
BYTES = ["none"] * 5 + ["truncate", "junk", "big_line", "empty", "bom_crlf"]


def _numeric_cols(take: Take) -> list[int]:
    return sorted(j for cols in take.marker_cols().values() for j in cols)


def _fmt(x: float) -> str:
    return repr(float(x))


def _scale_cells(take: Take, factor: float) -> None:
    for r in take.data:
        for j in range(2, len(r)):
            try:
                r[j] = _fmt(float(r[j]) * factor) if r[j] else r[j]
            except ValueError:
                pass


def _num(row: list[str], j: int) -> float:
    """Cell j of a row as a float (NaN when missing or not a number: an earlier op's junk)."""
    try:
        return float(row[j])
    except (IndexError, ValueError):
        return math.nan


def _column(take: Take, j: int) -> np.ndarray:
    return np.array([float(r[j]) if j < len(r) and r[j] else np.nan for r in take.data])


def _set_column(take: Take, j: int, x: np.ndarray) -> None:
    for r, v in zip(take.data, x, strict=True):
        if j < len(r):
            r[j] = "" if not np.isfinite(v) else f"{v:.6f}"


def mutate(take: Take, op: str, draw: st.DrawFn) -> None:
    """Apply one semantic mutation ``op`` to ``take`` in place."""
    markers = take.marker_cols()
    names = list(markers)
    n = len(take.data)
    try:
        _mutate_values(take, op, draw, markers)
    except ValueError:  # a cell made non-numeric by an earlier op: leave it
        pass
    if op == "nan_marker" and names:
        for j in markers[draw(st.sampled_from(names))]:
            for r in take.data:
                if j < len(r):
                    r[j] = ""
    elif op == "nan_range" and names and n:
        cols = markers[draw(st.sampled_from(names))]
        a = draw(st.integers(0, n - 1))
        b = draw(st.integers(a, min(n, a + 60)))
        for r in take.data[a:b]:
            for j in cols:
                if j < len(r):
                    r[j] = ""
    elif op == "constant" and n:
        first = take.data[0]
        take.data = [r[:2] + first[2:] for r in take.data]
    elif op == "never_straight" and n > 2 and take.events is not None:
        # end the take, or freeze every marker, between the loading maximum and the RSP
        t_max, t_rsp = take.events
        t_cut = t_max + draw(st.floats(0.05, 0.95)) * (t_rsp - t_max)
        k = next((i for i, r in enumerate(take.data) if _num(r, 1) >= t_cut), n)
        if draw(st.booleans()):
            take.data = take.data[: max(k, 2)]
        elif k < n:
            take.data = take.data[:k] + [r[:2] + take.data[k][2:] for r in take.data[k:]]
    elif op == "short" and n:
        a = draw(st.integers(0, max(n - 5, 0)))
        take.data = take.data[a : a + draw(st.integers(1, 5))]
    elif op == "duplicate_name" and len(names) >= 2:
        a, b = draw(st.permutations(names))[:2]
        row = take.row("Name")
        assert row is not None
        for j in markers[a]:
            row[j] = b
    elif op == "frame_swap" and n >= 2:
        i, k = draw(st.integers(0, n - 1)), draw(st.integers(0, n - 1))
        take.data[i][0], take.data[k][0] = take.data[k][0], take.data[i][0]
    elif op == "frame_reverse":
        take.data.reverse()
    elif op == "huge_cells" and n:
        val = draw(
            st.sampled_from(["1e308", "-1e308", "1e300", "1e400", "-1.7976931348623157e308"])
        )
        cols = _numeric_cols(take) or [2]
        for _ in range(draw(st.integers(1, 20))):
            r = take.data[draw(st.integers(0, n - 1))]
            j = draw(st.sampled_from(cols))
            if j < len(r):
                r[j] = val
    elif op == "junk_cells" and n:
        width = max(len(r) for r in take.data)
        for _ in range(draw(st.integers(1, 5))):
            r = take.data[draw(st.integers(0, n - 1))]
            j = draw(st.integers(0, width - 1))
            if j < len(r):
                r[j] = draw(st.sampled_from(JUNK))
    elif op == "scale_huge":
        _scale_cells(take, draw(st.sampled_from([1e150, 1e300, 1e305])))
    elif op == "scale_tiny":
        _scale_cells(take, draw(st.sampled_from([1e-150, 1e-300, 1e-310, 0.0])))
    elif op == "descriptors" and len(take.head) > 3:
        block = take.head[1:-1]
        action = draw(st.sampled_from(["shuffle", "delete", "duplicate"]))
        if action == "shuffle":
            block = draw(st.permutations(block))
        elif action == "delete":
            del block[draw(st.integers(0, len(block) - 1))]
        else:
            block.insert(
                draw(st.integers(0, len(block))), block[draw(st.integers(0, len(block) - 1))]
            )
        take.head = [take.head[0], *block, take.head[-1]]
    elif op == "type_cell":
        row = take.row("Type")
        if row is not None and len(row) > 2:
            j = draw(st.integers(2, len(row) - 1))
            row[j] = draw(st.sampled_from(["Rigid Body", "Bone", "Marker", "", "Unknown", "Force"]))
    elif op == "drop_column":
        width = len(take.head[-1])
        if width > 3:
            j = draw(st.integers(0, width - 1))
            for r in [*take.head, *take.data]:
                if j < len(r) and len(r) == width:
                    del r[j]
    elif op == "units":
        m = take.head[0]
        for i in range(len(m) - 1):
            if m[i] == "Length Units":
                m[i + 1] = draw(
                    st.sampled_from(["Meters", "Millimeters", "Centimeters", "Furlongs", ""])
                )
    elif op == "rate":
        m = take.head[0]
        for i in range(len(m) - 1):
            if m[i] == "Export Frame Rate":
                m[i + 1] = draw(
                    st.sampled_from(["0", "-120", "1e-300", "1e308", "nan", "7", "1e6"])
                )
    elif op == "tip_rename":
        row = take.row("Name")
        if row is not None:
            for j in range(len(row)):
                row[j] = row[j].replace("Tip", "T1p")
    elif op == "stuck_tip" and "Rod:Tip" in markers and n:
        # the tip sits on the butt marker: zero chord, undefined angles
        j0 = markers.get("Rod:J0")
        if j0:
            for r in take.data:
                for a, b in zip(markers["Rod:Tip"], j0, strict=False):
                    if a < len(r) and b < len(r):
                        r[a] = r[b]


def _mutate_values(take: Take, op: str, draw: st.DrawFn, markers: dict[str, list[int]]) -> None:
    """The numeric mutations (columns parsed as floats)."""
    names = list(markers)
    n = len(take.data)
    if not n or not names:
        return
    if op == "nan_sparse":
        frac = draw(st.sampled_from([0.05, 0.3, 0.7]))
        rng = np.random.default_rng(draw(st.integers(0, 2**16)))
        for j in _numeric_cols(take):
            x = _column(take, j)
            x[rng.random(n) < frac] = np.nan
            _set_column(take, j, x)
    elif op == "swap_markers" and len(names) >= 2:
        a, b = draw(st.permutations(names))[:2]
        for ja, jb in zip(markers[a], markers[b], strict=False):
            xa, xb = _column(take, ja), _column(take, jb)
            _set_column(take, ja, xb)
            _set_column(take, jb, xa)
    elif op == "freeze_handle":
        # the handle markers hold still while the tip moves (an arm that never turns)
        for name in ("Rod:J0", "Rod:J1"):
            for j in markers.get(name, []):
                x = _column(take, j)
                _set_column(take, j, np.full(n, x[0]))
    elif op == "noisy_tip":
        tip = next((m for m in names if "tip" in m.lower()), names[-1])
        sd = draw(st.sampled_from([1.0, 100.0, 1e4]))
        rng = np.random.default_rng(draw(st.integers(0, 2**16)))
        for j in markers[tip]:
            _set_column(take, j, _column(take, j) + sd * rng.standard_normal(n))
    elif op == "flip_up":
        # swap the Y and Z columns of every marker: the rod casts in a horizontal plane
        for cols in markers.values():
            if len(cols) == 3:
                y, z = _column(take, cols[1]), _column(take, cols[2])
                _set_column(take, cols[1], z)
                _set_column(take, cols[2], y)
    elif op == "zeros":
        for j in _numeric_cols(take):
            _set_column(take, j, np.zeros(n))


def mutate_bytes(raw: bytes, op: str, draw: st.DrawFn) -> bytes:
    """Apply one byte-level mutation."""
    if op == "truncate":
        return raw[: draw(st.integers(0, len(raw)))]
    if op == "junk":
        at = draw(st.integers(0, len(raw)))
        return raw[:at] + draw(st.binary(max_size=64)) + raw[at + draw(st.integers(0, 64)) :]
    if op == "big_line":
        rows = raw.split(b"\n")
        unit = draw(st.sampled_from([b"1,", b"x", b",", b"9", b'"']))
        rows.insert(draw(st.integers(0, len(rows))), unit * ((1 << 20) // len(unit)))
        return b"\n".join(rows)
    if op == "empty":
        return b""
    if op == "bom_crlf":
        return b"\xef\xbb\xbf" + raw.replace(b"\r\n", b"\n").replace(b"\n", b"\r")
    return raw


class Broken:
    """A mutated take: its bytes and a short description (the repr hypothesis prints)."""

    def __init__(self, raw: bytes, how: str) -> None:
        self.raw, self.how = raw, how

    def __repr__(self) -> str:
        return f"Broken({self.how}, {len(self.raw)} bytes, head={self.raw[:60]!r})"


@st.composite
def broken_takes(draw: st.DrawFn) -> Broken:
    """A mutated Motive CSV."""
    # the simulated takes (analysable) are drawn 3/4 of the time, the reader fixtures 1/4
    bases = base_takes()
    sims = [b for b in bases if b[2] is not None]
    others = [b for b in bases if b[2] is None]
    name, raw, events = draw(st.sampled_from(sims * (3 * len(others) // len(sims)) + others))
    take = Take(raw.decode("utf-8-sig"), events)
    n = len(take.data)
    how = [name]
    if n > 60 and draw(st.booleans()):
        length = draw(st.integers(60, min(240, n)))
        # half the crops start early enough to keep the cast's loading and RSP
        early = max(0, min(n - length, round(120 * events[0]) - 10)) if events else n - length
        a = draw(st.integers(0, early if draw(st.booleans()) else n - length))
        take.data = take.data[a : a + length]
        how.append(f"crop[{a}:{a + length}]")
    ops = draw(st.lists(st.sampled_from(SEMANTIC), min_size=0, max_size=3))
    for op in ops:
        mutate(take, op, draw)
    bop = draw(st.sampled_from(BYTES))
    out = mutate_bytes(take.to_bytes(crlf=draw(st.booleans())), bop, draw)
    return Broken(out, " ".join([*how, *ops, bop]))


# --------------------------------------------------- DataFrame-level input
VALUES = [math.inf, -math.inf, math.nan, 1e308, -1e308, 1e-320, 0.0, 1e30]


@lru_cache(maxsize=1)
def base_frames() -> tuple[tuple[pd.DataFrame, object], ...]:
    from flycast_analysis.io import read_motive_csv

    out = []
    for name, raw, _ in base_takes()[:3]:
        p = _TMP / "base" / f"{name}.csv"
        p.write_bytes(raw)
        out.append(read_motive_csv(p))
    return tuple(out)


class BrokenFrame:
    """A mutated take DataFrame and its meta, with a short repr."""

    def __init__(self, data: pd.DataFrame, meta: object, how: str) -> None:
        self.data, self.meta, self.how = data, meta, how

    def __repr__(self) -> str:
        return f"BrokenFrame({self.how}, shape={self.data.shape})"


@st.composite
def broken_frames(draw: st.DrawFn) -> BrokenFrame:
    data, meta = draw(st.sampled_from(base_frames()))
    n = len(data)
    length = draw(st.integers(2, min(240, n)))
    a = draw(st.integers(0, n - length))
    df = data.iloc[a : a + length].copy()
    v = df.to_numpy(copy=True)
    how = [f"{Path(meta.path).stem}[{a}:{a + length}]"]
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["cells", "column", "rows", "scale", "constant"]))
        val = draw(st.sampled_from(VALUES))
        how.append(f"{kind}={val}")
        if kind == "cells":
            for _ in range(draw(st.integers(1, 30))):
                v[draw(st.integers(0, length - 1)), draw(st.integers(0, v.shape[1] - 1))] = val
        elif kind == "column":
            v[:, draw(st.integers(0, v.shape[1] - 1))] = val
        elif kind == "rows":
            i = draw(st.integers(0, length - 1))
            v[i : i + draw(st.integers(1, 30))] = val
        elif kind == "scale":
            with np.errstate(all="ignore"):
                v *= draw(st.sampled_from([1e300, 1e-300, -1.0, 0.0]))
        else:
            v[:] = v[0]
    df = pd.DataFrame(v, index=df.index, columns=df.columns)
    return BrokenFrame(df, meta, " ".join(how))
