"""The trials sheet on hostile input (issue 12 item 7), plus a bounded fuzz of it.

Every bad sheet gives one :class:`ConfigError` line naming the file, the line
(and column) and the bad value; never a traceback (UnicodeDecodeError,
ValueError) or a silent choice.
"""

from __future__ import annotations

import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flycast_analysis.errors import ConfigError
from flycast_analysis.report import (
    SHEET_COLUMNS,
    check_trajectories,
    read_trials_sheet,
    trial_metadata,
)


def _sheet(tmp_path, data: bytes):
    p = tmp_path / "trials.tsv"
    p.write_bytes(data)
    return p


@pytest.mark.parametrize(
    ("data", "match"),
    [
        ("trial\tnotes\nt1\tcafé\n".encode("cp1252"), r"line 2, column 7: not UTF-8 text"),
        ("trial\titeration\nt1\t²\n".encode(), r"line 2, column 'iteration'.*'²'"),
        (b"trial\titeration\nt1\t12345678901234567890\n", r"column 'iteration': .* 0 to 1000"),
        (b"trial\ttrajectory\nt1\t/etc/passwd\n", r"column 'trajectory'.*'/etc/passwd'"),
        (b"trial\ttrajectory\nt1\t../../x.csv\n", r"column 'trajectory'.*'\.\./\.\./x\.csv'"),
        (b"trial\ttrajectory\nt1\tC:\\traj\\x.csv\n", r"column 'trajectory'"),
        (b"trial\ttrajectory\nt1\tresults/x.txt\n", r"ending in \.csv"),
    ],
    ids=["cp1252", "superscript", "20-digits", "abs-path", "dotdot", "windows", "suffix"],
)
def test_bad_sheet_one_line(tmp_path, data, match):
    p = _sheet(tmp_path, data)
    with pytest.raises(ConfigError, match=match) as err:
        read_trials_sheet(p)
    assert str(err.value).startswith(f"{p}: line ") and "\n" not in str(err.value)


def test_utf8_bom_is_accepted(tmp_path):
    p = _sheet(tmp_path, "\ufefftrial\tcast\nt1\tforward\n".encode())
    assert read_trials_sheet(p) == {"t1": {"trial": "t1", "cast": "forward"}}


def _metas(rows: dict[str, dict[str, str]]):
    return {t: trial_metadata(t, rows) for t in rows}


def test_conflicting_trajectories_refused():
    rows = {
        "a": {"trial": "a", "cast": "forward", "condition": "before", "trajectory": "t/a.csv"},
        "b": {"trial": "b", "cast": "forward", "condition": "before", "trajectory": "t/b.csv"},
    }
    with pytest.raises(ConfigError, match=r"cast 'forward', iteration 0 name different") as e:
        check_trajectories(_metas(rows), "trials.tsv")
    assert "t/a.csv (a)" in str(e.value) and "t/b.csv (b)" in str(e.value)
    rows["b"]["trajectory"] = "t/a.csv"
    check_trajectories(_metas(rows), "trials.tsv")
    del rows["b"]["trajectory"]  # one names a trajectory, the other the nominal cast
    with pytest.raises(ConfigError, match="nominal cast"):
        check_trajectories(_metas(rows), "trials.tsv")
    rows["b"]["condition"] = "after"  # "after" trials are not shaped from
    check_trajectories(_metas(rows), "trials.tsv")


_CELLS = st.one_of(
    st.sampled_from(["", "forward", "back", "before", "after", "0", "1", "²", "9" * 25]),
    st.sampled_from(["/etc/passwd", "../x.csv", "r/x.csv", "Rod:Tip", "Rod:J0,Rod:J1", "#"]),
    st.text(max_size=12),
)
_LINES = st.lists(st.lists(_CELLS, max_size=9).map("\t".join), max_size=8)


@st.composite
def _sheet_bytes(draw) -> bytes:
    header = draw(st.lists(st.sampled_from([*SHEET_COLUMNS, "bogus"]), max_size=9, unique=True))
    text = "\n".join(["\t".join(header), *draw(_LINES)])
    data = text.encode("utf-8", "surrogatepass")
    if draw(st.booleans()):
        junk = draw(st.binary(max_size=16))
        at = draw(st.integers(0, len(data)))
        data = data[:at] + junk + data[at:]
    return data


@settings(
    max_examples=300,
    deadline=2000,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(data=_sheet_bytes())
def test_fuzz_sheet_ok_or_one_line_error(tmp_path, data):
    p = _sheet(tmp_path, data)
    t0 = time.process_time()
    try:
        rows = read_trials_sheet(p)
    except ConfigError as exc:
        msg = str(exc)
        assert msg.startswith(str(p)) and "\n" not in msg
    else:
        for trial in rows:
            meta = trial_metadata(trial, rows)
            assert 0 <= meta.iteration <= 1000
            assert meta.trajectory is None or not meta.trajectory.startswith("/")
    assert time.process_time() - t0 < 1.0
