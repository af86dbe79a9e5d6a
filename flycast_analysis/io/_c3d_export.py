"""Write a simulated cast as a C3D file: the markers of :func:`export_motive_csv`, in C3D.

:func:`export_c3d` gives a lab's C3D export of the take
:func:`export_motive_csv` writes from the same simulation and options: the
same marker names (spelt with Motive's "Marker Name Syntax" ``:``, ``_`` or
none), world frame, yaw, resampling, noise and gaps. It builds that Motive
export in a temporary folder, reads it back with :func:`read_motive_take` and
writes its markers with the ``c3d`` package's writer, so the two files of one
simulation hold the same positions (up to the C3D's float32) by construction,
not by a second copy of the marker placement.

World frame
-----------
``up_axis="Y"`` keeps Motive's Y-up world. ``up_axis="Z"`` writes what
Motive's Z-up axis convention for biomechanics tools (Visual3D) gives:
(x, y, z) -> (x, -z, y), a rotation about +X, so a yaw about +Y (toward -Z)
becomes the same yaw about +Z (toward +Y). ``POINT:X_SCREEN``/``Y_SCREEN``
are ``+X``/``+Y`` or ``+X``/``+Z`` unless ``screen_axes=False``.
"""

from __future__ import annotations

import tempfile
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray

from ..errors import ConfigError
from ._atomic import atomic_open
from ._motive import marker_positions, read_motive_take
from ._motive_writer import export_motive_csv

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["C3DExportInfo", "export_c3d"]

_UNITS = {"mm": ("mm", 1000.0), "m": ("m", 1.0)}
#: The software named in MANUFACTURER:SOFTWARE of the files written.
SOFTWARE = "flycast_analysis.io.export_c3d"


@dataclass(frozen=True)
class C3DExportInfo:
    """What :func:`export_c3d` wrote.

    Attributes
    ----------
    path : str
        The C3D file.
    n_frames : int
        Frames written.
    rate_hz : float
        ``POINT:RATE`` [Hz] (as float32 in the file).
    labels : tuple of str
        ``POINT:LABELS``, in file order.
    markers : tuple of str
        The same markers as :func:`export_motive_csv` names them (``Rod:Tip`` ...).
    yaw_deg : float
        Yaw of the casting plane about the up axis [deg].
    origin_m : tuple of float
        Motive-world (Y-up) position of the shoulder [m].
    seed : int
        Seed of the noise generator.
    noise_mm : float
        Standard deviation of the noise per coordinate [mm].
    units : str
        ``POINT:UNITS``: ``"mm"`` or ``"m"``.
    up_axis : str
        ``"Y"`` or ``"Z"``: the file's up axis.
    label_separator : str
        ``":"``, ``"_"`` or ``""``.
    storage : str
        ``"float"`` or ``"integer"``.
    point_scale : float
        ``POINT:SCALE`` as written (negative for float storage) [file unit].
    interpolation : str
        ``"cubic"`` or ``"linear"``.
    """

    path: str
    n_frames: int
    rate_hz: float
    labels: tuple[str, ...]
    markers: tuple[str, ...]
    yaw_deg: float
    origin_m: tuple[float, float, float]
    seed: int
    noise_mm: float
    units: str
    up_axis: str
    label_separator: str
    storage: str
    point_scale: float
    interpolation: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-able plain types."""
        d = asdict(self)
        for key in ("labels", "markers", "origin_m"):
            d[key] = list(d[key])
        return d


def export_c3d(
    sim: pd.DataFrame,
    out_path: str | Path,
    *,
    units: Literal["mm", "m"] = "mm",
    rate_hz: float = 120.0,
    noise_mm: float = 0.1,
    seed: int = 0,
    stations: Sequence[str | float] | None = None,
    arm_markers: bool = True,
    yaw_deg: float = 30.0,
    interpolation: Literal["cubic", "linear"] = "cubic",
    origin_m: Sequence[float] | None = None,
    gaps: Iterable[tuple[str, float, float]] = (),
    meta: Mapping[str, Any] | None = None,
    up_axis: Literal["Y", "Z"] = "Y",
    label_separator: Literal[":", "_", ""] = ":",
    screen_axes: bool = True,
    storage: Literal["float", "integer"] = "float",
) -> C3DExportInfo:
    """Write a simulation as a C3D file of labeled markers (Motive's C3D export).

    Parameters
    ----------
    sim : DataFrame
        Simulation result (:mod:`flycast_analysis.sim` convention), as for
        :func:`export_motive_csv`.
    out_path : str or Path
        The C3D file to write (atomically).
    units, rate_hz, noise_mm, seed, stations, arm_markers, yaw_deg, interpolation
        As :func:`export_motive_csv` (units: ``POINT:UNITS``; rate: ``POINT:RATE``
        [Hz]; noise [mm]; yaw [deg]).
    origin_m, gaps, meta
        As :func:`export_motive_csv` (origin [m] in Motive's Y-up world; gaps [s]).
    up_axis : {"Y", "Z"}
        The file's up axis (module docstring).
    label_separator : {":", "_", ""}
        How an asset's marker is labelled: ``Rod:Tip``, ``Rod_Tip`` or ``Tip``
        (Motive's "Marker Name Syntax"; ``""`` drops the asset name).
    screen_axes : bool
        Write ``POINT:X_SCREEN`` and ``POINT:Y_SCREEN`` (which give the up axis).
    storage : {"float", "integer"}
        Float32 coordinates (``POINT:SCALE`` < 0) or int16 words times
        ``POINT:SCALE`` > 0 (resolution max|coordinate| / 32000, the format's rule).

    Returns
    -------
    C3DExportInfo

    Raises
    ------
    ConfigError
        A bad argument (as :func:`export_motive_csv`, and the C3D options).
    SimulationError
        As :func:`export_motive_csv`.

    Notes
    -----
    Frames are numbered from 1 (the C3D convention); frame k is at t = (k - 1)
    / rate from the take start. A gap is a point with residual -1 (the
    package's writer then leaves the point's last written coordinates in the
    file: readers go by the residual). A valid point's residual word is
    round(noise / |scale|) (at most 255; 0 for noise 0, "modelled data");
    camera masks are 0 (none known). No analog channels.
    ``MANUFACTURER:SOFTWARE`` is :data:`SOFTWARE`.
    """
    import c3d  # here: only a C3D export pays its import

    if up_axis not in ("Y", "Z"):
        raise ConfigError(f"up_axis must be Y or Z, got {up_axis!r}")
    if label_separator not in (":", "_", ""):
        raise ConfigError(f"label_separator must be ':', '_' or '', got {label_separator!r}")
    if storage not in ("float", "integer"):
        raise ConfigError(f"storage must be float or integer, got {storage!r}")
    if units not in _UNITS:
        raise ConfigError(f"export.units must be m or mm, got {units!r}")
    with tempfile.TemporaryDirectory(prefix="flycast-c3d-") as tmp:
        info = export_motive_csv(
            sim,
            Path(tmp) / "take.csv",
            units=units,
            rate_hz=rate_hz,
            noise_mm=noise_mm,
            seed=seed,
            stations=stations,
            arm_markers=arm_markers,
            yaw_deg=yaw_deg,
            interpolation=interpolation,
            origin_m=origin_m,
            gaps=gaps,
            meta=meta,
        )
        take, _ = read_motive_take(Path(tmp) / "take.csv")
    unit_text, per_m = _UNITS[units]
    pos = np.stack([marker_positions(take, n) for n in info.markers], axis=1) * per_m
    if up_axis == "Z":
        pos = np.stack([pos[..., 0], -pos[..., 2], pos[..., 1]], axis=-1)
    valid: NDArray[np.bool_] = np.all(np.isfinite(pos), axis=2)
    largest = float(np.max(np.abs(pos[valid]))) if valid.any() else 1.0
    resolution = max(largest, 1e-6 * per_m) / 32000.0  # the format's rule for POINT:SCALE
    noise_units = float(noise_mm) * per_m / 1000.0
    residual = min(255.0, float(np.rint(noise_units / resolution)))
    pos = np.where(valid[..., None], pos, 0.0)
    if storage == "integer":
        # the package's writer truncates coordinate / scale to int16: hand it the
        # rounded step plus half a step (away from 0), so truncation gives the rounding
        steps = np.rint(pos / resolution)
        pos = (steps + 0.5 * np.sign(steps)) * resolution
    n_frames, n_markers = int(pos.shape[0]), int(pos.shape[1])
    points = np.zeros((n_frames, n_markers, 5), dtype=np.float32)
    points[..., :3] = pos
    points[..., 3] = np.where(valid, residual * resolution, -1.0)
    labels = tuple(_label(n, label_separator) for n in info.markers)
    if len(set(labels)) != len(labels):
        raise ConfigError(
            f"label_separator {label_separator!r} gives repeated labels: {', '.join(labels)}"
        )
    writer = c3d.Writer(
        point_rate=float(rate_hz),
        point_scale=-resolution if storage == "float" else resolution,
        point_units=unit_text.ljust(4),
    )
    writer.set_point_labels(list(labels))
    if screen_axes:
        writer.set_screen_axis("+X", "+Y" if up_axis == "Y" else "+Z")
    maker = writer.get_create("MANUFACTURER")
    maker.add_str("SOFTWARE", "Software that wrote the file", SOFTWARE, len(SOFTWARE))
    no_analog = np.zeros((0, 0), dtype=np.float32)
    writer.add_frames([(points[k], no_analog) for k in range(n_frames)])
    out_path = Path(out_path)
    with atomic_open(out_path, "wb") as fh, warnings.catch_warnings():
        # the package's metadata check notes "No analog data found in file." (none is meant)
        warnings.filterwarnings("ignore", message="No analog data", category=UserWarning)
        writer.write(fh)
    return C3DExportInfo(
        path=str(out_path),
        n_frames=n_frames,
        rate_hz=float(np.float32(rate_hz)),
        labels=labels,
        markers=info.markers,
        yaw_deg=float(yaw_deg),
        origin_m=info.origin_m,
        seed=int(seed),
        noise_mm=float(noise_mm),
        units=units,
        up_axis=up_axis,
        label_separator=label_separator,
        storage=storage,
        point_scale=float(np.float32(-resolution if storage == "float" else resolution)),
        interpolation=interpolation,
    )


def _label(name: str, separator: str) -> str:
    """``Rod:Tip`` as labelled with ``separator`` (``Rod:Tip``, ``Rod_Tip``, ``Tip``)."""
    asset, _, marker = name.rpartition(":")
    if not asset or separator == ":":
        return name
    return f"{asset}_{marker}" if separator == "_" else marker
