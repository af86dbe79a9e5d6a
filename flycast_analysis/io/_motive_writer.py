"""Synthetic OptiTrack Motive CSV exports from a rod simulation.

:func:`export_motive_csv` turns a simulation result (the column convention of
:mod:`flycast_analysis.sim`) into the file a lab would get from Motive's GUI
export of a take with labeled markers on the rod and the arm: the layout of
``docs/formats/motive.md`` sections 1-5, format 1.25 (Motive 3.2) or late
1.23 (Motive 2.3), so the real reader and the whole pipeline can be tested on
takes whose truth is known.

World frame
-----------
Motive's world is Y-up and right-handed. The casting plane is vertical; a
point (x, y) of the cast frame (x horizontal in the plane, y up, shoulder at
the origin) is placed at::

    world = origin + R_y(yaw) @ (x, y, 0)
          = (ox + x cos(yaw),  oy + y,  oz - x sin(yaw))

``R_y`` is the right-handed rotation about +Y: yaw 0 puts cast +x on world
+X; a positive yaw turns cast +x from +X toward -Z. The casting plane's
normal (cast +z) is ``R_y(yaw) @ (0, 0, 1) = (sin(yaw), 0, cos(yaw))``.

Sampling
--------
Frame k is at ``t0 + k / rate_hz`` (t0 = the first simulation sample).
Motive's 120 Hz does not divide the simulator's 1 kHz, so every coordinate is
interpolated in time between integration steps, by a cubic spline by default.
Linear interpolation errs by up to ``h**2 / 8 * max|a|`` (a = the point's
acceleration, h = the step): the tip of the Table 1 cast reaches
|a| ~ 4000 m/s^2 at the stop, so linear gives ~0.5 mm at h = 1 ms, five
times the 0.1 mm marker noise. The not-a-knot cubic spline (error O(h**4))
measured at most 0.02 mm at h = 2 ms on the same cast (against the 1 ms
steps in between), hence ~0.001 mm at 1 ms. ``interpolation="linear"``
stays available (it never overshoots). tests/io/test_synthetic.py measures
both, on an analytic motion and on a simulated cast.

Time
----
``Time (Seconds)`` is ``k / rate_hz`` (from the take start) with 6 decimals
in format 1.25, rounded to milliseconds in 1.23 (as Motive 2.3 wrote it,
docs/formats/motive.md section 5); readers should rebuild time from Frame.
"""

from __future__ import annotations

import datetime as _dt
import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pandas as pd
from numpy.typing import NDArray
from scipy.interpolate import CubicSpline

from .._validate import require_choice
from ..errors import ConfigError, SimulationError
from ._atomic import atomic_open
from ._motive_writer_header import Block, header_lines
from ._motive_writer_markers import (
    handle_quaternion,
    joints_of,
    n_links,
    parse_stations,
    quat_from_rotvec,
    quat_mul,
    rod_points,
    sim_column,
)

__all__ = [
    "ExportInfo",
    "export_kwargs",
    "export_motive_csv",
    "parse_gaps",
]

#: Name of the optional rigid-body asset carried by the handle.
HANDLE_RIGID_BODY = "Handle"
#: Arm markers (the wrist is the rod's J0 marker, so it is not repeated).
ARM_MARKERS = ("Arm:Shoulder", "Arm:Elbow")
_UNITS = {"m": ("Meters", 1.0), "mm": ("Millimeters", 1000.0)}
_VERSIONS = ("1.23", "1.25")
#: A take start that makes default exports reproducible byte for byte.
DEFAULT_CAPTURE_START = _dt.datetime(2026, 1, 1, 12, 0, 0)
_DEFAULT_SHOULDER_HEIGHT_M = 1.40
#: One asset's columns: (Type, Name, component per column, axis per column, values (F, k)).
_GAP_RE = re.compile(
    r"^(?P<name>[^@]+)@(?P<a>\d*\.?\d+(?:[eE][-+]?\d+)?)-(?P<b>\d*\.?\d+(?:[eE][-+]?\d+)?)$"
)


@dataclass(frozen=True)
class ExportInfo:
    """What :func:`export_motive_csv` wrote.

    Attributes
    ----------
    path : str
        The CSV file.
    n_frames : int
        Number of data rows.
    rate_hz : float
        Export (= capture) frame rate [Hz].
    markers : tuple of str
        Names of the ``Marker`` columns, in file order.
    rigid_bodies : tuple of str
        Names of the ``Rigid Body`` assets (``("Handle",)`` or empty).
    yaw_deg : float
        Yaw of the casting plane about world +Y [deg].
    origin_m : tuple of float
        World position of the shoulder [m].
    seed : int
        Seed of the noise generator.
    noise_mm : float
        Standard deviation of the noise per coordinate [mm].
    units : str
        ``"m"`` or ``"mm"``: the file's length unit.
    format_version : str
        ``"1.23"`` or ``"1.25"``.
    interpolation : str
        ``"cubic"`` or ``"linear"``: how the simulation was resampled.
    """

    path: str
    n_frames: int
    rate_hz: float
    markers: tuple[str, ...]
    rigid_bodies: tuple[str, ...]
    yaw_deg: float
    origin_m: tuple[float, float, float]
    seed: int
    noise_mm: float
    units: str
    format_version: str
    interpolation: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-able plain types."""
        d = asdict(self)
        d["markers"] = list(self.markers)
        d["rigid_bodies"] = list(self.rigid_bodies)
        d["origin_m"] = list(self.origin_m)
        return d


# ---------------------------------------------------------------- parsing --


def parse_gaps(text: str | Iterable[str]) -> tuple[tuple[str, float, float], ...]:
    """Parse occlusion gaps written ``"Rod:Tip@0.9-0.95,Rod:J3@1.2-1.3"``.

    Parameters
    ----------
    text : str or iterable of str
        Comma-separated ``NAME@T_START-T_END`` items (times [s]), or a list
        of such items (the config form). An empty string gives no gaps.

    Returns
    -------
    tuple of (name, t_start_s, t_end_s)

    Raises
    ------
    ConfigError
        An item does not match the syntax or has ``t_end < t_start``; the
        message quotes the item.
    """
    items = text.split(",") if isinstance(text, str) else list(text)
    out = []
    for raw in items:
        item = str(raw).strip()
        if not item:
            continue
        m = _GAP_RE.match(item)
        if m is None:
            raise ConfigError(
                f"gap {item!r} is not NAME@T_START-T_END (times in s, e.g. Rod:Tip@0.9-0.95)"
            )
        a, b = float(m["a"]), float(m["b"])
        if b < a:
            raise ConfigError(f"gap {item!r}: end {b} s is before start {a} s")
        out.append((m["name"].strip(), a, b))
    return tuple(out)


def _shoulder_height(meta: Mapping[str, Any] | None) -> float:
    arm = (meta or {}).get("arm")
    if isinstance(arm, Mapping):
        for key in ("shoulder_height_m", "shoulder_height"):
            if isinstance(arm.get(key), int | float):
                return float(arm[key])
    return _DEFAULT_SHOULDER_HEIGHT_M


# ---------------------------------------------------------------- export --


def _check_options(
    format_version: str,
    interpolation: str,
    units: str,
    rate_hz: float,
    noise_mm: float,
    seed: int,
    yaw_deg: float,
) -> None:
    """Refuse an export option out of range (ConfigError naming the ``export.*`` key)."""
    if format_version not in _VERSIONS:
        raise ConfigError(f"export.format_version must be 1.23 or 1.25, got {format_version!r}")
    if interpolation not in ("cubic", "linear"):
        raise ConfigError(f"export.interpolation must be cubic or linear, got {interpolation!r}")
    if units not in _UNITS:
        raise ConfigError(f"export.units must be m or mm, got {units!r}")
    if not (isinstance(rate_hz, int | float) and math.isfinite(rate_hz) and rate_hz > 0):
        raise ConfigError(f"export.rate_hz must be > 0, got {rate_hz!r}")
    if not (isinstance(noise_mm, int | float) and math.isfinite(noise_mm) and noise_mm >= 0):
        raise ConfigError(f"export.noise_mm must be >= 0, got {noise_mm!r}")
    if not (isinstance(seed, int) and not isinstance(seed, bool) and seed >= 0):
        raise ConfigError(f"export.seed must be an integer >= 0, got {seed!r}")
    if not math.isfinite(yaw_deg):
        raise ConfigError(f"export.yaw_deg must be finite, got {yaw_deg!r}")


def _origin(origin_m: Any, meta: Any) -> tuple[float, float, float]:
    """The shoulder in the world [m]: ``origin_m``, else above the floor at the arm's height."""
    try:
        origin = (
            (0.0, _shoulder_height(meta), 0.0)
            if origin_m is None
            else tuple(float(v) for v in origin_m)
        )
    except (TypeError, ValueError):
        origin = ()
    if len(origin) != 3 or not all(math.isfinite(v) for v in origin):
        raise ConfigError(f"export.origin_m must be three finite numbers [m], got {origin_m!r}")
    return (origin[0], origin[1], origin[2])


def _gap_masks(
    blocks: list[Block], gaps: Any, time_s: NDArray[np.float64]
) -> dict[str, NDArray[np.bool_]]:
    """Per exported asset, the frames an occlusion ``(name, t_start, t_end)`` [s] blanks."""
    known = [b[1] for b in blocks]
    gap_mask = {b[1]: np.zeros(time_s.size, dtype=bool) for b in blocks}
    for g_name, a, b in gaps:
        if g_name not in known:
            raise ConfigError(
                f"gap marker {g_name!r} is not exported (exported: {', '.join(known)})"
            )
        gap_mask[g_name] |= (time_s >= a - 1e-9) & (time_s <= b + 1e-9)
    return gap_mask


def _data_lines(
    blocks: list[Block],
    gap_mask: dict[str, NDArray[np.bool_]],
    frame: NDArray[np.int64],
    rate_hz: float,
    format_version: str,
) -> list[str]:
    """The data rows: frame, Time [s] and every block's values, blank where occluded."""
    if format_version == "1.23":
        # Motive 2.3 (late 1.23) writes Time rounded to milliseconds.
        time_txt = [f"{math.floor(k * 1000.0 / rate_hz + 0.5) / 1000.0:.6f}" for k in frame]
    else:
        time_txt = [f"{v:.6f}" for v in frame / rate_hz]
    cells = [
        [("" if gap_mask[b[1]][k] else f"{v:.6f}") for b in blocks for v in b[4][k]] for k in frame
    ]
    return [",".join([str(k), time_txt[k], *cells[k]]) for k in frame]


def export_motive_csv(
    sim: pd.DataFrame,
    out_path: str | Path,
    *,
    format_version: Literal["1.23", "1.25"] = "1.25",
    units: Literal["m", "mm"] = "mm",
    rate_hz: float = 120.0,
    noise_mm: float = 0.1,
    seed: int = 0,
    stations: Sequence[str | float] | None = None,
    arm_markers: bool = True,
    rigid_body_handle: bool = False,
    yaw_deg: float = 30.0,
    interpolation: Literal["cubic", "linear"] = "cubic",
    origin_m: Sequence[float] | None = None,
    gaps: Iterable[tuple[str, float, float]] = (),
    meta: Mapping[str, Any] | None = None,
    take_name: str | None = None,
    capture_start: _dt.datetime = DEFAULT_CAPTURE_START,
    capture_start_frame: int = 0,
) -> ExportInfo:
    """Write a simulation as a Motive CSV export of labeled markers.

    Parameters
    ----------
    sim : DataFrame
        Simulation result (:mod:`flycast_analysis.sim` convention): ``t`` [s],
        ``x_J0, y_J0 ... x_Jn, y_Jn`` [m]; ``x_elbow, y_elbow`` [m] if
        ``arm_markers``; ``handle_angle`` [rad] if ``rigid_body_handle``.
    out_path : str or Path
        The CSV to write (atomically).
    format_version : {"1.25", "1.23"}
        1.25 = Motive 3.2 (``Parent`` row, 6-decimal Time); 1.23 = Motive 2.3
        late style (no ``Parent`` row, Time rounded to milliseconds).
    units : {"mm", "m"}
        Length unit of the file (``Length Units``).
    rate_hz : float
        Capture and export frame rate [Hz].
    noise_mm : float
        Standard deviation of the Gaussian noise added to every coordinate
        [mm]; 0 gives exact positions (rounded to 6 decimals).
    seed : int
        Seed of ``numpy.random.Generator(PCG64(seed))``.
    stations : sequence of str or float, optional
        Rod markers: ``"J0"`` ... ``"Jn"``, ``"tip"`` (= Jn, named
        ``Rod:Tip``) or a fraction f of the straight rod length, measured
        along the links from J0 (0.5 -> ``Rod:S050``). Default: J0 ... J(n-1)
        and the tip.
    arm_markers : bool
        Add ``Arm:Shoulder`` and ``Arm:Elbow``.
    rigid_body_handle : bool
        Add a ``Rigid Body`` asset ``Handle`` (see Notes).
    yaw_deg : float
        Yaw of the casting plane about world +Y [deg] (module docstring).
    interpolation : {"cubic", "linear"}
        How coordinates are resampled from the simulation steps (module
        docstring): a not-a-knot cubic spline, or linear.
    origin_m : sequence of 3 float, optional
        World position of the shoulder [m]. Default ``(0, h, 0)`` with h =
        ``meta["arm"]["shoulder_height_m"]`` if given, else 1.4 m.
    gaps : iterable of (name, t_start_s, t_end_s)
        Occlusions: the named marker (or ``Handle``) has empty cells in every
        frame whose Time satisfies ``t_start_s <= t <= t_end_s`` [s].
    meta : mapping, optional
        The simulation's metadata (only ``arm.shoulder_height_m`` is used).
    take_name : str, optional
        Default: Motive's default name from ``capture_start``.
    capture_start : datetime
        ``Capture Start Time`` (fixed default, so exports are reproducible).
    capture_start_frame : int
        ``Capture Start Frame`` (the camera system's frame counter).

    Returns
    -------
    ExportInfo

    Raises
    ------
    ConfigError
        A bad argument (unit, version, rate, station, gap marker name).
    SimulationError
        ``sim`` lacks a needed column, has non-finite values or a
        non-increasing ``t``.

    Notes
    -----
    Column order follows Motive: assets first (the ``Handle`` rigid body:
    Rotation X,Y,Z,W, Position X,Y,Z, Mean Marker Error), then the markers
    (rod stations in the given order, then the arm). Noise is drawn in one
    fixed order (all marker coordinates, frame-major, then the rigid body),
    so the same seed gives the same bytes, and turning the rigid body on does
    not change the marker noise.

    The ``Handle`` pose is the handle link's: position J0; orientation
    ``R_y(yaw) @ R_z(handle_angle)``, i.e. a rotation by the handle angle
    about the casting plane's world normal applied after the plane's yaw, so
    local +X points from J0 to J1 and local +Z is the plane normal. The
    quaternion is scalar-last (x, y, z, w) like Motive's columns and
    ``scipy.spatial.transform.Rotation.as_quat()``, active (body to world),
    Hamilton convention, sign chosen with w >= 0. Noise (heuristic): the
    position gets the marker noise; the orientation a random rotation vector
    with sd ``noise / handle length`` [rad] per component (the angle error
    of a marker baseline as long as the handle). Mean Marker Error is the
    expected 3-D error of one noisy marker, ``noise * sqrt(8 / pi)``.

    Motive writes 1.25 marker IDs as two 16-hex halves joined by ``:`` and
    1.23 IDs as 32 hex digits; both are double-quoted here, derived from the
    name by SHA-256. The ``Parent`` row is empty for markers (seen) and for
    the rigid body (unverified for 1.25 rigid bodies). Lines end CRLF, as
    Motive's GUI export writes them.
    """
    _check_options(format_version, interpolation, units, rate_hz, noise_mm, seed, yaw_deg)
    unit_name, scale = _UNITS[units]
    yaw = math.radians(float(yaw_deg))
    origin = _origin(origin_m, meta)

    t_sim = sim_column(sim, "t")
    if t_sim.size < 2 or np.any(np.diff(t_sim) <= 0):
        raise SimulationError("simulation column 't' must be strictly increasing (>= 2 rows)")
    n = n_links(sim)
    st = tuple(parse_stations(stations) or ([f"J{i}" for i in range(n)] + ["tip"]))
    points = rod_points(sim, st)
    if arm_markers:
        zeros = np.zeros_like(t_sim)
        points[ARM_MARKERS[0]] = np.stack([zeros, zeros], axis=1)
        points[ARM_MARKERS[1]] = np.stack(
            [sim_column(sim, "x_elbow"), sim_column(sim, "y_elbow")], axis=1
        )
    names = tuple(points)

    # Frames from the first simulation sample to the last, at the export rate.
    n_frames = math.floor((t_sim[-1] - t_sim[0]) * rate_hz + 1e-9) + 1
    frame = np.arange(n_frames)
    t_out = t_sim[0] + frame / rate_hz

    def resample(v: NDArray[np.float64]) -> NDArray[np.float64]:
        if interpolation == "linear":
            return np.interp(t_out, t_sim, v)
        return np.asarray(CubicSpline(t_sim, v)(t_out), dtype=np.float64)

    def world(xy: NDArray[np.float64]) -> NDArray[np.float64]:
        x, y = resample(xy[:, 0]), resample(xy[:, 1])
        return np.stack(
            [origin[0] + x * math.cos(yaw), origin[1] + y, origin[2] - x * math.sin(yaw)], axis=1
        )

    noise_m = float(noise_mm) / 1000.0
    rng = np.random.Generator(np.random.PCG64(seed))
    pos = np.stack([world(points[k]) for k in names], axis=1)  # (F, M, 3) [m]
    pos = pos + rng.normal(0.0, noise_m, size=pos.shape) if noise_m > 0 else pos

    blocks: list[Block] = []
    if rigid_body_handle:
        theta = resample(sim_column(sim, "handle_angle"))
        blocks.append(_handle_block(joints_of(sim), theta, world, rng, noise_m, yaw, scale))
    for j, name in enumerate(names):
        blocks.append(("Marker", name, ["Position"] * 3, ["X", "Y", "Z"], pos[:, j] * scale))

    time_s = frame / rate_hz  # Motive's Time: from the take start
    gap_mask = _gap_masks(blocks, gaps, time_s)

    lines = header_lines(
        blocks,
        format_version=format_version,
        unit_name=unit_name,
        rate_hz=float(rate_hz),
        n_frames=n_frames,
        take_name=take_name,
        capture_start=capture_start,
        capture_start_frame=capture_start_frame,
    )
    lines += _data_lines(blocks, gap_mask, frame, float(rate_hz), format_version)
    out_path = Path(out_path)
    with atomic_open(out_path, "w", newline="") as fh:
        fh.write("\r\n".join(lines) + "\r\n")
    return ExportInfo(
        path=str(out_path), n_frames=n_frames, rate_hz=float(rate_hz), markers=names,
        rigid_bodies=(HANDLE_RIGID_BODY,) if rigid_body_handle else (),
        yaw_deg=float(yaw_deg), origin_m=origin, seed=int(seed), noise_mm=float(noise_mm),
        units=units, format_version=format_version, interpolation=interpolation,
    )  # fmt: skip


def _handle_block(
    joints: NDArray[np.float64],
    theta: NDArray[np.float64],
    world: Any,
    rng: np.random.Generator,
    noise_m: float,
    yaw: float,
    scale: float,
) -> Block:
    """The ``Handle`` rigid body's columns (pose and noise: Notes of export_motive_csv)."""
    quat = handle_quaternion(theta, yaw)
    p0 = world(joints[0])
    if noise_m > 0:
        l_handle = float(np.linalg.norm(joints[1, 0] - joints[0, 0]))
        p0 = p0 + rng.normal(0.0, noise_m, size=p0.shape)
        dq = quat_from_rotvec(rng.normal(0.0, noise_m / l_handle, size=(theta.size, 3)))
        quat = quat_mul(dq, quat)
    quat = np.where(quat[:, 3:] < 0, -quat, quat)
    err = np.full((theta.size, 1), noise_m * math.sqrt(8.0 / math.pi) * scale)
    fields = ["Rotation"] * 4 + ["Position"] * 3 + ["Mean Marker Error"]
    axes = ["X", "Y", "Z", "W", "X", "Y", "Z", ""]
    values = np.concatenate([quat, p0 * scale, err], axis=1)
    return ("Rigid Body", HANDLE_RIGID_BODY, fields, axes, values)


def export_kwargs(
    section: Mapping[str, Any], overrides: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """Keyword arguments of :func:`export_motive_csv` from the ``export`` config section.

    ``overrides`` (the ``flycast export-motive`` flags, by option name) win over
    the section where they are not None.

    Raises
    ------
    ConfigError
        A value is out of range or a gap/station list does not parse; the
        message names the ``export.*`` key (or flag) and the bad text.
    """

    def pick(flag: str, key: str) -> Any:
        value = overrides.get(flag) if overrides is not None else None
        return section[key] if value is None else value

    version = str(pick("format_version", "format_version"))
    kw: dict[str, Any] = {
        "format_version": require_choice(version, "export.format_version", ("1.23", "1.25")),
        "units": require_choice(pick("units", "units"), "export.units", ("m", "mm")),
        "rate_hz": float(pick("rate_hz", "rate_hz")),
        "noise_mm": float(pick("noise_mm", "noise_mm")),
        "seed": pick("seed", "seed"),
        "yaw_deg": float(pick("yaw_deg", "yaw_deg")),
        "interpolation": require_choice(
            pick("interpolation", "interpolation"), "export.interpolation", ("cubic", "linear")
        ),
        "arm_markers": bool(pick("arm_markers", "arm_markers")),
        "rigid_body_handle": bool(pick("rigid_body_handle", "rigid_body_handle")),
    }
    if not isinstance(kw["seed"], int) or isinstance(kw["seed"], bool) or kw["seed"] < 0:
        raise ConfigError(f"export.seed must be an integer >= 0, got {kw['seed']!r}")
    for key in ("rate_hz", "yaw_deg"):
        if not math.isfinite(kw[key]):
            raise ConfigError(f"export.{key} must be finite, got {kw[key]!r}")
    if not kw["rate_hz"] > 0:
        raise ConfigError(f"export.rate_hz must be > 0, got {kw['rate_hz']!r}")
    if not (math.isfinite(kw["noise_mm"]) and kw["noise_mm"] >= 0):
        raise ConfigError(f"export.noise_mm must be a finite number >= 0, got {kw['noise_mm']!r}")
    origin = section.get("origin_m")
    if origin is not None:
        if not (isinstance(origin, list) and len(origin) == 3):
            raise ConfigError(f"export.origin_m must be [x, y, z] [m] or null, got {origin!r}")
        kw["origin_m"] = origin
    for key, flag, parse in (
        ("stations", "--stations", parse_stations),
        ("gaps", "--gaps", parse_gaps),
    ):
        given = overrides.get(key) if overrides is not None else None
        try:
            kw[key] = parse(section[key] if given is None else given)
        except ConfigError as exc:
            raise ConfigError(f"{flag if given is not None else 'export.' + key}: {exc}") from None
    if overrides is not None and overrides.get("take_name"):
        kw["take_name"] = overrides["take_name"]
    return kw
