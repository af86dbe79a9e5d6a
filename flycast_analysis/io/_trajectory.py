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
* Nothing is written unless :func:`check_trajectory` finds no problem: time
  strictly increasing at the stated rate, all values finite, angle and
  velocity continuous (no step larger than the acceleration limit allows over
  one sample) and every joint limit respected.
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
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ConfigError, TrajectoryError
from ._atomic import atomic_path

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
JOINTS: tuple[str, ...] = ("shoulder", "elbow", "wrist")
_LIMIT_KEYS = ("angle_min_deg", "angle_max_deg", "velocity_max_deg_s", "acceleration_max_deg_s2")
#: Relative tolerance on the sample interval (heuristic: timing well below any
#: controller's jitter, above %.9g round-off of the time column).
RATE_RTOL = 1e-4
#: Slack of the continuity checks for %.9g round-off [rad, rad/s] (heuristic).
_ABS_SLACK = 1e-7


@dataclass(frozen=True)
class JointLimits:
    """Per-joint limits (shoulder, elbow, wrist) a robot trajectory must respect.

    Attributes
    ----------
    angle_min_rad, angle_max_rad : ndarray, shape (3,)
        Angle range [rad].
    velocity_max_rad_s : ndarray, shape (3,)
        Largest |velocity| [rad/s].
    acceleration_max_rad_s2 : ndarray, shape (3,)
        Largest |acceleration| [rad/s²].
    controller_rate_hz : float
        Sample rate of the trajectory [Hz].
    """

    angle_min_rad: _F64
    angle_max_rad: _F64
    velocity_max_rad_s: _F64
    acceleration_max_rad_s2: _F64
    controller_rate_hz: float = 1000.0

    @classmethod
    def from_config(cls, section: Mapping[str, Any], key: str = "limits") -> JointLimits:
        """Build from the ``limits`` config section (degrees there, radians here).

        Raises ConfigError naming the dotted key for a missing, non-numeric or
        inconsistent value (min >= max, a non-positive maximum or rate).
        """
        vals: dict[str, list[float]] = {k: [] for k in _LIMIT_KEYS}
        for joint in JOINTS:
            entry = section.get(joint)
            if not isinstance(entry, Mapping):
                raise ConfigError(f"{key}.{joint} must be a mapping of {', '.join(_LIMIT_KEYS)}")
            for k in _LIMIT_KEYS:
                v = entry.get(k)
                if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                    raise ConfigError(f"{key}.{joint}.{k} must be a finite number, got {v!r}")
                if k != "angle_min_deg" and k != "angle_max_deg" and v <= 0:
                    raise ConfigError(f"{key}.{joint}.{k} must be > 0, got {v!r}")
                vals[k].append(float(v))
            if entry["angle_min_deg"] >= entry["angle_max_deg"]:
                raise ConfigError(
                    f"{key}.{joint}: angle_min_deg {entry['angle_min_deg']!r} must be below "
                    f"angle_max_deg {entry['angle_max_deg']!r}"
                )
        rate = section.get("controller_rate_hz")
        if isinstance(rate, bool) or not isinstance(rate, int | float) or not rate > 0:
            raise ConfigError(f"{key}.controller_rate_hz must be a number > 0, got {rate!r}")
        d = {k: np.deg2rad(np.array(v)) for k, v in vals.items()}
        return cls(
            d["angle_min_deg"], d["angle_max_deg"], d["velocity_max_deg_s"],
            d["acceleration_max_deg_s2"], float(rate),
        )  # fmt: skip

    def to_dict(self) -> dict[str, Any]:
        """The limits in the config's layout and units (degrees)."""
        out: dict[str, Any] = {"controller_rate_hz": self.controller_rate_hz}
        for j, joint in enumerate(JOINTS):
            out[joint] = {
                "angle_min_deg": float(np.rad2deg(self.angle_min_rad[j])),
                "angle_max_deg": float(np.rad2deg(self.angle_max_rad[j])),
                "velocity_max_deg_s": float(np.rad2deg(self.velocity_max_rad_s[j])),
                "acceleration_max_deg_s2": float(np.rad2deg(self.acceleration_max_rad_s2[j])),
            }
        return out


def check_trajectory(
    t: ArrayLike,
    q: ArrayLike,
    qd: ArrayLike,
    qdd: ArrayLike,
    limits: JointLimits | None = None,
    rate_hz: float | None = None,
    *,
    max_problems: int = 20,
) -> list[str]:
    """List what is wrong with a joint trajectory (empty if it may be sent to the robot).

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times [s].
    q, qd, qdd : array_like, shape (N, 3)
        Angles [rad], velocities [rad/s], accelerations [rad/s²]; columns
        shoulder, elbow, wrist.
    limits : JointLimits, optional
        Joint limits; without them only time, finiteness and continuity are
        checked, continuity against each joint's own max |qdd| (heuristic).
    rate_hz : float, optional
        Expected sample rate [Hz]: the step must be 1/rate_hz within RATE_RTOL.
    max_problems : int
        Stop after this many problems.

    Returns
    -------
    list of str
        One line per problem, naming the (1-based data) row, time, joint and value.

    Notes
    -----
    Continuity, with a the acceleration bound and h the step: a C^1
    trajectory with |q''| <= a has |qd_{k+1} - qd_k| <= a h, and the
    trapezoid rule on qd misses the angle step by at most a h^2 / 4; a larger
    difference is a jump the robot cannot follow.
    """
    tt = np.asarray(t, dtype=float)
    arrs = {n: np.asarray(a, dtype=float) for n, a in (("angle", q), ("velocity", qd),
                                                      ("acceleration", qdd))}  # fmt: skip
    if tt.ndim != 1 or tt.size < 2:
        return [f"time must be a 1-D array of at least 2 samples, got shape {tt.shape}"]
    for name, a in arrs.items():
        if a.shape != (tt.size, 3):
            return [f"{name} must have shape ({tt.size}, 3), got {a.shape}"]
    out: list[str] = []

    def at(k: int) -> str:
        return f"row {k + 1} (t = {tt[k]:.6g} s)"

    if not np.all(np.isfinite(tt)):
        k = int(np.flatnonzero(~np.isfinite(tt))[0])
        return [f"row {k + 1}: time is {float(tt[k])!r}"]
    for name, a in arrs.items():
        for j, joint in enumerate(JOINTS):
            bad = np.flatnonzero(~np.isfinite(a[:, j]))
            if bad.size:
                out.append(f"{at(int(bad[0]))}: {joint} {name} is {float(a[bad[0], j])!r}")
    if out:
        return out[:max_problems]
    dt = np.diff(tt)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        k = int(bad[0]) + 1
        return [f"{at(k)}: time does not increase (previous row t = {tt[k - 1]:.6g} s)"]
    if rate_hz is not None:
        h0 = 1.0 / rate_hz
        bad = np.flatnonzero(np.abs(dt - h0) > RATE_RTOL * h0)
        if bad.size:
            k = int(bad[0]) + 1
            out.append(
                f"{at(k)}: time step {dt[k - 1]:.6g} s, expected {h0:.6g} s ({rate_hz:g} Hz)"
                + (f" (and {bad.size - 1} more steps)" if bad.size > 1 else "")
            )
    q_, qd_, qdd_ = arrs["angle"], arrs["velocity"], arrs["acceleration"]
    if limits is not None:
        checks = (
            ("angle", q_, limits.angle_min_rad, limits.angle_max_rad, "deg"),
            ("velocity", np.abs(qd_), None, limits.velocity_max_rad_s, "deg/s"),
            ("acceleration", np.abs(qdd_), None, limits.acceleration_max_rad_s2, "deg/s^2"),
        )
        for name, a, lo, hi, unit in checks:
            for j, joint in enumerate(JOINTS):
                for side, mask in (("below", None if lo is None else a[:, j] < lo[j]),
                                   ("above", a[:, j] > hi[j])):  # fmt: skip
                    if mask is None or not mask.any():
                        continue
                    rows = np.flatnonzero(mask)
                    k = int(rows[0])
                    raw = arrs[name][k, j]
                    bound = (lo if side == "below" else hi)[j]  # type: ignore[index]
                    more = f" (and {rows.size - 1} more rows)" if rows.size > 1 else ""
                    # Velocity and acceleration limits bound the magnitude: say +-.
                    pm = "" if name == "angle" else "+-"
                    where = f"{side} the limit" if name == "angle" else "beyond the limit"
                    out.append(
                        f"{at(k)}: {joint} {name} {np.rad2deg(raw):.6g} {unit} is {where} "
                        f"{pm}{np.rad2deg(bound):.6g} {unit}{more}"
                    )
        a_max = limits.acceleration_max_rad_s2
    else:
        a_max = np.abs(qdd_).max(axis=0)
    tol_v = a_max[None, :] * dt[:, None] * (1 + 1e-6) + _ABS_SLACK * (1 + np.abs(qd_[1:]))
    dq_err = np.abs(np.diff(q_, axis=0) - dt[:, None] * (qd_[1:] + qd_[:-1]) / 2)
    tol_q = a_max[None, :] * dt[:, None] ** 2 / 4 * (1 + 1e-6) + _ABS_SLACK * (1 + np.abs(q_[1:]))
    for j, joint in enumerate(JOINTS):
        jump_v = np.flatnonzero(np.abs(np.diff(qd_[:, j])) > tol_v[:, j])
        if jump_v.size:
            k = int(jump_v[0]) + 1
            out.append(
                f"{at(k)}: {joint} velocity jumps by {np.rad2deg(qd_[k, j] - qd_[k - 1, j]):.6g} "
                f"deg/s in one step (the acceleration bound allows "
                f"{np.rad2deg(a_max[j] * dt[k - 1]):.6g})"
            )
        jump_q = np.flatnonzero(dq_err[:, j] > tol_q[:, j])
        if jump_q.size:
            k = int(jump_q[0]) + 1
            out.append(
                f"{at(k)}: {joint} angle jumps by {np.rad2deg(q_[k, j] - q_[k - 1, j]):.6g} deg "
                f"({np.rad2deg(dq_err[k - 1, j]):.3g} deg more than its velocity explains)"
            )
    return out[:max_problems]


def write_trajectory_csv(
    path: str | Path,
    t: ArrayLike,
    q: ArrayLike,
    qd: ArrayLike,
    qdd: ArrayLike,
    sidecar: Mapping[str, Any],
    limits: JointLimits | None = None,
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

    Returns
    -------
    Path
        The CSV written.

    Raises
    ------
    TrajectoryError
        The trajectory fails a check (the message names the row, time, joint
        and value) or the sidecar is not JSON-able; nothing is written.
    """
    p = Path(path)
    if p.suffix.lower() == ".json":
        raise TrajectoryError(f"{p}: a trajectory CSV may not end in .json (the sidecar's name)")
    rate = limits.controller_rate_hz if limits is not None else sidecar.get("controller_rate_hz")
    problems = check_trajectory(t, q, qd, qdd, limits, rate)
    if problems:
        more = f" (and {len(problems) - 1} more problems)" if len(problems) > 1 else ""
        raise TrajectoryError(f"{p}: trajectory refused, nothing written: {problems[0]}{more}")
    tt = np.asarray(t, dtype=float)
    table = np.column_stack(
        [tt, np.asarray(q, float), np.asarray(qd, float), np.asarray(qdd, float)]
    )
    buf = io.StringIO()
    buf.write(",".join(COLUMNS) + "\n")
    row_fmt = ",".join(["%.9g"] * len(COLUMNS)) + "\n"
    for row in table:
        buf.write(row_fmt % tuple(row))
    data = buf.getvalue().encode("utf-8")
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
        "checks": "passed",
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
