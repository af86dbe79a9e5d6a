"""Progress on standard error: a bar with counts and an ETA on a terminal, nothing otherwise."""

from __future__ import annotations

import io
import sys

from flycast_analysis.commands._progress import progress_bar


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_silent_when_not_a_terminal(monkeypatch) -> None:
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    with progress_bar("sweep") as progress:
        for k in range(1, 4):
            progress(k, 3)
    assert err.getvalue() == ""


def test_a_bar_with_counts_on_a_terminal(monkeypatch) -> None:
    err = _Tty()
    monkeypatch.setattr(sys, "stderr", err)
    with progress_bar("sweep", unit="case") as progress:
        for k in range(1, 4):
            progress(k, 3)
    text = err.getvalue()
    assert "sweep" in text and "3/3" in text and "case" in text


def test_quiet_silences_it(monkeypatch) -> None:
    err = _Tty()
    monkeypatch.setattr(sys, "stderr", err)
    with progress_bar("sweep", quiet=True) as progress:
        progress(1, 1)
    assert err.getvalue() == ""
