"""Robot joint-trajectory files: a CSV table plus a JSON sidecar (canonical format).

A trajectory is written as ``NAME.csv`` with the header :data:`COLUMNS` and
one row per controller sample, and ``NAME.json`` beside it (the sidecar:
provenance given by the caller, plus a ``trajectory`` block this module adds).

Columns (SI, the arm's configured angle reading; floats as ``%.9g``):

* ``t_s`` [s], strictly increasing at the controller rate;
* ``theta_s_rad``, ``theta_e_rad``, ``theta_w_rad`` [rad]: shoulder, elbow, wrist;
* ``omega_s_rad_s`` ... [rad/s]; ``alpha_s_rad_s2`` ... [rad/s²].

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
* Rows are numbered from 1 for the first data row (the file line is row + 1).
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import TrajectoryError
from ._atomic import atomic_path
from ._trajectory_checks import JointLimits, check_trajectory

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


def write_trajectory_csv(
    path: str | Path,
    t: ArrayLike,
    q: ArrayLike,
    qd: ArrayLike,
    qdd: ArrayLike,
    sidecar: Mapping[str, Any],
    limits: JointLimits | None = None,
    *,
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
        ``controller_rate_hz`` sets the expected rate when ``limits`` is None.
    limits : JointLimits, optional
        Joint limits and controller rate to enforce.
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
        and value) or the sidecar is not JSON-able; nothing is written.

    Notes
    -----
    The checks run on the values as written (rounded to ``%.9g``), so a file
    this writes passes ``flycast check-trajectory`` with the same limits.
    """
    p = Path(path)
    if p.suffix.lower() == ".json":
        raise TrajectoryError(f"{p}: a trajectory CSV may not end in .json (the sidecar's name)")
    rate = limits.controller_rate_hz if limits is not None else sidecar.get("controller_rate_hz")
    tt = np.asarray(t, dtype=float)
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


def read_trajectory_csv(path: str | Path) -> tuple[_F64, _F64, _F64, _F64, dict[str, Any]]:
    """Read a trajectory CSV and its sidecar.

    Parameters
    ----------
    path : str or Path
        The CSV; columns :data:`COLUMNS` in any order (others are ignored).

    Returns
    -------
    t : ndarray, shape (N,)  [s]
    q, qd, qdd : ndarray, shape (N, 3)  [rad], [rad/s], [rad/s²]
    sidecar : dict
        The JSON sidecar, or ``{}`` if there is none.

    Raises
    ------
    TrajectoryError
        Unreadable file, missing column, a field that is not a finite number,
        time not strictly increasing, or a sidecar that is not JSON or does not
        match the CSV; the message names the file, row and column.
    """
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise TrajectoryError(f"{p}: cannot read trajectory: {exc.strerror}") from None
    if data.startswith(b"# refused:"):
        # a step of the loop that was refused leaves this in place of a robot file
        line = data.decode("utf-8", errors="replace").splitlines()[0]
        raise TrajectoryError(f"{p}: not a robot file: {line[2:]}")
    rows = list(csv.reader(io.StringIO(data.decode("utf-8", errors="replace"))))
    while rows and not rows[-1]:
        rows.pop()
    if not rows:
        raise TrajectoryError(f"{p}: empty file, expected the header {','.join(COLUMNS)}")
    header = [h.strip() for h in rows[0]]
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise TrajectoryError(f"{p}: line 1: missing column(s) {', '.join(missing)}")
    dup = sorted({c for c in COLUMNS if header.count(c) > 1})
    if dup:
        raise TrajectoryError(f"{p}: line 1: duplicated column(s) {', '.join(dup)}")
    idx = [header.index(c) for c in COLUMNS]
    body = rows[1:]
    if not body:
        raise TrajectoryError(f"{p}: no data rows after the header")
    table = np.empty((len(body), len(COLUMNS)))
    for r, fields in enumerate(body):
        if len(fields) != len(header):
            raise TrajectoryError(
                f"{p}: row {r + 1} (line {r + 2}): {len(fields)} fields, "
                f"the header has {len(header)}"
            )
        for c, i in enumerate(idx):
            try:
                v = float(fields[i])
            except ValueError:
                raise TrajectoryError(
                    f"{p}: row {r + 1} (line {r + 2}), column {COLUMNS[c]}: "
                    f"not a number: {fields[i]!r:.40}"
                ) from None
            if not math.isfinite(v):
                raise TrajectoryError(
                    f"{p}: row {r + 1} (line {r + 2}), column {COLUMNS[c]}: not finite: {v!r}"
                )
            table[r, c] = v
    t = table[:, 0]
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        r = int(bad[0]) + 1
        raise TrajectoryError(
            f"{p}: row {r + 1} (line {r + 2}), column t_s: time {t[r]:.9g} s does not "
            f"increase (previous row {t[r - 1]:.9g} s)"
        )
    sidecar = _read_sidecar(p, data)
    return t, table[:, 1:4], table[:, 4:7], table[:, 7:10], sidecar


def _read_sidecar(p: Path, data: bytes) -> dict[str, Any]:
    side = p.with_suffix(".json")
    if not side.exists():
        return {}
    try:
        meta = json.loads(side.read_text(encoding="utf-8"))
    except OSError as exc:
        raise TrajectoryError(f"{side}: cannot read sidecar: {exc.strerror}") from None
    except json.JSONDecodeError as exc:
        raise TrajectoryError(
            f"{side}: line {exc.lineno}, column {exc.colno}: sidecar is not JSON ({exc.msg})"
        ) from None
    if not isinstance(meta, dict):
        raise TrajectoryError(f"{side}: sidecar must be a JSON object")
    want = (meta.get("trajectory") or {}).get("csv_sha256")
    if want is not None and want != hashlib.sha256(data).hexdigest():
        raise TrajectoryError(
            f"{side}: sidecar describes a different CSV (sha256 mismatch with {p.name}); "
            "re-create the pair"
        )
    return meta
