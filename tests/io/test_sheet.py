"""The trials sheet on hostile input, plus a bounded fuzz of it.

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
from flycast_analysis.io import SHEET_COLUMNS, read_trials_sheet
from flycast_analysis.run import RunPlan, take_metadata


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


class TestNoContentOfAnotherFile:
    """A sheet path set to another file (``/etc/shadow``) never prints a byte of it."""

    SECRET = "root:$6$SECRETHASH$abc:19000:0:99999:7:::\n"

    @pytest.mark.parametrize("name", ["shadow", "secret.txt", "notes.csv"])
    def test_a_path_not_named_tsv_is_not_opened(self, tmp_path, name, monkeypatch):
        p = tmp_path / name
        p.write_text(self.SECRET)
        import builtins

        real_open = builtins.open

        def guarded(file, *a, **k):
            assert str(file) != str(p), "the file was opened"
            return real_open(file, *a, **k)

        monkeypatch.setattr(builtins, "open", guarded)
        with pytest.raises(ConfigError, match=r"not read: a trials sheet is a tab-separated"):
            read_trials_sheet(p)

    def test_a_tsv_whose_header_is_not_words_is_not_quoted(self, tmp_path):
        p = _sheet(tmp_path, self.SECRET.encode())
        with pytest.raises(ConfigError, match=r"line 1: unknown column 1 \(not a column name") as e:
            read_trials_sheet(p)
        assert "SECRET" not in str(e.value) and "$6$" not in str(e.value)

    def test_a_typo_of_a_column_is_quoted(self, tmp_path):
        p = _sheet(tmp_path, b"trail\tcast\n")
        with pytest.raises(ConfigError, match=r"unknown column 'trail'"):
            read_trials_sheet(p)

    @pytest.mark.skipif(
        not __import__("os").access("/etc/shadow", __import__("os").R_OK),
        reason="/etc/shadow is not readable here",
    )
    def test_etc_shadow(self):
        text = open("/etc/shadow").read()
        with pytest.raises(ConfigError) as e:
            read_trials_sheet("/etc/shadow")
        for line in text.splitlines():
            for field in line.split(":")[1:2]:  # the password field
                if len(field) > 2:
                    assert field not in str(e.value)


def test_utf8_bom_is_accepted(tmp_path):
    p = _sheet(tmp_path, "\ufefftrial\tcast\nt1\tforward\n".encode())
    assert read_trials_sheet(p) == {"t1": {"trial": "t1", "cast": "forward"}}


def test_conflicting_commanded_casts_refused(tmp_path, monkeypatch):
    """Iteration 0's takes of one cast must agree on the lab's commanded cast (one base)."""
    from flycast_analysis.config import load_config

    raw = tmp_path / "raw"
    raw.mkdir()
    for t in ("a", "b"):
        (raw / f"{t}.csv").write_text(t)  # two takes, not one under two names
    monkeypatch.chdir(tmp_path)  # the commanded casts are project-relative files
    for base in ("t/a.csv", "t/b.csv"):
        (tmp_path / base).parent.mkdir(exist_ok=True)
        (tmp_path / base).write_text("t_s\n")
    sheet = tmp_path / "trials.tsv"
    sheet.write_text(
        "trial\tcast\titeration\ttrajectory\na\tforward\t0\tt/a.csv\nb\tforward\t0\tt/b.csv\n"
    )
    cfg = load_config(None)
    cfg["workflow"] = {**cfg["workflow"], "raw_dir": str(raw), "trials_sheet": str(sheet)}
    with pytest.raises(ConfigError, match=r"iteration-0 takes of 'forward' name different") as e:
        RunPlan(cfg)
    assert "t/a.csv" in str(e.value) and "t/b.csv" in str(e.value)
    sheet.write_text(
        "trial\tcast\titeration\ttrajectory\na\tforward\t0\tt/a.csv\nb\tforward\t0\tt/a.csv\n"
    )
    assert RunPlan(cfg).casts["forward"].base == "t/a.csv"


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
            try:
                meta = take_metadata(trial, rows, str(p))
            except ConfigError as exc:  # a row the plan cannot place: one line, naming why
                assert "\n" not in str(exc)
                continue
            assert 0 <= meta.iteration <= 1000
            assert not meta.trajectory.startswith("/")
            assert meta.base is None or not meta.base.startswith("/")
    assert time.process_time() - t0 < 1.0
