"""Write the small hand-specified C3D fixtures of tests/test_io_c3d.py.

Run ``python tests/data/c3d/make_fixtures.py`` to regenerate (needs the ``c3d``
package); the files are committed, so tests never run this. Every coordinate
follows :func:`value`, so tests can check known numbers: marker ``a``
(0-based, file order), axis ``s`` (0 = X, 1 = Y, 2 = Z), frame ``f``
(0-based)::

    value = SCALE * (100 * (a + 1) + 10 * s + 0.5 * f)        (file units)

with SCALE = 1 for the files in mm and 0.01 for those in metres (so both span
about 0.3 m). The residual word is 1 (times |POINT:SCALE|) except in
``gaps.c3d``, where :data:`GAPS` lists the (marker, first frame, last frame + 1)
runs written as invalid (-1) and marker 1's frame 0 has residual 0 (modelled).
"""

from __future__ import annotations

from pathlib import Path

import c3d
import numpy as np

HERE = Path(__file__).resolve().parent
N_FRAMES = 6
LABELS = ("Rod:Tip", "Rod:J0", "Rod:J1", "Arm:Shoulder")
#: (marker, first frame, last frame + 1) written invalid in gaps.c3d.
GAPS = ((0, 2, 4), (2, 5, 6))


def value(a: int, s: int, f: int, scale: float = 1.0) -> float:
    """Known coordinate of marker a, axis s, frame f (file units)."""
    return scale * (100.0 * (a + 1) + 10.0 * s + 0.5 * f)


def coordinates(n_markers: int, scale: float = 1.0) -> np.ndarray:
    """(frames, markers, 3) coordinates by :func:`value`."""
    return np.array(
        [
            [[value(a, s, f, scale) for s in range(3)] for a in range(n_markers)]
            for f in range(N_FRAMES)
        ]
    )


def write(
    name: str,
    labels: tuple[str, ...] = LABELS,
    *,
    units: str | None = "mm",
    scale: float = 1.0,
    rate: float = 120.0,
    point_scale: float = -0.01,
    screen: tuple[str, str] | None = None,
    invalid: tuple[tuple[int, int, int], ...] = (),
    modelled: tuple[tuple[int, int], ...] = (),
) -> Path:
    """Write one fixture: :func:`value` coordinates, residual 1 (x |point_scale|).

    ``units=None`` leaves POINT:UNITS out (the writer always adds it: its name
    is overwritten as UNITX, a parameter no reader knows).
    """
    xyz = coordinates(len(labels), scale)
    res = np.full(xyz.shape[:2], abs(point_scale), dtype=np.float32)
    for a, f0, f1 in invalid:
        res[f0:f1, a] = -1.0
    for a, f in modelled:
        res[f, a] = 0.0
    pts = np.zeros((*xyz.shape[:2], 5), dtype=np.float32)
    pts[..., :3] = xyz
    pts[..., 3] = res
    writer = c3d.Writer(
        point_rate=rate, point_scale=point_scale, point_units=(units or "mm").ljust(4)
    )
    writer.set_point_labels(list(labels))
    if screen is not None:
        writer.set_screen_axis(*screen)
    empty = np.zeros((0, 0), dtype=np.float32)
    writer.add_frames([(pts[f], empty) for f in range(N_FRAMES)])
    path = HERE / name
    with path.open("wb") as fh:
        writer.write(fh)
    if units is None:
        raw = path.read_bytes()
        assert raw.count(b"UNITS") == 1, name
        path.write_bytes(raw.replace(b"UNITS", b"UNITX"))
    return path


def main() -> None:
    import warnings

    warnings.filterwarnings("ignore", message="No analog data")
    write("units_mm.c3d")
    write("units_m.c3d", units="m", scale=0.01, point_scale=-0.0001)
    write("units_missing_mm.c3d", units=None)
    write("units_missing_m.c3d", units=None, scale=0.01, point_scale=-0.0001)
    write("units_missing_cm.c3d", units=None, scale=0.2)  # spans 60 units: 0.06 m or 60 m
    write("units_deg.c3d", units="deg")
    write("units_m_implausible.c3d", units="m", scale=10.0, point_scale=-1.0)  # 3 km
    write("units_mm_implausible.c3d", units="mm", scale=0.01, point_scale=-0.0001)  # 3 mm
    write("integer.c3d", point_scale=0.5)  # every value a whole number of steps
    write("gaps.c3d", invalid=GAPS, modelled=((1, 0),))
    write("all_invalid.c3d", invalid=tuple((a, 0, N_FRAMES) for a in range(len(LABELS))))
    write("rate_107.c3d", rate=107.527)
    write("labels_underscore.c3d", ("Rod_Tip", "Rod_J0", "Rod_J1", "Arm_Shoulder", "_0001"))
    write("labels_plain.c3d", ("Tip", "J0", "J1", "Shoulder"))
    write("labels_odd.c3d", ("Rod:Tip", "Rod:Tip", "", "*7", "Rod:J0"))
    write("screen_y.c3d", screen=("+X", "+Y"))
    write("screen_z.c3d", screen=("+X", "+Z"))
    write("screen_minus_z.c3d", screen=("+X", "-Z"))
    write("screen_bad.c3d", screen=("+Z", "+Z"))


if __name__ == "__main__":
    main()
