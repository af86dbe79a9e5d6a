"""Property-based tests of the Motive reader on broken inputs.

Each test mutates the valid fixtures in tests/data/motive/ (truncation, shuffled,
deleted or duplicated descriptor rows, wrong-type cells, huge numbers, nan/inf
text, binary junk, empty files, enormous lines) and asserts that
:func:`read_motive_csv` either returns a well-formed result or raises
:class:`MotiveFormatError` whose message starts with the file name; never another
exception, and never longer than the hypothesis deadline (2 s per example).

Profiles (registered here, not in a conftest): ``motive-ci`` (default, about
2,100 examples in total, well under 60 s) and ``motive-slow`` (20x more, for the
``slow``-marked variants).
"""

from __future__ import annotations

import atexit
import shutil
import tempfile
from pathlib import Path

import numpy as np
import paths
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flycast_analysis.errors import MotiveFormatError
from flycast_analysis.io import _motive_block as motive_block
from flycast_analysis.io import parse_header, read_motive_csv

settings.register_profile(
    "motive-ci",
    max_examples=300,
    deadline=2000,
    derandomize=True,  # CI runs are reproducible
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
settings.register_profile(
    "motive-slow",
    parent=settings.get_profile("motive-ci"),
    max_examples=6000,
    derandomize=False,
)
CI = settings.get_profile("motive-ci")
SLOW = settings.get_profile("motive-slow")

DATA = paths.DATA / "motive"
VALID = sorted(p for p in DATA.glob("*.csv") if p.name not in ("header_off.csv", "truncated.csv"))
FIXTURES = [p.read_bytes() for p in VALID]
_TMP = Path(tempfile.mkdtemp(prefix="motive-fuzz-"))  # one file, rewritten per example
atexit.register(shutil.rmtree, _TMP, True)
JUNK_CELLS = [
    "nan", "NaN", "inf", "-inf", "Infinity", "1e999", "-1e999", "1e-999", "0x1F", "1,5", "1.2.3",
    '"', '""', '"1', "\x00", " ", "\t1", "1 ", "--1", "+", "e5", "True", "∞", "١", "9" * 400,
    "\r", "Frame", "Type", "Position", "",
]  # fmt: skip


def check(raw: bytes) -> None:
    """The reader returns a consistent result or raises MotiveFormatError naming the file."""
    path = _TMP / "take.csv"
    path.write_bytes(raw)
    try:
        data, meta = read_motive_csv(path)
    except MotiveFormatError as exc:
        assert str(exc).startswith(str(path)), str(exc)
        assert "\n" not in str(exc), str(exc)
        return
    assert len(data) == meta.n_frames == meta.frames.size
    t = data.index.to_numpy()
    assert np.isfinite(t).all() and np.all(np.diff(t) > 0)
    assert all(dt == np.float64 for dt in data.dtypes)
    assert not np.isinf(data.to_numpy()).any()
    meta.to_dict()


def lines(raw: bytes) -> list[bytes]:
    return raw.split(b"\n")


fixtures = st.sampled_from(FIXTURES)
junk_cell = st.one_of(
    st.sampled_from(JUNK_CELLS),
    st.text(max_size=12),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(min_value=-(10**30), max_value=10**30).map(str),
)


class TestFuzzReadMotiveCsv:
    @CI
    @given(raw=fixtures, data=st.data())
    def test_truncated_anywhere(self, raw, data):
        cut = data.draw(st.integers(min_value=0, max_value=len(raw)))
        check(raw[:cut])

    @CI
    @given(raw=fixtures, data=st.data())
    def test_descriptor_rows_shuffled_deleted_duplicated(self, raw, data):
        rows = lines(raw)
        head = 8 if b"Parent" in raw[:2000] else 7
        block = rows[1:head]
        action = data.draw(st.sampled_from(["shuffle", "delete", "duplicate", "all"]))
        if action in ("shuffle", "all"):
            block = data.draw(st.permutations(block))
        if action in ("delete", "all") and block:
            del block[data.draw(st.integers(0, len(block) - 1))]
        if action in ("duplicate", "all") and block:
            k = data.draw(st.integers(0, len(block) - 1))
            block.insert(data.draw(st.integers(0, len(block))), block[k])
        check(b"\n".join([rows[0], *block, *rows[head:]]))

    @CI
    @given(raw=fixtures, data=st.data(), cell=junk_cell)
    def test_cell_replaced(self, raw, data, cell):
        rows = lines(raw)
        i = data.draw(st.integers(0, len(rows) - 1))
        cells = rows[i].split(b",")
        j = data.draw(st.integers(0, len(cells) - 1))
        cells[j] = cell.encode("utf-8", "surrogatepass")
        rows[i] = b",".join(cells)
        check(b"\n".join(rows))

    @CI
    @given(raw=fixtures, data=st.data(), junk=st.binary(max_size=64))
    def test_binary_junk_inserted(self, raw, data, junk):
        at = data.draw(st.integers(0, len(raw)))
        replace = data.draw(st.integers(0, 64))
        check(raw[:at] + junk + raw[at + replace :])

    @CI
    @given(junk=st.one_of(st.binary(max_size=512), st.text(max_size=256).map(str.encode)))
    def test_pure_junk_and_empty(self, junk):
        check(junk)
        check(b"Format Version," + junk)

    @CI
    @given(
        raw=fixtures,
        data=st.data(),
        unit=st.sampled_from([b"1,", b"x", b",", b"9", b'"', b"\r\n"]),
        n=st.integers(1, 60_000),
    )
    def test_enormous_line(self, raw, data, unit, n):
        rows = lines(raw)
        i = data.draw(st.integers(0, len(rows)))
        rows.insert(i, unit * n)
        check(b"\n".join(rows))

    @CI
    @given(raw=fixtures, data=st.data(), cell=junk_cell)
    def test_fast_and_careful_paths_agree(self, raw, data, cell):
        """Where the fast parser accepts a mutated data block, the careful one gives the same."""
        rows = lines(raw)
        head = 8 if b"Parent" in raw[:2000] else 7
        if data.draw(st.booleans()) and len(rows) > head + 1:
            i = data.draw(st.integers(head, len(rows) - 2))
            cells = rows[i].split(b",")
            j = data.draw(st.integers(0, len(cells) - 1))
            cells[j] = cell.encode("utf-8", "surrogatepass")
            rows[i] = b",".join(cells)
        buf = b"\n".join(rows)
        buf = buf[3:] if buf.startswith(b"\xef\xbb\xbf") else buf
        header, offset = parse_header(buf, "x")
        used = [0, 1] + [c.index for c in header.columns[2:] if c.type]
        args = (header.axis_line + 1, header.n_cols, used)
        fast = motive_block._parse_exact(buf, offset, *args)
        if fast is None:
            fast = motive_block._parse_padded(buf[offset:], *args)
        if fast is None:
            return
        slow = motive_block._parse_careful(buf[offset:], *args, "utf-8", "x", str)
        np.testing.assert_array_equal(fast[0], slow[0])
        np.testing.assert_array_equal(fast[1], slow[1])


@pytest.mark.slow
class TestFuzzReadMotiveCsvSlow:
    """The same properties with many more examples (``pytest -m slow``)."""

    @SLOW
    @given(raw=fixtures, data=st.data(), cell=junk_cell)
    def test_cell_replaced(self, raw, data, cell):
        TestFuzzReadMotiveCsv.test_cell_replaced.hypothesis.inner_test(self, raw, data, cell)

    @SLOW
    @given(raw=fixtures, data=st.data())
    def test_truncated_anywhere(self, raw, data):
        TestFuzzReadMotiveCsv.test_truncated_anywhere.hypothesis.inner_test(self, raw, data)

    @SLOW
    @given(raw=fixtures, data=st.data())
    def test_descriptor_rows(self, raw, data):
        inner = TestFuzzReadMotiveCsv.test_descriptor_rows_shuffled_deleted_duplicated
        inner.hypothesis.inner_test(self, raw, data)

    @SLOW
    @given(raw=fixtures, data=st.data(), junk=st.binary(max_size=256))
    def test_binary_junk_inserted(self, raw, data, junk):
        TestFuzzReadMotiveCsv.test_binary_junk_inserted.hypothesis.inner_test(self, raw, data, junk)
