"""Write the small hand-specified Motive CSV fixtures of tests/test_io_motive.py.

Run ``python tests/data/motive/make_fixtures.py`` to regenerate; the files are
committed, so tests never run this. Every value follows :func:`value`, so tests
can check known numbers: asset ``a`` (0-based, file order), component slot
``s`` (0-based within the asset), frame ``f``::

    value = 100 * (a + 1) + 10 * s + 0.5 * f        (file units)

except quaternions (a fixed unit quaternion per asset), Marker Quality (1.0)
and errors (0.0001 * (a + 1)). Layouts follow docs/formats/motive.md.
"""

from __future__ import annotations

from pathlib import Path

HERE = Path(__file__).resolve().parent
QUAT = (0.0, 0.6, 0.0, 0.8)  # x, y, z, w (unit norm)


def value(a: int, s: int, f: int) -> float:
    """Known value of asset a, slot s, frame f (file units)."""
    return 100.0 * (a + 1) + 10.0 * s + 0.5 * f


def meta_line(version: str, **kw: str) -> str:
    keys = [
        ("Format Version", version),
        ("Take Name", kw.get("take", "Take 2026-01-01 01.02.03 PM")),
    ]
    if version != "1.21":
        keys.append(("Take Notes", ""))
    keys += [
        ("Capture Frame Rate", kw.get("rate_s", "120.000000")),
        ("Export Frame Rate", kw.get("rate_s", "120.000000")),
        ("Capture Start Time", kw.get("start", "2026-01-01 01.02.03.456 PM")),
    ]
    if "start_frame" in kw:
        keys.append(("Capture Start Frame", kw["start_frame"]))
    keys += [
        ("Total Frames in Take", kw.get("total", "6")),
        ("Total Exported Frames", kw.get("total", "6")),
        ("Rotation Type", kw.get("rot", "Quaternion")),
        ("Length Units", kw.get("units", "Meters")),
        ("Coordinate Space", "Global"),
    ]
    return ",".join(f"{k},{v}" for k, v in keys)


# An asset: (type, name, id, parent, [(component, axes), ...])
def marker(name: str, id_: str, parent: str = "", quality: bool = False) -> tuple:
    comps = [("Position", ("X", "Y", "Z"))]
    if quality:
        comps.append(("Marker Quality", ("",)))
    return ("Marker", name, id_, parent, comps)


def body(
    ty: str, name: str, id_: str, parent: str = "", euler: bool = False, err: str = ""
) -> tuple:
    rot = ("X", "Y", "Z") if euler else ("X", "Y", "Z", "W")
    comps = [("Rotation", rot), ("Position", ("X", "Y", "Z"))]
    if err:
        comps.append((err, ("",)))
    return (ty, name, id_, parent, comps)


def cell_values(a: int, asset: tuple, f: int) -> list[float]:
    out: list[float] = []
    slot = 0
    for comp, axes in asset[4]:
        for k, _ in enumerate(axes):
            if comp == "Rotation" and len(axes) == 4:
                out.append(QUAT[k])
            elif comp == "Marker Quality":
                out.append(1.0)
            elif comp in ("Mean Marker Error", "Error Per Marker"):
                out.append(0.0001 * (a + 1))
            else:
                out.append(value(a, slot, f))
            slot += 1
    return out


def build(
    version: str,
    assets: list[tuple],
    frames: list[int],
    rate: float = 120.0,
    labelled: bool = True,
    parent_row: bool = False,
    timecode: bool = False,
    time_label: str = "Time (Seconds)",
    time_fmt: str = "{:.6f}",
    num_fmt: str = "{:.6f}",
    quote_ids: bool = True,
    blanks: frozenset[tuple[int, int]] = frozenset(),
    **meta: str,
) -> list[list[str]]:
    """Rows of cells. ``blanks``: (row, data-cell index) pairs written empty."""
    lead = ["", ""] + ([""] if timecode else [])
    label = (lambda s: s) if labelled else (lambda s: "")
    types, names, ids, parents, comps, axes_row = ([], [], [], [], [], [])
    for ty, name, id_, parent, parts in assets:
        for comp, axes in parts:
            for ax in axes:
                types.append(ty)
                names.append(name)
                ids.append(f'"{id_}"' if quote_ids else id_)
                parents.append(parent)
                comps.append(comp)
                axes_row.append(ax)
    rows = [[meta_line(version, **meta)], []]
    rows.append([lead[0], label("Type"), *lead[2:], *types])
    rows.append([lead[0], label("Name"), *lead[2:], *names])
    rows.append([lead[0], label("ID"), *lead[2:], *ids])
    if parent_row:
        rows.append(["", "Parent", *lead[2:], *parents])
    rows.append(["", "", *lead[2:], *comps])
    rows.append(["Frame", time_label, *(["TimeCode"] if timecode else []), *axes_row])
    for r, f in enumerate(frames):
        cells = []
        for a, asset in enumerate(assets):
            cells += [num_fmt.format(v) for v in cell_values(a, asset, f)]
        for r_, k in blanks:
            if r_ == r:
                cells[k] = ""
        tc = [f"14:59:41:{f // 4:02d}.{f % 4:02d}"] if timecode else []
        rows.append([str(f), time_fmt.format(f / rate), *tc, *cells])
    return rows


def write(name: str, rows: list[list[str]], eol: str = "\r\n", bom: bool = False) -> None:
    # Motive writes line 1 and the IDs pre-joined; other cells need no quoting.
    text = eol.join(r[0] if i == 0 else ",".join(r) for i, r in enumerate(rows)) + eol
    (HERE / name).write_bytes((b"\xef\xbb\xbf" if bom else b"") + text.encode("utf-8"))


def main() -> None:
    f6 = list(range(6))
    # 1.21: unlabelled rows, "Frame,Time", Error Per Marker, RB marker with quality.
    rb21 = [
        body(
            "Rigid Body", "Rigid Body 1", "CF5107FCB3ED11E565670A50E6808782", err="Error Per Marker"
        ),
        (
            "Rigid Body Marker",
            "Rigid Body 1_1",
            "CF5107FCB3ED11E565670A50E6808782",
            "",
            [("Position", ("X", "Y", "Z")), ("Marker Quality", ("",))],
        ),
        marker("Rigid Body 1:Marker1", "CF5107FCB3ED11E565670A50E6808783"),
        marker("Unlabeled:108", "8392B20CF49E35707C"),
    ]
    write(
        "v1_21_quat_rb.csv",
        build(
            "1.21",
            rb21,
            f6,
            labelled=False,
            time_label="Time",
            blanks=frozenset({(3, 15), (3, 16), (3, 17)}),
        ),
    )
    # 1.22: labelled, P.M. designator, centimetres, 100 Hz, one Frame jump (2 -> 5).
    m22 = [marker("Rod:Tip", "C3500"), marker("Rod:Butt", "C3510")]
    write(
        "v1_22_markers_cm.csv",
        build(
            "1.22",
            m22,
            [0, 1, 2, 5, 6],
            rate=100.0,
            rate_s="100.000000",
            units="Centimeters",
            total="7",
            start="2018-10-05 12.05.03.445 P.M.",
        ),
    )
    # 1.23 late: Capture Start Frame, Chinese PM, mm, same name as RB marker and Marker.
    a23 = [
        body("Rigid Body", "Handle", "38A5CB7D59611EAF17AD399EC4068AA", err="Mean Marker Error"),
        (
            "Rigid Body Marker",
            "Handle:Marker1",
            "38A5CB7D59611EAF17AD399EC4068AA",
            "",
            [("Position", ("X", "Y", "Z")), ("Marker Quality", ("",))],
        ),
        marker("Handle:Marker1", "CCF60"),
        marker("Rod:Tip", "CCF61"),
        marker("Unlabeled 2001", "C3530"),
    ]
    write(
        "v1_23_mm.csv",
        build(
            "1.23",
            a23,
            f6,
            units="Millimeters",
            start_frame="87471",
            start="2023-03-29 06.23.40.520 下午",
        ),
    )
    # 1.24: TimeCode column, empty designator with a trailing space, centimetres.
    m24 = [
        marker("Oak-D-Kamera:Marker 001", "72244688900411F1794CD665D3A07481"),
        marker("Oak-D-Kamera:Marker 002", "72244688900411F1794CD665D3A07482"),
    ]
    write(
        "v1_24_timecode_cm.csv",
        build(
            "1.24",
            m24,
            f6,
            timecode=True,
            units="Centimeters",
            start="2026-08-04 02.58.35.546 ",
            start_frame="673402",
        ),
    )
    # 1.25: Parent row, bones, bone marker, rigid body, markers; mm; hex:hex IDs.
    a25 = [
        body("Bone", "763:Hip", "37151EE4E17711F0:90AFB54A3B8C2980", parent="Root"),
        body("Bone", "763:Ab", "37151EE4E17711F0:90AFB54A3B8C2981", parent="763:Hip"),
        ("Bone Marker", "763:HipFront", "C", "763:Hip", [("Position", ("X", "Y", "Z"))]),
        body("Rigid Body", "Handle", "85EFFFCCE17B11F0:90AFB54A3B8C2980", err="Mean Marker Error"),
        marker("Rod:Tip", "85EFFFCCE17B11F0:90AFB54A3B8C2981"),
        marker("Unlabeled 3001", "2BA9:D6DF4E53E16911F0"),
    ]
    write(
        "v1_25_parent_mm.csv",
        build(
            "1.25",
            a25,
            f6,
            parent_row=True,
            units="Millimeters",
            start="2025-12-25 12.21.50.291 PM",
            start_frame="923680",
            blanks=frozenset({(2, 25), (2, 26), (2, 27), (4, 28), (4, 29), (4, 30)}),
        ),
    )
    # Quirk: UTF-8 BOM and LF line ends (NMotive style).
    mq = [marker("Rod:Tip", "C1"), marker("Unlabeled 1036", "1A2A8F984BAAD11EE")]
    write("quirk_bom_lf.csv", build("1.23", mq, f6), eol="\n", bom=True)
    # Quirk: spreadsheet re-save of a 1.25 file: padded rows, trimmed zeros, unquoted IDs.
    rows = build(
        "1.25",
        [marker("Rod:Tip", "85EF:90AF")],
        f6,
        parent_row=True,
        rate=120.0,
        units="Millimeters",
        num_fmt="{:g}",
        time_fmt="{:g}",
        quote_ids=False,
        rate_s="120",
    )
    meta_cells = rows[0][0].split(",")
    width = len(meta_cells) + 4
    padded = [meta_cells + [""] * 4] + [r + [""] * (width - len(r)) for r in rows[1:]]
    write("quirk_spreadsheet.csv", [[",".join(padded[0])], *padded[1:]], eol="\n", bom=True)
    # Quirk: Time column rounded to milliseconds (late 1.23 / NMotive).
    write(
        "quirk_ms_time.csv",
        build(
            "1.23",
            mq,
            list(range(12)),
            time_fmt="{:.3f}000",
            total="12",
            start="2023-11-28 10.27.58.765 DU.",
            start_frame="78593",
        ),
    )
    # Quirk: Euler rigid body (degrees), mm, two leading all-zero (untracked) frames.
    rows = build(
        "1.23", [body("Rigid Body", "Wrist", "1A", euler=True)], f6, rot="XYZ", units="Millimeters"
    )
    for r in rows[7:9]:
        r[2:] = ["-0.000000" if k % 2 else "0.000000" for k in range(len(r) - 2)]
    write("quirk_euler_deg.csv", rows)
    # Zero assets (NMotive without marker export).
    write("zero_assets.csv", build("1.23", [], list(range(4)), total="4"), eol="\n")
    # Header information off: frames, time and numbers only.
    body_rows = build("1.23", mq, f6)[7:]
    text = "".join(",".join(r) + "\r\n" for r in body_rows)
    (HERE / "header_off.csv").write_bytes(text.encode("ascii"))
    # Truncated export: the last row is cut in the middle of a cell.
    text = (HERE / "quirk_bom_lf.csv").read_bytes()
    (HERE / "truncated.csv").write_bytes(text[: len(text) - 20])


if __name__ == "__main__":
    main()
