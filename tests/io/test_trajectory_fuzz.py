"""Property-based tests of the trajectory file readers on broken inputs.

Each test breaks a valid trajectory pair (CSV and JSON sidecar, written by
:func:`write_trajectory_csv`) or a valid robot file (CSV or ROS 2 YAML, written
by ``flycast export-trajectory``'s writer): truncation, junk and NaN cells,
non-monotonic time, wrong, missing and duplicated columns, enormous lines and
files, binary junk, edited sidecars (junk values, deleted keys, deep nesting,
contradicting rates and conventions). Every reader must return a well-formed
result or raise :class:`TrajectoryError` with one line naming the file (the CSV
or its sidecar); never another exception, and never longer than the hypothesis
deadline (2 s per example). The huge-file cases also bound the memory
(``tracemalloc``). ``flycast check-trajectory`` must end in exit code 0 or 1
with one-line messages.

Profiles (registered here, as tests/test_io_motive_fuzz.py does): ``trajectory-ci``
(default, about 2,800 examples, ~12 s) and ``trajectory-slow`` (20x more, for the
``slow``-marked variants).
"""

from __future__ import annotations

import atexit
import contextlib
import io
import json
import math
import re
import shutil
import tempfile
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flycast_analysis.cli import main
from flycast_analysis.errors import TrajectoryError
from flycast_analysis.io import (
    COLUMNS,
    MAX_TRAJECTORY_ROWS,
    JointLimits,
    RobotSettings,
    export_robot_trajectory,
    parse_robot_trajectory,
    read_trajectory_csv,
    render_robot_trajectory,
    write_trajectory_csv,
)
from flycast_analysis.io import _numeric_csv as numeric_csv
from flycast_analysis.sim import SampledTrajectory

settings.register_profile(
    "trajectory-ci",
    max_examples=200,
    deadline=2000,
    derandomize=True,  # CI runs are reproducible
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
settings.register_profile(
    "trajectory-slow",
    parent=settings.get_profile("trajectory-ci"),
    max_examples=4000,
    derandomize=False,
)
CI = settings.get_profile("trajectory-ci")
SLOW = settings.get_profile("trajectory-slow")

_TMP = Path(tempfile.mkdtemp(prefix="trajectory-fuzz-"))  # one pair, rewritten per example
atexit.register(shutil.rmtree, _TMP, True)
_JOINT = {"angle_min_deg": -90.0, "angle_max_deg": 270.0, "velocity_max_deg_s": 1080.0,
          "acceleration_max_deg_s2": 36000.0, "jerk_max_deg_s3": 1e6}  # fmt: skip
LIMITS = JointLimits.from_config({"controller_rate_hz": 1000, "shoulder": _JOINT, "elbow": _JOINT,
                                  "wrist": _JOINT})  # fmt: skip


def _valid_pair() -> tuple[bytes, str, SampledTrajectory]:
    """A 201-row rest-to-rest move at 1 kHz (link angles), its CSV bytes and sidecar text."""
    t = np.arange(201) / 1000.0
    u = (t / t[-1])[:, None]
    amp = np.array([0.05, 0.1, 0.2])
    q = np.array([0.1, 0.8, 1.2]) + amp * (10 * u**3 - 15 * u**4 + 6 * u**5)
    qd = amp * (30 * u**2 - 60 * u**3 + 30 * u**4) / t[-1]
    qdd = amp * (60 * u - 180 * u**2 + 120 * u**3) / t[-1] ** 2
    d = Path(tempfile.mkdtemp(dir=_TMP))
    p = write_trajectory_csv(
        d / "ref.csv",
        t,
        q,
        qd,
        qdd,
        {"angle_reading": "absolute", "controller_rate_hz": 1000.0, "iteration": 1},
        LIMITS,
        angle_convention="link",
    )
    return p.read_bytes(), p.with_suffix(".json").read_text(), SampledTrajectory(t, q, qd, qdd)


CSV, SIDECAR, SOURCE = _valid_pair()
# a short move (60 ms) from near home: ~100 points, so that a YAML example parses in ~15 ms
_T = np.arange(61) / 1000.0
_U = (_T / _T[-1])[:, None]
_A = np.array([0.005, 0.01, 0.02])
_SHORT = SampledTrajectory(
    _T,
    np.array([0.1, 0.8, 1.2]) + _A * (10 * _U**3 - 15 * _U**4 + 6 * _U**5),
    _A * (30 * _U**2 - 60 * _U**3 + 30 * _U**4) / _T[-1],
    _A * (60 * _U - 180 * _U**2 + 120 * _U**3) / _T[-1] ** 2,
)
_EXPORT = export_robot_trajectory(
    _SHORT,
    RobotSettings(home_rad=np.array([0.12, -0.68, 0.42]), move_to_start_s=0.02,
                  signs=np.array([1.0, -1.0, 1.0])),
    LIMITS,
    "link",
)  # fmt: skip
ROBOT = {
    fmt: render_robot_trajectory(_EXPORT, fmt, source="ref.csv").encode()  # type: ignore[arg-type]
    for fmt in ("csv", "ros2")
}
JUNK_CELLS = [
    "nan", "NaN", "inf", "-inf", "Infinity", "1e999", "-1e999", "1e-999", "0x1F", "1,5", "1.2.3",
    '"', '""', '"1"', "\x00", " ", "\t1", "1 ", "--1", "+", "e5", "True", "∞", "١", "9" * 400,
    "\r", "t_s", "", "1_0",
]  # fmt: skip
junk_cell = st.one_of(
    st.sampled_from(JUNK_CELLS),
    st.text(max_size=12),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(min_value=-(10**30), max_value=10**30).map(str),
)
json_scalar = st.one_of(
    st.none(), st.booleans(), st.integers(-(10**20), 10**20), st.floats(), st.text(max_size=8)
)


def _json_containers(inner: st.SearchStrategy) -> st.SearchStrategy:
    return st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4)


json_junk = st.recursive(json_scalar, _json_containers, max_leaves=12)
RATES = [50, 999.9, 1000, 1000.05, 1001, "1000", True]
YAML_ODDITIES = [
    "nan", ".nan", "-.inf", "1e400", "yes", "null", "~", "[]", "{}", "'1.0'", "1_0", "0x10", "-1",
    "1000000000", "2147483648", "&a", "*a", "!!str 1", "[1.0, 2.0]", "{sec: 1}",
]  # fmt: skip


def check(csv: bytes, sidecar: str | bytes | None = SIDECAR) -> None:
    """read_trajectory_csv returns a well-formed file or raises one line naming the file."""
    path = _TMP / "traj.csv"
    side = path.with_suffix(".json")
    path.write_bytes(csv)
    if sidecar is None:
        side.unlink(missing_ok=True)
    else:
        side.write_bytes(
            sidecar.encode("utf-8", "surrogatepass") if isinstance(sidecar, str) else sidecar
        )
    try:
        traj = read_trajectory_csv(path)
    except TrajectoryError as exc:
        msg = str(exc)
        assert msg.startswith((f"{path}: ", f"{side}: ")), msg
        assert "\n" not in msg, msg
        return
    t, q, qd, qdd, meta = traj
    assert t.ndim == 1 and t.size >= 1 and np.all(np.isfinite(t)) and np.all(np.diff(t) > 0)
    for a in (q, qd, qdd):
        assert a.shape == (t.size, 3) and a.dtype == np.float64 and np.all(np.isfinite(a))
    assert isinstance(meta, dict)
    assert traj.angle_convention in (None, "link", "joint")
    rate = traj.controller_rate_hz
    assert rate is None or (math.isfinite(rate) and rate > 0)
    if rate is not None and t.size > 1:  # a stated rate is the time column's
        np.testing.assert_allclose(np.diff(t), 1.0 / rate, rtol=2e-4)


def check_robot(raw: bytes, fmt: str) -> None:
    """parse_robot_trajectory returns a consistent file or raises one line naming it."""
    try:
        r = parse_robot_trajectory(raw, fmt, "robot.file")  # type: ignore[arg-type]
    except TrajectoryError as exc:
        assert str(exc).startswith("robot.file: ") and "\n" not in str(exc), str(exc)
        return
    n = r.time_ns.size
    assert r.time_ns.dtype == np.int64 and n >= 1
    for a in (r.positions, r.velocities, r.accelerations):
        assert a.shape == (n, len(r.joint_names)) and np.all(np.isfinite(a))
    assert r.convention in (None, "link", "joint")


def lines(raw: bytes) -> list[bytes]:
    return raw.split(b"\n")


class TestFuzzTrajectoryCsv:
    @CI
    @given(data=st.data(), stale=st.booleans())
    def test_truncated_anywhere(self, data, stale):
        cut = data.draw(st.integers(min_value=0, max_value=len(CSV)))
        check(CSV[:cut], SIDECAR if stale else None)

    @CI
    @given(data=st.data(), cell=junk_cell)
    def test_cell_replaced(self, data, cell):
        rows = lines(CSV)
        i = data.draw(st.integers(0, len(rows) - 1))
        cells = rows[i].split(b",")
        j = data.draw(st.integers(0, len(cells) - 1))
        cells[j] = cell.encode("utf-8", "surrogatepass")
        rows[i] = b",".join(cells)
        check(b"\n".join(rows), None)

    @CI
    @given(data=st.data())
    def test_time_not_monotonic(self, data):
        """Rows swapped, duplicated or reversed: time no longer increases."""
        rows = lines(CSV)
        head, body = rows[:1], rows[1:-1]
        action = data.draw(st.sampled_from(["swap", "duplicate", "reverse", "shuffle"]))
        i, j = sorted(data.draw(st.lists(st.integers(0, len(body) - 1), min_size=2, max_size=2)))
        if action == "swap":
            body[i], body[j] = body[j], body[i]
        elif action == "duplicate":
            body.insert(j, body[i])
        elif action == "reverse":
            body[i : j + 1] = body[i : j + 1][::-1]
        else:
            body = data.draw(st.permutations(body))
        check(b"\n".join(head + body) + b"\n", None)

    @CI
    @given(data=st.data())
    def test_wrong_columns(self, data):
        """Header cells renamed, dropped, duplicated, shuffled (the rows as they were)."""
        rows = lines(CSV)
        header = rows[0].split(b",")
        action = data.draw(st.sampled_from(["rename", "drop", "duplicate", "shuffle", "extra"]))
        k = data.draw(st.integers(0, len(header) - 1))
        if action == "rename":
            header[k] = data.draw(st.sampled_from([b"t", b"theta_s_deg", b"", b"T_S", b"x"]))
        elif action == "drop":
            del header[k]
            rows = [b",".join(r.split(b",")[:k] + r.split(b",")[k + 1 :]) for r in rows]
            header = rows[0].split(b",")
        elif action == "duplicate":
            header[data.draw(st.integers(0, len(header) - 1))] = header[k]
        elif action == "shuffle":
            header = data.draw(st.permutations(header))
        else:
            header.append(b"note")
        rows[0] = b",".join(header)
        check(b"\n".join(rows), data.draw(st.sampled_from([None, SIDECAR])))

    @CI
    @given(data=st.data(), junk=st.binary(max_size=64))
    def test_binary_junk_inserted(self, data, junk):
        at = data.draw(st.integers(0, len(CSV)))
        replace = data.draw(st.integers(0, 64))
        check(CSV[:at] + junk + CSV[at + replace :], None)

    @CI
    @given(junk=st.one_of(st.binary(max_size=512), st.text(max_size=256).map(str.encode)))
    def test_pure_junk_and_empty(self, junk):
        check(junk, None)
        check(",".join(COLUMNS).encode() + b"\n" + junk, None)

    @CI
    @given(
        data=st.data(),
        unit=st.sampled_from([b"1,", b"x", b",", b"9", b'"', b"\r\n", b"\n", b"\r"]),
        n=st.integers(1, 60_000),
    )
    def test_enormous_line(self, data, unit, n):
        rows = lines(CSV)
        rows.insert(data.draw(st.integers(0, len(rows))), unit * n)
        check(b"\n".join(rows), None)

    @CI
    @given(data=st.data(), cell=junk_cell)
    def test_fast_and_careful_paths_agree(self, data, cell):
        """Where the fast parser accepts a mutated table, the careful one gives the same."""
        rows = lines(CSV)
        if data.draw(st.booleans()):
            i = data.draw(st.integers(1, len(rows) - 2))
            cells = rows[i].split(b",")
            cells[data.draw(st.integers(0, len(cells) - 1))] = cell.encode("utf-8", "surrogatepass")
            rows[i] = b",".join(cells)
        body = b"\n".join(rows[1:]).rstrip(b"\r\n")
        n_rows = body.count(b"\n") + 1
        fast = numeric_csv._parse_fast(body, 10, n_rows)
        if fast is None:
            return
        try:
            slow = numeric_csv._parse_careful(body, 10, n_rows, range(10), COLUMNS, "x")
        except TrajectoryError as exc:
            assert "not finite" in str(exc)  # the fast path leaves that to its caller
            assert not np.all(np.isfinite(fast))
            return
        np.testing.assert_array_equal(fast, slow)


class TestFuzzSidecar:
    @CI
    @given(data=st.data(), value=json_junk)
    def test_value_replaced(self, data, value):
        """Any value of the sidecar (top level or the trajectory block) replaced by junk."""
        side = json.loads(SIDECAR)
        block = data.draw(st.sampled_from([side, side["trajectory"]]))
        key = data.draw(st.sampled_from(sorted(block)))
        block[key] = value
        check(CSV, json.dumps(side, allow_nan=True))

    @CI
    @given(data=st.data())
    def test_keys_deleted(self, data):
        side = json.loads(SIDECAR)
        for key in data.draw(st.lists(st.sampled_from(sorted(side)), max_size=4, unique=True)):
            del side[key]
        if isinstance(side.get("trajectory"), dict):
            block = side["trajectory"]
            for key in data.draw(st.lists(st.sampled_from(sorted(block)), max_size=4, unique=True)):
                del block[key]
        check(CSV, json.dumps(side))

    @CI
    @given(
        rate=st.one_of(
            st.floats(allow_nan=True, allow_infinity=True),
            st.integers(-5, 10**6),
            st.sampled_from(RATES),
        ),
        where=st.sampled_from(["top", "trajectory", "both"]),
        convention=st.sampled_from(["link", "joint", "polar", None, 1, ["link"]]),
        reading=st.sampled_from(["absolute", "relative", None, "link", 0]),
    )
    def test_statements_edited(self, rate, where, convention, reading):
        """The stated rate, convention and reading edited: refused unless true and consistent."""
        side = json.loads(SIDECAR)
        if where in ("top", "both"):
            side["controller_rate_hz"] = rate
        if where in ("trajectory", "both"):
            side["trajectory"]["controller_rate_hz"] = rate
        side["trajectory"]["angle_convention"] = convention
        side["angle_reading"] = reading
        check(CSV, json.dumps(side, allow_nan=True))

    @CI
    @given(data=st.data(), junk=st.binary(max_size=32))
    def test_text_broken(self, data, junk):
        raw = SIDECAR.encode()
        at = data.draw(st.integers(0, len(raw)))
        cut = data.draw(st.booleans())
        check(CSV, raw[:at] if cut else raw[:at] + junk + raw[at:])

    @pytest.mark.parametrize(
        "text",
        [
            "[" * 200_000,
            '{"a":' * 50_000 + "1" + "}" * 50_000,
            "\ud800",
            "\x00",
            "",
            "null",
            "[]",
            '"text"',
            "1e999",
            '{"trajectory": {"csv_sha256": 5}}',
        ],
        ids=[
            "deep-list",
            "deep-object",
            "surrogate",
            "nul",
            "empty",
            "null",
            "list",
            "string",
            "number",
            "sha-number",
        ],
    )
    def test_hostile_sidecars(self, text):
        check(CSV, text)


class TestHugeFiles:
    """Files beyond the bounds: refused early, in bounded time and memory."""

    @pytest.mark.parametrize(
        ("rows", "row"),
        [
            (MAX_TRAJECTORY_ROWS + 1, b"0,0,0,0,0,0,0,0,0,0"),
            (1_000_000, b"0,0,0,0,0,0,0,0,0,0"),
            (3, b"1," * 400_000 + b"1"),
            (2, b"9" * 20_000_000),
        ],
        ids=["rows-bound", "million-rows", "wide-rows", "long-cell"],
    )
    def test_refused_within_bounds(self, rows, row):
        raw = ",".join(COLUMNS).encode() + b"\n" + (row + b"\n") * rows
        tracemalloc.start()
        check(raw, None)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        assert peak < 4 * len(raw) + (8 << 20), peak  # the bytes and a few copies, no table

    def test_bound_itself_is_read(self):
        """MAX_TRAJECTORY_ROWS rows of a valid-looking table are read (the bound is usable)."""
        t = np.arange(MAX_TRAJECTORY_ROWS) / 1000.0
        buf = io.StringIO()
        buf.write(",".join(COLUMNS) + "\n")
        np.savetxt(buf, np.column_stack([t, np.zeros((t.size, 9))]), fmt="%.9g", delimiter=",")
        path = _TMP / "bound.csv"
        path.write_text(buf.getvalue())
        path.with_suffix(".json").unlink(missing_ok=True)
        assert read_trajectory_csv(path).t.size == MAX_TRAJECTORY_ROWS


class TestFuzzRobotFiles:
    @CI
    @given(data=st.data(), fmt=st.sampled_from(["csv", "ros2"]))
    def test_truncated(self, data, fmt):
        raw = ROBOT[fmt]
        check_robot(raw[: data.draw(st.integers(0, len(raw)))], fmt)

    @CI
    @given(data=st.data(), fmt=st.sampled_from(["csv", "ros2"]), junk=st.binary(max_size=48))
    def test_junk_inserted(self, data, fmt, junk):
        raw = ROBOT[fmt]
        at = data.draw(st.integers(0, len(raw)))
        check_robot(raw[:at] + junk + raw[at + data.draw(st.integers(0, 48)) :], fmt)

    @CI
    @given(
        data=st.data(),
        token=st.sampled_from(YAML_ODDITIES),
    )
    def test_ros2_scalar_replaced(self, data, token):
        """One scalar of the YAML replaced by a YAML oddity (aliases, tags, nulls, ...)."""
        text = ROBOT["ros2"].decode()
        spots = [m.span() for m in re.finditer(r"(?<=[\[ ,:])[-\w.]+(?=[,\]}])", text)]
        a, b = spots[data.draw(st.integers(0, len(spots) - 1))]
        check_robot((text[:a] + token + text[b:]).encode(), "ros2")

    @pytest.mark.parametrize(
        "text",
        [
            "points: [" + "[" * 50_000,
            "a: &a [" + ", ".join(["*a"] * 10) + "]",
            "joint_names: [a, b, c]\npoints:\n"
            + "- {time_from_start: {sec: 0, nanosec: 0}}\n" * 30_000,
            "[" + "0," * 600_000 + "0]",
        ],
        ids=["deep", "alias", "too-many-points", "many-tokens"],
    )
    def test_hostile_ros2(self, text):
        check_robot(text.encode(), "ros2")


class TestCheckTrajectoryCli:
    @settings(CI, max_examples=40)
    @given(data=st.data(), cell=junk_cell)
    def test_one_line_per_problem(self, data, cell):
        """check-trajectory on a broken copy: exit 0 or 1, every stderr line names the file."""
        rows = lines(CSV)
        i = data.draw(st.integers(0, len(rows) - 1))
        cells = rows[i].split(b",")
        cells[data.draw(st.integers(0, len(cells) - 1))] = cell.encode("utf-8", "surrogatepass")
        rows[i] = b",".join(cells)
        path = _TMP / "cli.csv"
        path.write_bytes(b"\n".join(rows))
        side = path.with_suffix(".json")
        if data.draw(st.booleans()):
            side.write_text(SIDECAR)
        else:
            side.unlink(missing_ok=True)
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = main(["check-trajectory", str(path)])
        assert code in (0, 1)
        for line in err.getvalue().splitlines():
            assert line.startswith(
                (
                    f"{path}: ",
                    f"flycast check-trajectory: error: {path}",
                    f"flycast check-trajectory: error: {side}",
                )
            ), line


@pytest.mark.slow
class TestFuzzTrajectorySlow:
    """The same properties with many more examples (``pytest -m slow``)."""

    @SLOW
    @given(data=st.data(), cell=junk_cell)
    def test_cell_replaced(self, data, cell):
        TestFuzzTrajectoryCsv.test_cell_replaced.hypothesis.inner_test(self, data, cell)

    @SLOW
    @given(data=st.data(), value=json_junk)
    def test_sidecar_value_replaced(self, data, value):
        TestFuzzSidecar.test_value_replaced.hypothesis.inner_test(self, data, value)

    @SLOW
    @given(data=st.data(), fmt=st.sampled_from(["csv", "ros2"]), junk=st.binary(max_size=48))
    def test_robot_junk_inserted(self, data, fmt, junk):
        TestFuzzRobotFiles.test_junk_inserted.hypothesis.inner_test(self, data, fmt, junk)
