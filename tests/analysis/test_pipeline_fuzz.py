"""Property-based tests of ``flycast analyze`` on broken takes.

Every example starts from a valid take (one 2 s forward cast simulated once
per session with :func:`simulate_cast` and exported by
:func:`export_motive_csv` three ways: 1.25 mm with arm markers, 1.23 m with a
rigid-body handle, 1.25 m with occlusions; drawn 3/4 of the time; plus the
reader fixtures in tests/data/motive/), often crops it to 60-240 frames and
applies 0-3 semantic mutations (marker all NaN, sparse NaN, constant
positions, zeros, a rod that never straightens, 2-5 frame takes, duplicate
marker names, swapped markers, frozen handle, noisy tip, tip on the butt, Y/Z
swapped, non-monotonic Frame column, huge or tiny values, nan/inf text,
wrong-type cells, shuffled/deleted/duplicated descriptor rows, dropped
columns, bad rate or units) and then, half the time, a byte-level one
(truncation, binary junk, a 1 MB line, empty file, BOM with CR line ends).
The inputs and their strategies are in tests/fuzz_inputs.py.

Properties
----------
* :func:`analyze_file` returns a result whose JSON serialises, or raises a
  :class:`FlycastError` whose message is one non-empty line naming the file;
  never another exception.
* ``flycast analyze`` (:func:`flycast_analysis.cli.main`) returns 0 (JSON
  written) or 1 (exactly one line on stderr naming the file, no JSON, no
  temporary file left).
* :func:`analyze_take` on a mutated DataFrame (values the reader would refuse:
  inf, 1e308 in metres) does the same.
* Never a hang: a hypothesis deadline (5 s) plus a SIGALRM wall bound (20 s)
  that turns a hang into a failure instead of a stuck CI job.

DataQualityWarning and numpy RuntimeWarning are allowed outcomes and silenced
inside the properties. Default (CI) profile: 1,050 examples in total,
derandomized; the ``slow`` variants run 20,000 with a random seed (hypothesis
prints it on failure; rerun with ``--hypothesis-seed``).
"""

from __future__ import annotations

import contextlib
import io
import json
import re
import shutil
import signal
import threading
from collections.abc import Iterator
from pathlib import Path

import pandas as pd
import pytest
from fuzz_inputs import _TMP, base_takes, broken_frames, broken_takes, quiet
from hypothesis import HealthCheck, event, given, settings

from flycast_analysis.analysis import TrialAnalysis, analyze_file, analyze_take
from flycast_analysis.cli import main
from flycast_analysis.errors import FlycastError

DEADLINE_MS = 5000
WALL_S = 20
_SUPPRESS = [HealthCheck.too_slow, HealthCheck.function_scoped_fixture, HealthCheck.data_too_large]
settings.register_profile(
    "analyze-fuzz-ci",
    deadline=DEADLINE_MS,
    derandomize=True,  # CI runs are reproducible
    suppress_health_check=_SUPPRESS,
    database=None,
)
settings.register_profile(
    "analyze-fuzz-slow",
    parent=settings.get_profile("analyze-fuzz-ci"),
    derandomize=False,
    print_blob=True,
)
CI = settings.get_profile("analyze-fuzz-ci")
SLOW = settings.get_profile("analyze-fuzz-slow")
N_FILE, N_CLI, N_FRAME = 400, 200, 100  # with the reader fuzz (2,100) CI covers > 2,000 inputs
N_SLOW = 20_000


@pytest.fixture(scope="module", autouse=True)
def _cleanup() -> Iterator[None]:
    yield
    shutil.rmtree(_TMP, ignore_errors=True)


# ------------------------------------------------------------ properties
class Hang(Exception):
    """An example ran longer than the wall bound."""


@contextlib.contextmanager
def bounded(seconds: int) -> Iterator[None]:
    """Raise :class:`Hang` after ``seconds`` of wall time (SIGALRM; no-op off the main thread)."""
    if not hasattr(signal, "SIGALRM") or threading.current_thread() is not threading.main_thread():
        yield
        return

    def _alarm(signum, frame):
        raise Hang(f"example exceeded the {seconds} s wall bound")

    old = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


_COUNTER = iter(range(10**12))


def _write(raw: bytes) -> Path:
    d = _TMP / f"ex{next(_COUNTER)}"
    d.mkdir()
    p = d / "take.csv"
    p.write_bytes(raw)
    return p


def check_result(res: TrialAnalysis) -> None:
    assert isinstance(res, TrialAnalysis)
    json.loads(res.to_json())  # serialisable without NaN/inf


def check_error(exc: FlycastError, path: Path | str) -> None:
    msg = str(exc)
    assert msg.strip(), f"empty message from {type(exc).__name__}"
    assert str(path) in msg, f"message does not name the file: {msg!r}"
    assert "\n" not in msg, f"message is not one line: {msg!r}"


def check_analyze_file(raw: bytes) -> None:
    path = _write(raw)
    try:
        with bounded(WALL_S), quiet():
            res = analyze_file(path, trial="fuzz")
    except FlycastError as exc:
        event(f"error: {type(exc).__name__}")
        check_error(exc, path)
    else:
        event("analysed")
        check_result(res)
    finally:
        shutil.rmtree(path.parent)


def check_cli(raw: bytes) -> None:
    path = _write(raw)
    out = path.parent / "out" / "take.json"
    out.parent.mkdir()  # flycast analyze creates no output folder
    err, std = io.StringIO(), io.StringIO()
    try:
        with (
            bounded(WALL_S),
            quiet(),
            contextlib.redirect_stderr(err),
            contextlib.redirect_stdout(std),
        ):
            rc = main(["analyze", str(path), "-o", str(out)])
        lines = err.getvalue().splitlines()
        event(f"exit {rc}")
        assert rc in (0, 1), rc
        if rc == 1:
            assert len(lines) == 1, lines
            assert lines[0].startswith("flycast analyze: error: "), lines
            assert str(path) in lines[0], lines
            assert not out.exists()
            assert not any(out.parent.iterdir())
        else:
            assert json.loads(out.read_text())["trial"] == "take"
            assert all(ln.startswith("flycast analyze: warning: ") for ln in lines), lines
    finally:
        shutil.rmtree(path.parent)


def check_analyze_take(df: pd.DataFrame, meta: object) -> None:
    try:
        with bounded(WALL_S), quiet():
            res = analyze_take(df, meta, trial="fuzz")
    except FlycastError as exc:
        event(f"error: {type(exc).__name__}")
        check_error(exc, getattr(meta, "path", "<data>"))
    else:
        event("analysed")
        check_result(res)


# ------------------------------------------------------------------ tests
class TestFuzzAnalyzeFile:
    @settings(CI, max_examples=N_FILE)
    @given(raw=broken_takes())
    def test_result_or_flycast_error(self, raw):
        check_analyze_file(raw.raw)

    def test_valid_bases_analyse(self):
        """The unmutated simulated takes analyse (so the fuzz starts from working inputs)."""
        for _, raw, _ in base_takes()[:3]:
            path = _write(raw)
            with quiet():
                res = analyze_file(path, trial="base")
            assert 1.5 < res.fit.f_d_hz < 2.2
            assert re.search(r"take", res.source_file)


class TestFuzzCli:
    @settings(CI, max_examples=N_CLI)
    @given(raw=broken_takes())
    def test_exit_code_and_one_line(self, raw):
        check_cli(raw.raw)


class TestFuzzAnalyzeTake:
    @settings(CI, max_examples=N_FRAME)
    @given(frame=broken_frames())
    def test_result_or_flycast_error(self, frame):
        check_analyze_take(frame.data, frame.meta)


@pytest.mark.slow
class TestFuzzAnalyzeSlow:
    """The same properties with 20,000 examples in total (``pytest -m slow``)."""

    @settings(SLOW, max_examples=N_SLOW * 6 // 10)
    @given(raw=broken_takes())
    def test_analyze_file(self, raw):
        check_analyze_file(raw.raw)

    @settings(SLOW, max_examples=N_SLOW * 2 // 10)
    @given(raw=broken_takes())
    def test_cli(self, raw):
        check_cli(raw.raw)

    @settings(SLOW, max_examples=N_SLOW * 2 // 10)
    @given(frame=broken_frames())
    def test_analyze_take(self, frame):
        check_analyze_take(frame.data, frame.meta)
