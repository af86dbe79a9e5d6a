"""Robot joint-trajectory files: a CSV table plus a JSON sidecar (canonical format).

A trajectory is written as ``NAME.csv`` with the header :data:`COLUMNS` and
one row per controller sample, and ``NAME.json`` beside it (the sidecar:
provenance given by the caller, plus a ``trajectory`` block this module adds).

Columns (SI; floats as ``%.9g``):

* ``t_s`` [s], strictly increasing at the controller rate;
* ``theta_s_rad``, ``theta_e_rad``, ``theta_w_rad`` [rad]: shoulder, elbow, wrist;
* ``omega_s_rad_s`` ... [rad/s]; ``alpha_s_rad_s2`` ... [rad/s²].

What the file states
--------------------
The column names give the units; the sidecar's ``trajectory`` block states the
angle convention (``angle_convention``: ``link``, the absolute angle of each
link from the horizontal, or ``joint``, relative joint angles; see
:data:`CONVENTION_MEANS`), the ``units`` of every column and the
``controller_rate_hz``. :func:`read_trajectory_csv` returns them
(:class:`TrajectoryFile`) and refuses a file whose statements contradict each
other or the file: a stated rate the time column does not step at, units other
than the columns', a convention other than ``link``/``joint``. A sidecar written
before the convention was stated gives it as ``angle_reading`` (the
``arm.angle_reading`` it was made with: ``absolute`` = link, ``relative`` =
joint), which is read the same way; a CSV without a sidecar states nothing
beyond its column names.

Quirks and rules
----------------
* Nothing is written unless :func:`check_trajectory` finds no problem in the
  values as written (after ``%.9g`` rounding): time strictly increasing at the
  stated rate, all values finite, every joint limit respected (angle,
  velocity, acceleration, and jerk: the acceleration changes by at most
  ``jerk_max`` x h per row), the first and last rows at rest (the arm holds
  the last row's angles afterwards, velocity and acceleration 0), angle and
  velocity continuous, and the three columns consistent (central differences
  of the angle match the velocity, of the velocity the acceleration).
* Both files are written atomically, the sidecar first and the CSV last, so a
  CSV that exists is complete and has its sidecar. The sidecar records the
  CSV's SHA-256; :func:`read_trajectory_csv` refuses a pair that disagrees
  (e.g. a sidecar left from another run).
* Reads are bounded: a CSV above :data:`MAX_TRAJECTORY_BYTES` or
  :data:`MAX_TRAJECTORY_ROWS`, or a sidecar above :data:`MAX_SIDECAR_BYTES`, is
  refused before it is parsed (``_numeric_csv``), naming the file and the bound.
* Rows are numbered from 1 for the first data row (the file line is row + 1).
"""

from __future__ import annotations

import hashlib
import io
import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import is_number
from ..errors import TrajectoryError
from ._atomic import atomic_path
from ._numeric_csv import count_rows, parse_rows, read_capped, split_header
from ._trajectory_checks import RATE_RTOL, JointLimits, check_trajectory

_F64 = NDArray[np.float64]

COLUMNS: tuple[str, ...] = (
    "t_s",
    "theta_s_rad",
    "theta_e_rad",
    "theta_w_rad",
    "omega_s_rad_s",
    "omega_e_rad_s",
    "omega_w_rad_s",
    "alpha_s_rad_s2",
    "alpha_e_rad_s2",
    "alpha_w_rad_s2",
)
UNITS: dict[str, str] = dict(
    zip(COLUMNS, ["s"] + ["rad"] * 3 + ["rad/s"] * 3 + ["rad/s^2"] * 3, strict=True)
)

AngleConvention = Literal["link", "joint"]
ANGLE_CONVENTIONS: tuple[str, ...] = ("link", "joint")
#: The convention a file holds, from the ``arm.angle_reading`` it was made with.
CONVENTION_OF_READING: dict[str, AngleConvention] = {"absolute": "link", "relative": "joint"}
#: What each convention means (the sidecar and the robot files repeat it).
CONVENTION_MEANS: dict[str, str] = {
    "link": (
        "absolute link angles: upper arm, forearm and hand, each from the horizontal +x, "
        "counter-clockwise positive"
    ),
    "joint": (
        "relative joint angles: shoulder (upper arm from the horizontal +x), elbow (forearm "
        "from the upper arm), wrist (hand from the forearm), counter-clockwise positive"
    ),
}

#: Most data rows of a trajectory file: 200 s at 1 kHz, 87 times the 2.3 s of the
#: longest file the package writes (the robust design's T = 3 damped periods).
#: Our choice: a file at the bound reads in 0.3 s and 0.15 GB (benchmarks/bench_trajectory_read.py;
#: an unbounded read of 1,000,000 rows took 6.5 s and 1.5 GB on the same machine).
MAX_TRAJECTORY_ROWS = 200_000
#: Largest trajectory CSV [bytes]: 200,000 rows of 10 fields of up to 24 characters
#: (``%.17g``) and more, so the row bound is the one that bites on a real file.
MAX_TRAJECTORY_BYTES = 64 * 2**20
#: Largest sidecar [bytes] (the package's are ~25 kB with every iteration's record).
MAX_SIDECAR_BYTES = 4 * 2**20
#: Shortest commanded trajectory (a base for ``flycast shape --trajectory``, the source of
#: ``flycast export-trajectory``) [s]. Heuristic: an eighth of the paper's 0.8 s cast; a
#: file of a few rows is a stub or a fragment, not a cast.
MIN_COMMANDED_S = 0.1


class TrajectoryFile(NamedTuple):
    """A trajectory file as read: the table, the sidecar, and what the file states.

    A named tuple, so that ``t, q, qd, qdd, sidecar = read_trajectory_csv(path)``
    unpacks as it always has; the statements are properties read from the
    sidecar (checked when the file was read).

    Attributes
    ----------
    t : ndarray, shape (N,)
        Times [s], strictly increasing.
    q, qd, qdd : ndarray, shape (N, 3)
        Angles [rad], rates [rad/s], accelerations [rad/s²] (shoulder, elbow, wrist).
    sidecar : dict
        The JSON sidecar, or ``{}`` if there is none.
    """

    t: _F64
    q: _F64
    qd: _F64
    qdd: _F64
    sidecar: dict[str, Any]

    @property
    def angle_convention(self) -> AngleConvention | None:
        """``link`` or ``joint`` as the sidecar states it; None if it states none."""
        return _stated_convention(self.sidecar)

    @property
    def controller_rate_hz(self) -> float | None:
        """The sample rate the sidecar states [Hz]; None if it states none."""
        rates = _stated_rates(self.sidecar)
        return next(iter(rates.values()), None)

    @property
    def units(self) -> dict[str, str]:
        """Unit of each column (:data:`UNITS`; a sidecar may only repeat them)."""
        return dict(UNITS)


def write_trajectory_csv(
    path: str | Path,
    t: ArrayLike,
    q: ArrayLike,
    qd: ArrayLike,
    qdd: ArrayLike,
    sidecar: Mapping[str, Any],
    limits: JointLimits | None = None,
    *,
    angle_convention: AngleConvention | None = None,
    start: tuple[ArrayLike, ArrayLike, ArrayLike] | None = None,
) -> Path:
    """Check a joint trajectory and write it as CSV plus JSON sidecar, atomically.

    Parameters
    ----------
    path : str or Path
        The CSV file; the sidecar is ``path.with_suffix(".json")``.
    t, q, qd, qdd : array_like
        As in :func:`check_trajectory` [s, rad, rad/s, rad/s²].
    sidecar : mapping
        JSON-able provenance (source, identified parameters, shaping
        parameters, iteration, version, config hash ...). A key
        ``controller_rate_hz`` sets the expected rate when ``limits`` is None
        (and must equal the limits' rate otherwise); a key ``angle_reading``
        (the ``arm.angle_reading`` the file was made with) gives the
        convention when ``angle_convention`` is None, and must agree with it
        otherwise.
    limits : JointLimits, optional
        Joint limits and controller rate to enforce.
    angle_convention : {"link", "joint"}, optional
        What the angle columns are (:data:`CONVENTION_MEANS`); stated in the
        sidecar. Default: from the sidecar's ``angle_reading``; one of the two
        is required.
    start : tuple of 3 array_like, optional
        The state the robot starts in (:func:`check_trajectory`); default:
        the first row must be at rest.

    Returns
    -------
    Path
        The CSV written.

    Raises
    ------
    TrajectoryError
        The trajectory fails a check (the message names the row, time, joint
        and value), has more than :data:`MAX_TRAJECTORY_ROWS` rows, the
        sidecar contradicts the convention or the rate, or is not JSON-able;
        nothing is written.

    Notes
    -----
    The checks run on the values as written (rounded to ``%.9g``), so a file
    this writes passes ``flycast check-trajectory`` with the same limits.
    """
    p = Path(path)
    if p.suffix.lower() == ".json":
        raise TrajectoryError(f"{p}: a trajectory CSV may not end in .json (the sidecar's name)")
    reading = sidecar.get("angle_reading")
    if angle_convention is None and isinstance(reading, str):
        angle_convention = CONVENTION_OF_READING.get(reading)
    if angle_convention is None or angle_convention not in ANGLE_CONVENTIONS:
        raise TrajectoryError(
            f"{p}: the file must state its angle convention: angle_convention must be one of "
            f"{', '.join(ANGLE_CONVENTIONS)} (or the sidecar's angle_reading one of "
            f"{', '.join(CONVENTION_OF_READING)}), got {angle_convention!r} and {reading!r}; "
            "nothing written"
        )
    if reading is not None and (
        not isinstance(reading, str) or CONVENTION_OF_READING.get(reading) != angle_convention
    ):
        raise TrajectoryError(
            f"{p}: the sidecar's angle_reading {reading!r} contradicts angle_convention "
            f"{angle_convention!r}; nothing written"
        )
    side_rate = sidecar.get("controller_rate_hz")
    rate = limits.controller_rate_hz if limits is not None else side_rate
    if limits is not None and side_rate is not None and side_rate != rate:
        raise TrajectoryError(
            f"{p}: the sidecar's controller_rate_hz {side_rate!r} contradicts the limits' "
            f"{rate:g} Hz; nothing written"
        )
    tt = np.asarray(t, dtype=float)
    if tt.ndim == 1 and tt.size > MAX_TRAJECTORY_ROWS:
        raise TrajectoryError(
            f"{p}: {tt.size} rows, above the bound of {MAX_TRAJECTORY_ROWS} rows "
            "(MAX_TRAJECTORY_ROWS) that every reader enforces; nothing written"
        )
    q_, qd_, qdd_ = (np.asarray(a, dtype=float) for a in (q, qd, qdd))
    shapes_ok = tt.ndim == 1 and all(a.shape == (tt.size, 3) for a in (q_, qd_, qdd_))
    problems = [] if shapes_ok else check_trajectory(tt, q_, qd_, qdd_, limits, rate)
    if not problems:
        table = np.column_stack([tt, q_, qd_, qdd_])
        buf = io.StringIO()
        buf.write(",".join(COLUMNS) + "\n")
        row_fmt = ",".join(["%.9g"] * len(COLUMNS)) + "\n"
        for row in table:
            buf.write(row_fmt % tuple(row))
        data = buf.getvalue().encode("utf-8")
        # Check what the file will hold (the %.9g values), exactly as
        # check-trajectory will read it back.
        back = np.loadtxt(io.StringIO(buf.getvalue()), delimiter=",", skiprows=1, ndmin=2)
        problems = check_trajectory(
            back[:, 0], back[:, 1:4], back[:, 4:7], back[:, 7:10], limits, rate, start=start
        )
    if problems:
        more = f" (and {len(problems) - 1} more problems)" if len(problems) > 1 else ""
        raise TrajectoryError(f"{p}: trajectory refused, nothing written: {problems[0]}{more}")
    meta = dict(sidecar)
    meta["trajectory"] = {
        "file": p.name,
        "columns": list(COLUMNS),
        "units": {c: UNITS[c] for c in COLUMNS},
        "angle_convention": angle_convention,
        "angle_convention_means": CONVENTION_MEANS[angle_convention],
        "n_rows": int(tt.size),
        "t_start_s": float(tt[0]),
        "t_end_s": float(tt[-1]),
        "controller_rate_hz": None if rate is None else float(rate),
        "limits": None if limits is None else limits.to_dict(),
        "first_row": _row_state(back[0]),
        "last_row": _row_state(back[-1]),
        "checks": "passed",
        "checked": (
            "finite; time step; angle, velocity, acceleration and jerk limits; first and last "
            "rows at rest; continuity; central differences match the velocity and acceleration"
        ),
        "csv_sha256": hashlib.sha256(data).hexdigest(),
    }
    try:
        text = json.dumps(meta, indent=2, sort_keys=True, allow_nan=False) + "\n"
    except (TypeError, ValueError) as exc:
        raise TrajectoryError(f"{p}: sidecar is not JSON-able ({exc}); nothing written") from None
    # Sidecar renamed first (inner block), the CSV last: a present CSV is complete.
    with atomic_path(p) as tmp_csv:
        tmp_csv.write_bytes(data)
        with atomic_path(p.with_suffix(".json")) as tmp_json:
            tmp_json.write_text(text, encoding="utf-8")
    return p


def _row_state(row: _F64) -> dict[str, list[float]]:
    """One written row's velocity and acceleration in degrees (the sidecar's end states)."""
    return {
        "velocity_deg_s": [float(v) for v in np.rad2deg(row[4:7])],
        "acceleration_deg_s2": [float(v) for v in np.rad2deg(row[7:10])],
    }


def read_trajectory_csv(path: str | Path) -> TrajectoryFile:
    """Read a trajectory CSV and its sidecar, bounded, and check what the sidecar states.

    Parameters
    ----------
    path : str or Path
        The CSV; columns :data:`COLUMNS` in any order (others are ignored).

    Returns
    -------
    TrajectoryFile
        ``(t, q, qd, qdd, sidecar)``: t [s] shape (N,); q, qd, qdd [rad],
        [rad/s], [rad/s²] shape (N, 3); the sidecar ({} if none), with the
        stated ``angle_convention`` and ``controller_rate_hz`` as properties.

    Raises
    ------
    TrajectoryError
        The file is not a regular file, is larger than :data:`MAX_TRAJECTORY_BYTES`
        or has more than :data:`MAX_TRAJECTORY_ROWS` data rows (refused before
        parsing); a missing or duplicated column, a row of the wrong length, a
        field that is not a finite number, time not strictly increasing; a
        sidecar that is too large, not a JSON object, describes another CSV
        (SHA-256), or states a convention, units or a rate the file contradicts
        (the time column not stepping at the stated rate). The message names
        the file (or the sidecar), the row, line and column.
    """
    p = Path(path)
    data = read_capped(p, "trajectory", MAX_TRAJECTORY_BYTES, "MAX_TRAJECTORY_BYTES")
    if data.startswith(b"# refused:"):
        # a step of the loop that was refused leaves this in place of a robot file
        line = data[: data.find(b"\n") if b"\n" in data else 200].decode("utf-8", "replace")
        raise TrajectoryError(f"{p}: not a robot file: {line[2:]:.300}")
    n_rows = count_rows(data) - 1
    if n_rows > MAX_TRAJECTORY_ROWS:
        raise TrajectoryError(
            f"{p}: {n_rows} data rows, above the bound of {MAX_TRAJECTORY_ROWS} rows "
            "(MAX_TRAJECTORY_ROWS); refused before parsing"
        )
    if not data.strip():
        raise TrajectoryError(f"{p}: empty file, expected the header {','.join(COLUMNS)}")
    header, body = split_header(data, str(p))
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise TrajectoryError(f"{p}: line 1: missing column(s) {', '.join(missing)}")
    dup = sorted({c for c in COLUMNS if header.count(c) > 1})
    if dup:
        raise TrajectoryError(f"{p}: line 1: duplicated column(s) {', '.join(dup)}")
    idx = [header.index(c) for c in COLUMNS]
    table = parse_rows(body, len(header), idx, COLUMNS, str(p))
    t = table[:, 0]
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        r = int(bad[0]) + 1
        raise TrajectoryError(
            f"{p}: row {r + 1} (line {r + 2}), column t_s: time {t[r]:.9g} s does not "
            f"increase (previous row {t[r - 1]:.9g} s)"
        )
    sidecar = _read_sidecar(p, data)
    _check_statements(p, t, sidecar)
    return TrajectoryFile(t, table[:, 1:4], table[:, 4:7], table[:, 7:10], sidecar)


def _read_sidecar(p: Path, data: bytes) -> dict[str, Any]:
    side = p.with_suffix(".json")
    if not side.exists():
        return {}
    raw = read_capped(side, "sidecar", MAX_SIDECAR_BYTES, "MAX_SIDECAR_BYTES")
    try:
        meta = json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise TrajectoryError(f"{side}: sidecar is not UTF-8 text (byte {exc.start + 1})") from None
    except json.JSONDecodeError as exc:
        raise TrajectoryError(
            f"{side}: line {exc.lineno}, column {exc.colno}: sidecar is not JSON ({exc.msg})"
        ) from None
    except RecursionError:
        raise TrajectoryError(f"{side}: sidecar is nested too deeply to be read") from None
    if not isinstance(meta, dict):
        raise TrajectoryError(f"{side}: sidecar must be a JSON object")
    block = meta.get("trajectory")
    if block is not None and not isinstance(block, dict):
        raise TrajectoryError(
            f"{side}: sidecar key trajectory must be an object, got {type(block).__name__}"
        )
    want = (block or {}).get("csv_sha256")
    if want is not None and want != hashlib.sha256(data).hexdigest():
        raise TrajectoryError(
            f"{side}: sidecar describes a different CSV (sha256 mismatch with {p.name}); "
            "re-create the pair"
        )
    return meta


def _stated_convention(side: Mapping[str, Any]) -> AngleConvention | None:
    """The convention the sidecar states (trajectory.angle_convention, else angle_reading)."""
    block = side.get("trajectory")
    conv = block.get("angle_convention") if isinstance(block, Mapping) else None
    if conv in ANGLE_CONVENTIONS:
        return conv  # type: ignore[no-any-return]
    reading = side.get("angle_reading")
    return CONVENTION_OF_READING.get(reading) if isinstance(reading, str) else None


def _stated_rates(side: Mapping[str, Any]) -> dict[str, Any]:
    """{sidecar key: value} of every non-null controller rate the sidecar states."""
    block = side.get("trajectory")
    out = {"controller_rate_hz": side.get("controller_rate_hz")}
    if isinstance(block, Mapping):
        out["trajectory.controller_rate_hz"] = block.get("controller_rate_hz")
    return {k: v for k, v in out.items() if v is not None}


def _check_statements(p: Path, t: _F64, side: Mapping[str, Any]) -> None:
    """Refuse a sidecar whose convention, units or rate are unknown, contradictory or untrue."""
    where = p.with_suffix(".json")
    block = side.get("trajectory")
    block = block if isinstance(block, Mapping) else {}
    conv = block.get("angle_convention")
    if conv is not None and conv not in ANGLE_CONVENTIONS:
        raise TrajectoryError(
            f"{where}: trajectory.angle_convention must be one of {', '.join(ANGLE_CONVENTIONS)}, "
            f"got {conv!r:.60}"
        )
    reading = side.get("angle_reading")
    if reading is not None and not (isinstance(reading, str) and reading in CONVENTION_OF_READING):
        raise TrajectoryError(
            f"{where}: angle_reading must be one of {', '.join(CONVENTION_OF_READING)}, "
            f"got {reading!r:.60}"
        )
    if conv is not None and reading is not None and CONVENTION_OF_READING[reading] != conv:
        raise TrajectoryError(
            f"{where}: angle_reading {reading!r} ({CONVENTION_OF_READING[reading]} angles) "
            f"contradicts trajectory.angle_convention {conv!r}"
        )
    units = block.get("units")
    if units is not None:
        if not isinstance(units, Mapping):
            raise TrajectoryError(f"{where}: trajectory.units must be an object, got {units!r:.60}")
        for col, unit in units.items():
            if col in UNITS and unit != UNITS[col]:
                raise TrajectoryError(
                    f"{where}: trajectory.units states {col} in {unit!r:.30}; the column is in "
                    f"{UNITS[col]}"
                )
    rates = _stated_rates(side)
    for key, v in rates.items():
        if not (is_number(v) and math.isfinite(v) and v > 0):
            raise TrajectoryError(f"{where}: {key} must be a rate > 0 [Hz], got {v!r:.60}")
    if len(set(rates.values())) > 1:
        (k1, v1), (k2, v2) = rates.items()
        raise TrajectoryError(f"{where}: {k1} {v1:g} Hz contradicts {k2} {v2:g} Hz")
    if rates and t.size > 1:
        rate = float(next(iter(rates.values())))
        h0 = 1.0 / rate
        dt = np.diff(t)
        bad = np.flatnonzero(np.abs(dt - h0) > RATE_RTOL * h0)
        if bad.size:
            r = int(bad[0]) + 1  # 0-based row of the step's end
            raise TrajectoryError(
                f"{p}: row {r + 1} (line {r + 2}), column t_s: time step {dt[r - 1]:.6g} s, but "
                f"the sidecar states {rate:g} Hz (a step of {h0:.6g} s)"
                + (f" (and {bad.size - 1} more steps)" if bad.size > 1 else "")
            )


def require_stated_format(
    traj: TrajectoryFile,
    path: str | Path,
    *,
    rate_hz: float,
    angle_convention: AngleConvention,
    rate_key: str = "limits.controller_rate_hz",
    convention_key: str = "arm.angle_reading",
) -> None:
    """Refuse a file that states another rate or angle convention than the configuration's.

    Parameters
    ----------
    traj : TrajectoryFile
        A file as :func:`read_trajectory_csv` returns it.
    path : str or Path
        The file, for the message.
    rate_hz : float
        The configured controller rate [Hz] (``limits.controller_rate_hz``).
    angle_convention : {"link", "joint"}
        The configured convention (``CONVENTION_OF_READING[arm.angle_reading]``):
        the one the joint limits and the simulator read angles in.
    rate_key, convention_key : str
        The config keys named in the messages.

    Raises
    ------
    TrajectoryError
        The stated rate differs from ``rate_hz`` (both numbers in the
        message), or the stated convention from ``angle_convention``. A file
        that states neither passes (its time column is checked against the
        configured rate by :func:`check_trajectory`).
    """
    stated = traj.controller_rate_hz
    if stated is not None and abs(stated - rate_hz) > 1e-9 * rate_hz:
        raise TrajectoryError(
            f"{path}: the sidecar states controller_rate_hz {stated:g} Hz, the config's "
            f"{rate_key} is {rate_hz:g} Hz: the file is refused (re-create it at "
            f"{rate_hz:g} Hz, or configure {rate_key}: {stated:g})"
        )
    conv = traj.angle_convention
    if conv is not None and conv != angle_convention:
        raise TrajectoryError(
            f"{path}: the file holds {conv} angles ({CONVENTION_MEANS[conv]}), but the config's "
            f"{convention_key} reads {angle_convention} angles: the joint limits and the "
            "simulator would misread it"
        )


def read_commanded_trajectory(
    path: str | Path, limits: JointLimits, angle_convention: AngleConvention
) -> TrajectoryFile:
    """Read a trajectory the robot is commanded with, refusing one that is not a whole cast.

    For the base trajectory of ``flycast shape --trajectory`` and the source
    of ``flycast export-trajectory``: the file is read (:func:`read_trajectory_csv`),
    must state the configured rate and convention if it states any
    (:func:`require_stated_format`), last at least :data:`MIN_COMMANDED_S`,
    and pass :func:`check_trajectory` with the configured limits at the
    configured rate, first and last rows at rest.

    Parameters
    ----------
    path : str or Path
        The trajectory CSV.
    limits : JointLimits
        Joint limits and controller rate (in ``angle_convention``).
    angle_convention : {"link", "joint"}
        The configured convention.

    Returns
    -------
    TrajectoryFile

    Raises
    ------
    TrajectoryError
        Any of the above; the message names the file, the row and the value
        (e.g. ``row 1 (t = 0 s): shoulder velocity 53 deg/s at the first row,
        not at rest``).
    """
    traj = read_trajectory_csv(path)
    rate = limits.controller_rate_hz
    require_stated_format(traj, path, rate_hz=rate, angle_convention=angle_convention)
    t = traj.t
    span = float(t[-1] - t[0])
    if span < MIN_COMMANDED_S * (1 - 1e-9):
        need = math.ceil(MIN_COMMANDED_S * rate - 1e-9) + 1
        raise TrajectoryError(
            f"{path}: {t.size} rows ({span:.6g} s, last row {t.size} at t = {t[-1]:.6g} s): a "
            f"commanded cast lasts at least {MIN_COMMANDED_S:g} s ({need} rows at {rate:g} Hz)"
        )
    problems = check_trajectory(t, traj.q, traj.qd, traj.qdd, limits, rate)
    if problems:
        more = f" (and {len(problems) - 1} more problems)" if len(problems) > 1 else ""
        raise TrajectoryError(
            f"{path}: not a commanded cast (rest to rest, within the limits): {problems[0]}{more}"
        )
    return traj
